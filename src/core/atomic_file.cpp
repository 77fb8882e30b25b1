#include "core/atomic_file.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <stdexcept>
#include <utility>

#include "core/diagnostics.hpp"

namespace tg {
namespace fs = std::filesystem;

fs::path tempPathFor(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  return fs::path(target.string() + ".partial-" + std::to_string(::getpid()) + "-" +
                  std::to_string(counter++));
}

void requireRegularTarget(const fs::path& target) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(target, ec);
  if (ec || !fs::exists(st) || fs::is_regular_file(st)) return;
  const char* what = fs::is_symlink(st)     ? "a symbolic link"
                     : fs::is_directory(st) ? "a folder"
                     : fs::is_fifo(st)      ? "a FIFO"
                     : fs::is_socket(st)    ? "a socket"
                     : fs::is_character_file(st) || fs::is_block_file(st) ? "a device"
                                                                         : "not a regular file";
  throw Error("cannot write '" + target.string() + "': it is " + what + ", and theatergen writes only regular files",
              "remove it, or write to another path");
}

AtomicFile::AtomicFile(fs::path target, Publish publish) : target_(std::move(target)), publish_(publish) {
  requireRegularTarget(target_);
  std::error_code ec;
  if (target_.has_parent_path()) fs::create_directories(target_.parent_path(), ec);
  if (ec) throw Error("cannot create folder '" + target_.parent_path().string() + "': " + ec.message());
  temp_ = tempPathFor(target_);
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  if (!out_) throw Error("cannot write '" + temp_.string() + "'", "check that the output folder is writable");
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

void AtomicFile::commit() {
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok) {
    std::error_code ec;
    fs::remove(temp_, ec);
    committed_ = true;
    throw Error("writing '" + target_.string() + "' failed (disk full?)");
  }
  committed_ = true;  // from here commitTempFile owns the temporary (renamed, staged or removed)
  commitTempFile(temp_, target_, publish_);
}

void commitTempFile(const fs::path& temp, const fs::path& target, Publish publish) {
  std::error_code ec;
  try {
    requireRegularTarget(target);
  } catch (const Error&) {
    fs::remove(temp, ec);
    throw;
  }
  if (PublishBatch* batch = PublishBatch::active(); batch && publish == Publish::WithBuild) {
    batch->stage(temp, target);
    return;
  }
  fs::rename(temp, target, ec);
  if (ec) {
    std::error_code ec2;
    fs::remove(temp, ec2);
    throw Error("cannot move '" + temp.string() + "' to '" + target.string() + "': " + ec.message());
  }
  if (PublishBatch* batch = PublishBatch::active(); batch && publish == Publish::InPlace) batch->notePlaced(target);
}

namespace {
std::atomic<PublishBatch*> gActive{nullptr};
}  // namespace

struct PublishBatch::State {
  mutable std::mutex mutex;
  std::vector<std::pair<fs::path, fs::path>> staged;  // temp, target
  std::map<fs::path, std::size_t> placed;
};

PublishBatch::PublishBatch() : s_(std::make_unique<State>()) {
  PublishBatch* none = nullptr;
  if (!gActive.compare_exchange_strong(none, this)) throw std::logic_error("a PublishBatch is active already");
}

PublishBatch::~PublishBatch() {
  gActive = nullptr;
  std::error_code ec;
  for (const auto& [temp, target] : s_->staged) fs::remove(temp, ec);
}

PublishBatch* PublishBatch::active() { return gActive.load(); }

void PublishBatch::stage(const fs::path& temp, const fs::path& target) {
  std::lock_guard<std::mutex> lock(s_->mutex);
  const fs::path key = fs::absolute(target).lexically_normal();
  for (auto& [t, where] : s_->staged)
    if (fs::absolute(where).lexically_normal() == key) {
      std::error_code ec;
      fs::remove(t, ec);
      t = temp;
      return;
    }
  s_->staged.emplace_back(temp, target);
}

void PublishBatch::notePlaced(const fs::path& file) {
  std::lock_guard<std::mutex> lock(s_->mutex);
  ++s_->placed[fs::absolute(file).lexically_normal().parent_path()];
}

void PublishBatch::publish() {
  std::lock_guard<std::mutex> lock(s_->mutex);
  auto staged = std::move(s_->staged);
  s_->staged.clear();
  std::vector<fs::path> backups(staged.size());  // empty: the target did not exist
  std::size_t renamed = 0;
  std::error_code ec;
  const auto undo = [&](const std::string& message) {
    for (std::size_t i = 0; i < renamed; ++i) {
      if (!backups[i].empty()) fs::rename(backups[i], staged[i].second, ec);
      else fs::remove(staged[i].second, ec);
    }
    for (std::size_t i = renamed; i < staged.size(); ++i) fs::remove(staged[i].first, ec);
    for (std::size_t i = renamed; i < staged.size(); ++i)
      if (!backups[i].empty()) fs::remove(backups[i], ec);
    throw Error(message + " (every file this publish had replaced was put back)");
  };
  for (std::size_t i = 0; i < staged.size(); ++i) {
    const auto& [temp, target] = staged[i];
    try {
      requireRegularTarget(target);
    } catch (const Error& e) {
      undo(e.what());
    }
    if (!fs::exists(fs::symlink_status(target, ec))) continue;
    backups[i] = fs::path(tempPathFor(target).string() + ".old");
    if (::link(target.c_str(), backups[i].c_str()) != 0 && !fs::copy_file(target, backups[i], ec))
      undo("cannot keep a copy of '" + target.string() + "' before replacing it: " + ec.message());
  }
  for (; renamed < staged.size(); ++renamed) {
    const auto& [temp, target] = staged[renamed];
    fs::rename(temp, target, ec);
    if (ec) undo("cannot move '" + temp.string() + "' to '" + target.string() + "': " + ec.message());
  }
  for (const auto& b : backups)
    if (!b.empty()) fs::remove(b, ec);
}

std::vector<fs::path> PublishBatch::staged() const {
  std::lock_guard<std::mutex> lock(s_->mutex);
  std::vector<fs::path> out;
  for (const auto& [temp, target] : s_->staged) out.push_back(target);
  return out;
}

std::map<fs::path, std::size_t> PublishBatch::placed() const {
  std::lock_guard<std::mutex> lock(s_->mutex);
  return s_->placed;
}

fs::path stagedPath(const fs::path& target) {
  PublishBatch* batch = PublishBatch::active();
  if (!batch) return target;
  std::lock_guard<std::mutex> lock(batch->s_->mutex);
  const fs::path key = fs::absolute(target).lexically_normal();
  for (const auto& [temp, where] : batch->s_->staged)
    if (fs::absolute(where).lexically_normal() == key) return temp;
  return target;
}

}  // namespace tg
