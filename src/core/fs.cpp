#include "egowam/core/fs.h"

#include <fcntl.h>  // AT_FDCWD
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>  // renameat2, RENAME_EXCHANGE
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "egowam/core/error.h"

namespace egowam::fs {
namespace stdfs = std::filesystem;

namespace {
std::string make_tmp_name(const std::string& final_path, const char* infix = ".tmp-") {
  static std::atomic<int> counter{0};
  return final_path + infix + std::to_string(getpid()) + "-" + std::to_string(counter++);
}
}  // namespace

AtomicPath::AtomicPath(std::string final_path) : final_(std::move(final_path)), tmp_(make_tmp_name(final_)) {
  stdfs::path parent = stdfs::path(final_).parent_path();
  if (!parent.empty()) ensure_dir(parent.string());
}

AtomicPath::~AtomicPath() {
  if (committed_) return;
  std::error_code ec;
  stdfs::remove_all(tmp_, ec);
}

void AtomicPath::commit() {
  std::error_code ec;
  if (stdfs::is_directory(final_, ec) && stdfs::is_directory(tmp_, ec)) {
    // A folder over a folder: swap the two in one step (renameat2's RENAME_EXCHANGE), then remove
    // the old one, now at tmp_. At every moment final_ is a whole folder, the old or the new; a
    // crash before the removal leaves the old one at tmp_, swept as a stale temporary.
    if (::renameat2(AT_FDCWD, tmp_.c_str(), AT_FDCWD, final_.c_str(), RENAME_EXCHANGE) == 0) {
      committed_ = true;
      stdfs::remove_all(tmp_, ec);
      return;
    }
    // A file system that cannot swap: the old folder moves aside first (kept, not deleted, until
    // the new one is in place; a crash in between leaves it at <final>.old-<pid>-<n>).
    const std::string old = make_tmp_name(final_, ".old-");
    stdfs::rename(final_, old, ec);
    if (ec) fail(final_, ": cannot move the old folder aside: ", ec.message());
    stdfs::rename(tmp_, final_, ec);
    if (ec) {
      std::error_code restore;
      stdfs::rename(old, final_, restore);
      fail(final_, ": cannot rename temporary output into place: ", ec.message());
    }
    committed_ = true;
    stdfs::remove_all(old, ec);
    return;
  }
  stdfs::rename(tmp_, final_, ec);
  if (ec) fail(final_, ": cannot rename temporary output into place: ", ec.message());
  committed_ = true;
}

void write_text_atomic(const std::string& path, const std::string& text) {
  AtomicPath out(path);
  {
    std::ofstream file(out.tmp(), std::ios::binary);
    if (!file) fail(path, ": cannot open for writing");
    file << text;
    file.flush();
    if (!file) fail(path, ": write failed: ", std::strerror(errno));
  }
  out.commit();
}

std::string read_text(const std::string& path) {
  // A folder opens as a stream and fails on the first read with libstdc++'s "basic_filebuf::underflow
  // ... Is a directory" (issue 46: --map, --extrinsics or --intrinsics given a folder).
  if (is_directory(path)) fail(path, ": is a folder, not a file");
  std::ifstream file(path, std::ios::binary);
  if (!file) fail(path, ": cannot open (", exists(path) ? "not readable" : "no such file", ")");
  std::ostringstream buffer;
  buffer << file.rdbuf();
  return buffer.str();
}

bool exists(const std::string& path) {
  std::error_code ec;
  return stdfs::exists(path, ec);
}

bool is_directory(const std::string& path) {
  std::error_code ec;
  return stdfs::is_directory(path, ec);
}

void ensure_dir(const std::string& path) {
  std::error_code ec;
  stdfs::create_directories(path, ec);
  if (ec) fail(path, ": cannot create directory: ", ec.message());
}

void check_output_apart(const std::string& out, const std::string& input) {
  if (input.empty() || out.empty()) return;
  auto resolved = [](const std::string& p) {
    std::error_code ec;
    std::string s = stdfs::weakly_canonical(stdfs::absolute(p), ec).lexically_normal().string();
    while (s.size() > 1 && s.back() == '/') s.pop_back();
    return s;
  };
  const std::string o = resolved(out), i = resolved(input);
  auto below = [](const std::string& a, const std::string& b) {  // a lies inside b
    return a.size() > b.size() && a.compare(0, b.size(), b) == 0 && (b == "/" || a[b.size()] == '/');
  };
  if (o == i) fail(out, ": the output is the input ", input, "; choose another folder");
  if (below(o, i)) fail(out, ": the output lies inside the input ", input, "; choose another folder");
  if (below(i, o))
    fail(out, ": the output holds the input ", input, " (replacing it would delete it); choose another folder");
}

std::string hash_hex(const void* data, size_t size) {
  uint64_t h = 1469598103934665603ull;
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    h ^= bytes[i];
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

uint32_t crc32c(const void* data, size_t size, uint32_t crc) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0x82F63B78u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
  return ~crc;
}

std::string join(const std::string& a, const std::string& b) {
  if (a.empty()) return b;
  return (stdfs::path(a) / b).string();
}

}  // namespace egowam::fs
