// Whole-file reads and crash-safe writes used by every reader and writer of smnet files.
#pragma once

#include <cstddef>
#include <string>

namespace smnet {

// Reads a whole file; throws InputError naming the path when it cannot.
std::string ReadFileToString(const std::string& path);

// Writes a file through `path.tmp`: Commit() fsyncs, renames onto `path` and fsyncs the directory,
// so a reader or a restart after kill -9 sees either the old file or the complete new one.
// A writer destroyed before Commit() removes the temporary file. Errors are InputErrors naming
// the path and the OS error.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(const std::string& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  void Write(const void* data, size_t size);
  void Commit();

 private:
  [[noreturn]] void Fail(const char* action, int error);

  std::string path_;
  std::string tmp_path_;
  int fd_ = -1;
};

// Fsyncs the directory holding `path`, which makes a rename or creation of `path` durable.
void SyncParentDirectory(const std::string& path);

// Renames a file or directory (atomic within one file system) and makes the rename durable; throws
// InputError naming both paths and the OS error.
void RenameDurably(const std::string& from, const std::string& to);

// Writes `size` bytes at `data` to `path` with an AtomicFileWriter.
void WriteFileAtomically(const std::string& path, const void* data, size_t size);
void WriteFileAtomically(const std::string& path, const std::string& bytes);

}  // namespace smnet
