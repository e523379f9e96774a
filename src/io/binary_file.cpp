// Whole-file binary I/O shared by the npy, npz, safetensors and HDF5 code (declared in npy.h),
// with the system's reason (errno) in every error.
#include "egowam/io/npy.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

namespace egowam::io {

std::vector<uint8_t> read_binary_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 && errno == ENOENT) fail(path, ": no such file");
  if (fd < 0) fail(path, ": cannot open: ", std::strerror(errno));
  struct stat info {};
  if (fstat(fd, &info) != 0 || S_ISDIR(info.st_mode)) {
    const int error = S_ISDIR(info.st_mode) ? EISDIR : errno;
    ::close(fd);
    fail(path, ": cannot read: ", std::strerror(error), S_ISDIR(info.st_mode) ? ", expected a file" : "");
  }
  std::vector<uint8_t> bytes;
  bytes.reserve(static_cast<size_t>(info.st_size));
  uint8_t buffer[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buffer, sizeof(buffer));
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error = errno;
      ::close(fd);
      fail(path, ": read failed: ", std::strerror(error));
    }
    bytes.insert(bytes.end(), buffer, buffer + n);
  }
  ::close(fd);
  return bytes;
}

void write_binary_file_atomic(const std::string& path, const void* data, size_t size) {
  fs::AtomicPath out(path);
  const int fd = ::open(out.tmp().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail(path, ": cannot open for writing: ", std::strerror(errno));
  const auto* p = static_cast<const uint8_t*>(data);
  size_t left = size;
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = n < 0 ? errno : EIO;
      ::close(fd);
      fail(path, ": write failed: ", std::strerror(error));
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  if (::close(fd) != 0) fail(path, ": write failed: ", std::strerror(errno));
  out.commit();
}

void write_binary_file_atomic(const std::string& path, const std::vector<uint8_t>& bytes) {
  write_binary_file_atomic(path, bytes.data(), bytes.size());
}

}  // namespace egowam::io
