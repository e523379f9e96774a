// The .npz container: a zip of "<key>.npy" members (np.savez stores them,
// np.savez_compressed deflates them), read and written in memory through libzip.
#include <zip.h>

#include <cstdint>
#include <ctime>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "egowam/core/error.h"
#include "egowam/io/npy.h"

namespace egowam::io {
namespace {

// Deflate expands at most ~1032:1, so the members of an archive of n bytes hold at most
// 1032 * n bytes; the slack covers tiny archives. Declared sizes beyond that are corrupt (or
// hostile) headers, refused before anything is allocated.
constexpr uint64_t kMaxExpansion = 1032;
constexpr uint64_t kExpansionSlack = uint64_t{1} << 20;

struct ArchiveDiscard {
  void operator()(zip_t* archive) const { zip_discard(archive); }
};
struct SourceFree {
  void operator()(zip_source_t* source) const { zip_source_free(source); }
};
struct FileClose {
  void operator()(zip_file_t* file) const { zip_fclose(file); }
};
using Archive = std::unique_ptr<zip_t, ArchiveDiscard>;
using Source = std::unique_ptr<zip_source_t, SourceFree>;
using File = std::unique_ptr<zip_file_t, FileClose>;

// An owned zip_error_t.
class ZipError {
 public:
  ZipError() { zip_error_init(&error_); }
  ~ZipError() { zip_error_fini(&error_); }
  ZipError(const ZipError&) = delete;
  ZipError& operator=(const ZipError&) = delete;
  zip_error_t* get() { return &error_; }

 private:
  zip_error_t error_;
};

std::string libzip_says(zip_error_t* error) { return std::string("libzip: ") + zip_error_strerror(error); }

// Why reading a member failed, in the words of the other npy/npz messages.
std::string read_problem(zip_error_t* error) {
  const std::string why = libzip_says(error);
  switch (zip_error_code_zip(error)) {
    case ZIP_ER_CRC: return "CRC-32 mismatch (corrupt member; " + why + ")";
    case ZIP_ER_ZLIB:
    case ZIP_ER_COMPRESSED_DATA: return "corrupt deflate stream (" + why + ")";
    case ZIP_ER_EOF: return "member data runs past the end of the archive (truncated; " + why + ")";
    case ZIP_ER_INCONS: return "member disagrees with its zip headers (" + why + ")";
    default: return "cannot read member (" + why + ")";
  }
}

// One member's uncompressed bytes.
// `used` counts the uncompressed bytes of the archive's members so far, against `limit`.
std::vector<uint8_t> read_member(zip_t* archive, zip_uint64_t index, const zip_stat_t& st, uint64_t limit,
                                 uint64_t& used, uint64_t archive_size, const std::string& where) {
  constexpr zip_uint64_t kNeeded = ZIP_STAT_SIZE | ZIP_STAT_COMP_SIZE | ZIP_STAT_COMP_METHOD;
  if ((st.valid & kNeeded) != kNeeded) fail(where, ": zip directory entry lacks sizes or compression method");
  if ((st.valid & ZIP_STAT_ENCRYPTION_METHOD) && st.encryption_method != ZIP_EM_NONE)
    fail(where, ": member is encrypted");
  if (st.comp_method != ZIP_CM_STORE && st.comp_method != ZIP_CM_DEFLATE)
    fail(where, ": unsupported zip compression method ", st.comp_method, " (stored or deflated only)");
  if (st.comp_method == ZIP_CM_STORE && st.comp_size != st.size)
    fail(where, ": stored member sizes disagree (", st.comp_size, " vs ", st.size, ")");
  if (st.size > limit - used)
    fail(where, ": implausible uncompressed size ", st.size, " (", st.comp_size, " bytes compressed) in a ",
         archive_size, "-byte archive", used ? " after " + std::to_string(used) + " bytes of other members" : "");
  used += st.size;

  File file(zip_fopen_index(archive, index, 0));
  if (!file) fail(where, ": cannot open member (", libzip_says(zip_get_error(archive)), ")");
  std::vector<uint8_t> out(static_cast<size_t>(st.size));
  size_t got = 0;
  while (got < out.size()) {
    const zip_int64_t n = zip_fread(file.get(), out.data() + got, out.size() - got);
    if (n < 0) fail(where, ": ", read_problem(zip_file_get_error(file.get())));
    if (n == 0) fail(where, ": member ends after ", got, " of its declared ", out.size(), " bytes (truncated)");
    got += static_cast<size_t>(n);
  }
  // libzip checks the CRC-32 (and the length) on the read that reaches the end of the data.
  uint8_t extra;
  const zip_int64_t n = zip_fread(file.get(), &extra, 1);
  if (n < 0) fail(where, ": ", read_problem(zip_file_get_error(file.get())));
  if (n > 0) fail(where, ": member holds more than its declared ", out.size(), " bytes");
  return out;
}

// DOS timestamps are local time; this time_t is 1980-01-01 00:00 local, the zip epoch, so
// the archive's bytes depend only on its contents.
time_t zip_epoch() {
  std::tm tm{};
  tm.tm_year = 80;
  tm.tm_mon = 0;
  tm.tm_mday = 1;
  tm.tm_isdst = -1;
  const time_t t = std::mktime(&tm);
  return t == static_cast<time_t>(-1) ? 315532800 : t;
}

// The archive image; `target` names it in error messages (the path, or "serialize_npz").
std::vector<uint8_t> build_npz(const std::map<std::string, NpyArray>& arrays, bool compress,
                               const std::string& target) {
  // libzip writes nothing at all for an archive without members; NumPy writes the bare
  // 22-byte end-of-central-directory record, and so do we.
  if (arrays.empty()) return {0x50, 0x4b, 0x05, 0x06, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};

  ZipError error;
  Source buffer(zip_source_buffer_create(nullptr, 0, 0, error.get()));
  if (!buffer) fail(target, ": cannot create an in-memory zip archive (", libzip_says(error.get()), ")");
  Archive archive(zip_open_from_source(buffer.get(), ZIP_TRUNCATE, error.get()));
  if (!archive) fail(target, ": cannot create an in-memory zip archive (", libzip_says(error.get()), ")");
  zip_source_keep(buffer.get());  // the archive now holds one reference, `buffer` the other

  static const time_t epoch = zip_epoch();
  std::vector<std::vector<uint8_t>> images;  // must outlive zip_close, which reads them
  images.reserve(arrays.size());
  for (const auto& [key, array] : arrays) {
    const std::string name = key + ".npy";
    const std::string where = target + ":" + name;
    images.push_back(serialize_npy(array));
    zip_source_t* member = zip_source_buffer_create(images.back().data(), images.back().size(), 0, error.get());
    if (!member) fail(where, ": cannot create zip member (", libzip_says(error.get()), ")");
    const zip_int64_t index = zip_file_add(archive.get(), name.c_str(), member, ZIP_FL_ENC_UTF_8);
    if (index < 0) {
      zip_source_free(member);  // not taken over on failure
      fail(where, ": cannot add zip member (", libzip_says(zip_get_error(archive.get())), ")");
    }
    const auto i = static_cast<zip_uint64_t>(index);
    check(zip_set_file_compression(archive.get(), i, compress ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0) == 0, where,
          ": cannot set zip compression (", libzip_says(zip_get_error(archive.get())), ")");
    check(zip_file_set_mtime(archive.get(), i, epoch, 0) == 0, where, ": cannot set zip timestamp (",
          libzip_says(zip_get_error(archive.get())), ")");
  }
  if (zip_close(archive.get()) != 0)
    fail(target, ": cannot write zip archive (", libzip_says(zip_get_error(archive.get())), ")");
  archive.release();  // zip_close freed it

  // Read the finished archive back out of the buffer source.
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_source_stat(buffer.get(), &st) != 0 || !(st.valid & ZIP_STAT_SIZE))
    fail(target, ": cannot size the written zip archive (", libzip_says(zip_source_error(buffer.get())), ")");
  if (zip_source_open(buffer.get()) != 0)
    fail(target, ": cannot reopen the written zip archive (", libzip_says(zip_source_error(buffer.get())), ")");
  std::vector<uint8_t> out(static_cast<size_t>(st.size));
  size_t got = 0;
  while (got < out.size()) {
    const zip_int64_t n = zip_source_read(buffer.get(), out.data() + got, out.size() - got);
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  const std::string problem = got == out.size() ? "" : libzip_says(zip_source_error(buffer.get()));
  zip_source_close(buffer.get());
  if (!problem.empty())
    fail(target, ": read back ", got, " of ", out.size(), " bytes of the written zip archive (", problem, ")");
  return out;
}

}  // namespace

std::map<std::string, NpyArray> parse_npz(const uint8_t* bytes, size_t size, const std::string& source) {
  // The smallest zip is its 22-byte end-of-central-directory record (libzip would take an
  // empty input for an empty archive).
  if (size < 22) fail(source, ": not a zip/.npz archive (", size, " bytes)");
  ZipError error;
  Source buffer(zip_source_buffer_create(bytes, size, 0, error.get()));
  if (!buffer) fail(source, ": cannot read zip/.npz archive (", libzip_says(error.get()), ")");
  Archive archive(zip_open_from_source(buffer.get(), ZIP_RDONLY, error.get()));
  if (!archive) {
    if (zip_error_code_zip(error.get()) == ZIP_ER_NOZIP)
      fail(source, ": not a zip/.npz archive, or a truncated one (", libzip_says(error.get()), ")");
    fail(source, ": corrupt zip/.npz archive (", libzip_says(error.get()), ")");
  }
  buffer.release();  // owned by the archive now

  const zip_int64_t count = zip_get_num_entries(archive.get(), 0);
  check(count >= 0, source, ": cannot count zip members (", libzip_says(zip_get_error(archive.get())), ")");
  const uint64_t limit = static_cast<uint64_t>(size) * kMaxExpansion + kExpansionSlack;
  uint64_t used = 0;
  std::map<std::string, NpyArray> arrays;
  for (zip_uint64_t i = 0; i < static_cast<zip_uint64_t>(count); ++i) {
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(archive.get(), i, 0, &st) != 0)
      fail(source, ": cannot read zip directory entry ", i, " (", libzip_says(zip_get_error(archive.get())), ")");
    if (!(st.valid & ZIP_STAT_NAME) || !st.name) fail(source, ": zip directory entry ", i, " has no name");
    const std::string name = st.name;
    const std::string where = source + ":" + name;
    std::vector<uint8_t> image = read_member(archive.get(), i, st, limit, used, size, where);
    std::string key = name;
    if (key.size() >= 4 && key.compare(key.size() - 4, 4, ".npy") == 0) key.resize(key.size() - 4);
    if (arrays.count(key)) fail(where, ": a second member for array '", key, "'");
    arrays[key] = parse_npy(image.data(), image.size(), where);
  }
  return arrays;
}

std::map<std::string, NpyArray> read_npz(const std::string& path) {
  std::vector<uint8_t> bytes = read_binary_file(path);
  return parse_npz(bytes.data(), bytes.size(), path);
}

std::vector<uint8_t> serialize_npz(const std::map<std::string, NpyArray>& arrays, bool compress) {
  return build_npz(arrays, compress, "serialize_npz");
}

void write_npz(const std::string& path, const std::map<std::string, NpyArray>& arrays, bool compress) {
  write_binary_file_atomic(path, build_npz(arrays, compress, path));
}

}  // namespace egowam::io
