#include "core/atomic_file.hpp"

#include <atomic>
#include <unistd.h>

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

AtomicFile::AtomicFile(fs::path target) : target_(std::move(target)) {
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
  commitTempFile(temp_, target_);
  committed_ = true;
}

void commitTempFile(const fs::path& temp, const fs::path& target) {
  std::error_code ec;
  try {
    requireRegularTarget(target);
  } catch (const Error&) {
    fs::remove(temp, ec);
    throw;
  }
  fs::rename(temp, target, ec);
  if (ec) {
    std::error_code ec2;
    fs::remove(temp, ec2);
    throw Error("cannot move '" + temp.string() + "' to '" + target.string() + "': " + ec.message());
  }
}

}  // namespace tg
