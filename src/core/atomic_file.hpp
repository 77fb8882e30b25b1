#pragma once
// Atomic file output: data is written to "<path>.partial-<pid>" next to the target and renamed
// over it only when complete, so an interrupted or failed write never leaves a file that looks
// finished. The temporary file is removed if the writer is destroyed without commit().
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace tg {

// When a finished file takes its target's name (docs/safety.md, "all or nothing").
enum class Publish {
  Now,        // at commit (caches, reports, scratch files): the default
  WithBuild,  // an output of a build: staged in the active PublishBatch, renamed by its publish()
              // (renamed at commit when no batch is active)
  InPlace,    // an output file replaced at commit even during a build (tiles, which resume piece
              // by piece): counted by the active batch, so a failed build can say what it replaced
};

class AtomicFile {
 public:
  // Creates parent folders; throws tg::Error.
  explicit AtomicFile(std::filesystem::path target, Publish publish = Publish::Now);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ofstream& stream() { return out_; }
  [[nodiscard]] const std::filesystem::path& tempPath() const { return temp_; }
  [[nodiscard]] const std::filesystem::path& target() const { return target_; }
  // Flushes, checks the stream, renames into place (or stages, see Publish). Throws tg::Error on
  // any failure.
  void commit();

 private:
  std::filesystem::path target_, temp_;
  std::ofstream out_;
  Publish publish_;
  bool committed_ = false;
};

// Renames a finished temporary file (written by a library that wants a path, e.g. GDAL) over
// `target` (or stages it, see Publish), removing the temporary on failure. Throws tg::Error.
void commitTempFile(const std::filesystem::path& temp, const std::filesystem::path& target, Publish publish = Publish::Now);

// The outputs of one build, published all or nothing. While a batch is active (one per process
// at a time; App::build makes one), files committed with Publish::WithBuild stay as finished
// temporary files next to their targets; publish() renames them all. Before the first rename
// every existing target is kept as a hard link (or a copy), so when a rename fails every
// target already replaced gets its old file back. Destroying a batch that was not published
// removes every staged temporary file: every old target is as it was. Thread-safe (tiles are
// written by worker threads).
std::filesystem::path stagedPath(const std::filesystem::path& target);

class PublishBatch {
 public:
  PublishBatch();  // becomes the active batch; throws std::logic_error when one is active already
  ~PublishBatch();
  PublishBatch(const PublishBatch&) = delete;
  PublishBatch& operator=(const PublishBatch&) = delete;

  [[nodiscard]] static PublishBatch* active();
  // Takes ownership of `temp`, to become `target` at publish() (a target staged twice keeps the
  // last temporary).
  void stage(const std::filesystem::path& temp, const std::filesystem::path& target);
  // Counts a file replaced before publish (Publish::InPlace).
  void notePlaced(const std::filesystem::path& file);
  // Renames every staged file over its target. Throws tg::Error naming the file that failed;
  // then no target is replaced (those renamed already are put back) and nothing is staged.
  void publish();

  // The staged targets, in staging order.
  [[nodiscard]] std::vector<std::filesystem::path> staged() const;
  // Files replaced in place so far: how many in each folder (absolute, normalised).
  [[nodiscard]] std::map<std::filesystem::path, std::size_t> placed() const;

 private:
  friend std::filesystem::path stagedPath(const std::filesystem::path& target);
  struct State;
  std::unique_ptr<State> s_;
};

// Where the content of `target` is now: its staged temporary file in the active batch, else
// `target` itself (for sizes and copies of a file written moments ago).
std::filesystem::path stagedPath(const std::filesystem::path& target);
// Throws tg::Error when `target` exists and is not a regular file (a device such as /dev/null, a
// FIFO, a socket, a folder or a symbolic link): writers replace only regular files.
void requireRegularTarget(const std::filesystem::path& target);
// A unique temporary path next to `target` (same filesystem so rename is atomic).
std::filesystem::path tempPathFor(const std::filesystem::path& target);

}  // namespace tg
