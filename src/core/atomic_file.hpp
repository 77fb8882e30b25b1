#pragma once
// Atomic file output: data is written to "<path>.partial-<pid>" next to the target and renamed
// over it only when complete, so an interrupted or failed write never leaves a file that looks
// finished. The temporary file is removed if the writer is destroyed without commit().
#include <filesystem>
#include <fstream>
#include <string>

namespace tg {

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target);  // creates parent folders; throws tg::Error
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ofstream& stream() { return out_; }
  [[nodiscard]] const std::filesystem::path& tempPath() const { return temp_; }
  [[nodiscard]] const std::filesystem::path& target() const { return target_; }
  // Flushes, checks the stream, renames into place. Throws tg::Error on any failure.
  void commit();

 private:
  std::filesystem::path target_, temp_;
  std::ofstream out_;
  bool committed_ = false;
};

// Renames a finished temporary file (written by a library that wants a path, e.g. GDAL) over
// `target`, removing the temporary on failure. Throws tg::Error.
void commitTempFile(const std::filesystem::path& temp, const std::filesystem::path& target);
// Throws tg::Error when `target` exists and is not a regular file (a device such as /dev/null, a
// FIFO, a socket, a folder or a symbolic link): writers replace only regular files.
void requireRegularTarget(const std::filesystem::path& target);
// A unique temporary path next to `target` (same filesystem so rename is atomic).
std::filesystem::path tempPathFor(const std::filesystem::path& target);

}  // namespace tg
