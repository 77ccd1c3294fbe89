#include "common/file_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/error.h"

namespace smnet {

std::string ReadFileToString(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read failed");
  return buffer.str();
}

AtomicFileWriter::AtomicFileWriter(const std::string& path) : path_(path), tmp_path_(path + ".tmp") {
  fd_ = ::open(tmp_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) Fail("create", errno);
}

AtomicFileWriter::~AtomicFileWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(tmp_path_.c_str());
  }
}

void AtomicFileWriter::Fail(const char* action, int error) {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  ::unlink(tmp_path_.c_str());
  throw InputError(path_ + ": cannot " + action + " " + tmp_path_ + ": " + std::strerror(error));
}

void AtomicFileWriter::Write(const void* data, size_t size) {
  SMNET_CHECK_MSG(fd_ >= 0, "Write after Commit");
  const char* bytes = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd_, bytes, size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) Fail("write", errno);
    bytes += n;
    size -= static_cast<size_t>(n);
  }
}

void AtomicFileWriter::Commit() {
  SMNET_CHECK_MSG(fd_ >= 0, "Commit twice");
  if (::fsync(fd_) != 0) Fail("fsync", errno);
  const int closed = ::close(fd_);
  fd_ = -1;
  if (closed != 0) Fail("close", errno);
  if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0) Fail("rename into place", errno);
  SyncParentDirectory(path_);
}

void SyncParentDirectory(const std::string& path) {
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

void RenameDurably(const std::string& from, const std::string& to) {
  if (std::rename(from.c_str(), to.c_str()) != 0) {
    throw InputError(from + ": cannot rename to " + to + ": " + std::strerror(errno));
  }
  SyncParentDirectory(to);
  SyncParentDirectory(from);
}

void WriteFileAtomically(const std::string& path, const void* data, size_t size) {
  AtomicFileWriter writer(path);
  writer.Write(data, size);
  writer.Commit();
}

void WriteFileAtomically(const std::string& path, const std::string& bytes) {
  WriteFileAtomically(path, bytes.data(), bytes.size());
}

}  // namespace smnet
