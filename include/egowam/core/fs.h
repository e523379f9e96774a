#pragma once
// File utilities. Every output is written to a temporary name beside its target and
// renamed on success, so a killed run never leaves a file that looks complete.
#include <cstddef>
#include <cstdint>
#include <string>

namespace egowam::fs {

/// A temporary sibling of `final_path`; removed on destruction unless commit() renamed it
/// onto `final_path`. Works for files and directories.
class AtomicPath {
 public:
  explicit AtomicPath(std::string final_path);
  ~AtomicPath();
  AtomicPath(const AtomicPath&) = delete;
  AtomicPath& operator=(const AtomicPath&) = delete;

  /// Where to write now.
  const std::string& tmp() const { return tmp_; }
  const std::string& final_path() const { return final_; }
  /// Renames tmp() onto final_path(), replacing what was there.
  void commit();

 private:
  std::string final_, tmp_;
  bool committed_ = false;
};

/// Writes `text` to `path` atomically.
void write_text_atomic(const std::string& path, const std::string& text);
/// Reads a whole file; throws egowam::Error naming the path if it cannot.
std::string read_text(const std::string& path);
bool exists(const std::string& path);
bool is_directory(const std::string& path);
/// Creates `path` and its parents if missing.
void ensure_dir(const std::string& path);
/// The one rule of every verb that writes a folder from inputs (issue 46): its output is never
/// an input, inside one, or a folder holding one, since replacing it would delete what it reads.
/// Throws naming both paths (compared after resolving links, `.` and `..`); an empty input is
/// skipped.
void check_output_apart(const std::string& out, const std::string& input);
/// FNV-1a 64 of `size` bytes as 16 hex digits: the content hash of caches and provenance.
std::string hash_hex(const void* data, size_t size);
/// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78) of `size` bytes, continuing from
/// `crc` (0 to start): TFRecord framing (train/metrics_log) and Zarr's crc32c codec (io/zarr).
uint32_t crc32c(const void* data, size_t size, uint32_t crc = 0);
/// Joins path components with '/'.
std::string join(const std::string& a, const std::string& b);

}  // namespace egowam::fs
