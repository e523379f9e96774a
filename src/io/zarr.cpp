#include "egowam/io/zarr.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <new>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/npy.h"  // read_binary_file, write_binary_file_atomic

namespace egowam::io::zarr {
namespace {

using json = nlohmann::json;
constexpr uint64_t kAbsent = std::numeric_limits<uint64_t>::max();
// The fixed-size codecs' room over a chunk's expected size (a wrong data_type then reaches the
// size check, which says what was expected).
constexpr size_t kChunkSlack = size_t{1} << 20;

// A file read in pieces (a shard's index, then one inner chunk at a time), so that a shard of
// any size costs one inner chunk of memory, not the whole file.
class FileRange {
 public:
  FileRange(const std::string& path, uint64_t max_read)
      : path_(path), fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)), max_read_(max_read) {
    if (fd_ < 0 && errno == ENOENT) fail(path, ": no such file");
    if (fd_ < 0) fail(path, ": cannot open: ", std::strerror(errno));
    struct stat info {};
    if (fstat(fd_, &info) != 0 || S_ISDIR(info.st_mode)) {
      ::close(fd_);
      fail(path, ": cannot read", S_ISDIR(info.st_mode) ? ": is a folder, expected a chunk file" : "");
    }
    size_ = static_cast<uint64_t>(info.st_size);
  }
  ~FileRange() { ::close(fd_); }
  FileRange(const FileRange&) = delete;
  FileRange& operator=(const FileRange&) = delete;

  uint64_t size() const { return size_; }
  /// Bytes [offset, offset + n) of the file (the caller keeps them inside size()).
  std::vector<uint8_t> read(uint64_t offset, uint64_t n) const {
    if (n > max_read_)
      fail(path_, ": a chunk of ", n, " bytes at offset ", offset, " is larger than the ", max_read_ >> 20,
           " MiB a chunk may have here");
    std::vector<uint8_t> out(static_cast<size_t>(n));
    for (size_t done = 0; done < out.size();) {
      const ssize_t got = ::pread(fd_, out.data() + done, out.size() - done, static_cast<off_t>(offset + done));
      if (got < 0 && errno == EINTR) continue;
      if (got < 0) fail(path_, ": read failed: ", std::strerror(errno));
      if (got == 0) fail(path_, ": file ended at ", offset + done, " bytes (expected ", offset + n, ")");
      done += static_cast<size_t>(got);
    }
    return out;
  }

 private:
  std::string path_;
  int fd_;
  uint64_t max_read_;
  uint64_t size_ = 0;
};

int64_t product(const std::vector<int64_t>& v) {
  int64_t n = 1;
  for (int64_t x : v) n *= x;
  return n;
}

std::string shape_text(const std::vector<int64_t>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

uint64_t load_u64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
uint32_t load_u32(const uint8_t* p) { return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24; }
void store_u64(std::vector<uint8_t>& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void store_u32(std::vector<uint8_t>& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}

// The shape-like list `key` of `node` (non-negative integers).
std::vector<int64_t> read_extents(const json& node, const char* key, const std::string& where, bool positive) {
  auto it = node.find(key);
  if (it == node.end() || !it->is_array())
    fail(where, ": key '", key, "' = ", it == node.end() ? "(missing)" : it->dump(), ", expected a list of integers");
  std::vector<int64_t> out;
  for (const auto& v : *it) {
    if (!v.is_number_integer() || v.get<int64_t>() < (positive ? 1 : 0))
      fail(where, ": key '", key, "' = ", it->dump(), ", expected ", positive ? "positive" : "non-negative", " integers");
    out.push_back(v.get<int64_t>());
  }
  return out;
}

json read_json(const std::string& path) {
  if (!fs::exists(path)) fail(path, ": missing (not a Zarr v3 node)");
  std::string text = fs::read_text(path);
  json node;
  try {
    node = json::parse(text);
  } catch (const json::exception& e) {
    fail(path, ": invalid JSON: ", e.what());
  }
  if (!node.is_object()) fail(path, ": expected a JSON object");
  auto format = node.find("zarr_format");
  if (format == node.end() || *format != 3)
    fail(path, ": key 'zarr_format' = ", format == node.end() ? "(missing)" : format->dump(), ", expected 3");
  return node;
}

// The string at `key` of an object, `fallback` when absent; any other type is an error.
std::string text_at(const json& node, const char* key, const std::string& fallback, const std::string& where) {
  auto it = node.find(key);
  if (it == node.end()) return fallback;
  if (!it->is_string()) fail(where, ": key '", key, "' = ", it->dump().substr(0, 80), ", expected a string");
  return it->get<std::string>();
}

std::string codec_name(const json& codec, const std::string& where) {
  if (codec.is_string()) return codec.get<std::string>();
  if (!codec.is_object() || !codec.contains("name") || !codec["name"].is_string())
    fail(where, ": codec ", codec.dump().substr(0, 80), " has no name");
  return codec["name"].get<std::string>();
}

json codec_config(const json& codec) {
  if (codec.is_object() && codec.contains("configuration") && codec["configuration"].is_object())
    return codec["configuration"];
  return json::object();
}

// The element bytes of a fill value (little endian).
std::vector<uint8_t> fill_bytes(const json& fill, const DataType& t, const std::string& where) {
  std::vector<uint8_t> out(static_cast<size_t>(t.size), 0);
  if (fill.is_null()) return out;
  auto bad = [&] { fail(where, ": key 'fill_value' = ", fill.dump(), " does not suit data type ", t.name); };
  if (t.kind == Kind::kBool) {
    if (!fill.is_boolean()) bad();
    out[0] = fill.get<bool>() ? 1 : 0;
    return out;
  }
  if (t.kind == Kind::kFloat) {
    double v = 0;
    if (fill.is_number()) {
      v = fill.get<double>();
    } else if (fill.is_string()) {
      const std::string s = fill.get<std::string>();
      if (s == "NaN") v = std::numeric_limits<double>::quiet_NaN();
      else if (s == "Infinity") v = std::numeric_limits<double>::infinity();
      else if (s == "-Infinity") v = -std::numeric_limits<double>::infinity();
      else bad();
    } else {
      bad();
    }
    if (t.size == 4) {
      float f = static_cast<float>(v);
      std::memcpy(out.data(), &f, 4);
    } else {
      std::memcpy(out.data(), &v, 8);
    }
    return out;
  }
  if (!fill.is_number_integer()) bad();
  const uint64_t v = fill.is_number_unsigned() ? fill.get<uint64_t>() : static_cast<uint64_t>(fill.get<int64_t>());
  for (int i = 0; i < t.size; ++i) out[static_cast<size_t>(i)] = static_cast<uint8_t>(v >> (8 * i));
  return out;
}

// Calls fn(chunk_offset, array_offset, count) (elements) for each run of the last dimension of
// the block `block` at `origin` that lies inside `shape`.
template <typename Fn>
void for_each_run(const std::vector<int64_t>& shape, const std::vector<int64_t>& block,
                  const std::vector<int64_t>& origin, Fn&& fn) {
  const size_t nd = shape.size();
  if (nd == 0) {
    fn(0, 0, 1);
    return;
  }
  std::vector<int64_t> extent(nd);
  for (size_t d = 0; d < nd; ++d) {
    extent[d] = std::min(block[d], shape[d] - origin[d]);
    if (extent[d] <= 0) return;
  }
  std::vector<int64_t> idx(nd, 0);  // position inside the block, last dimension fixed at 0
  while (true) {
    int64_t chunk_off = 0, array_off = 0;
    for (size_t d = 0; d < nd; ++d) {
      chunk_off = chunk_off * block[d] + idx[d];
      array_off = array_off * shape[d] + origin[d] + idx[d];
    }
    fn(chunk_off, array_off, extent[nd - 1]);
    size_t d = nd - 1;
    while (d > 0) {
      --d;
      if (++idx[d] < extent[d]) break;
      idx[d] = 0;
      if (d == 0) return;
    }
    if (nd == 1) return;
  }
}

// Calls fn(position) for each chunk of a chunk grid over `shape`, in C order.
template <typename Fn>
void for_each_chunk(const std::vector<int64_t>& shape, const std::vector<int64_t>& chunk, Fn&& fn) {
  std::vector<int64_t> counts(shape.size());
  for (size_t d = 0; d < shape.size(); ++d) counts[d] = (shape[d] + chunk[d] - 1) / chunk[d];
  if (product(counts) == 0) return;
  std::vector<int64_t> idx(shape.size(), 0);
  while (true) {
    fn(static_cast<const std::vector<int64_t>&>(idx));
    int64_t d = static_cast<int64_t>(shape.size()) - 1;
    for (; d >= 0; --d) {
      if (++idx[static_cast<size_t>(d)] < counts[static_cast<size_t>(d)]) break;
      idx[static_cast<size_t>(d)] = 0;
    }
    if (d < 0) return;
  }
}

// Arrays are read whole: larger ones (or absurd shapes) are refused before any allocation.
constexpr int64_t kMaxElements = int64_t{1} << 28;
constexpr int64_t kMaxChunks = int64_t{1} << 22;

// prod(v), or -1 past `limit`.
int64_t bounded_product(const std::vector<int64_t>& v, int64_t limit) {
  int64_t n = 1;
  for (int64_t x : v) {
    if (x != 0 && n > limit / x) return -1;
    n *= x;
  }
  return n;
}

// A decoded chunk: raw little-endian elements, or byte strings.
struct Chunk {
  std::vector<uint8_t> raw;
  std::vector<std::string> items;
};

// zstd_decompress, with `over` ("" or a reason) said when the output passes `max_size`.
std::vector<uint8_t> zstd_decompress_to(const uint8_t* data, size_t size, size_t max_size, const std::string& what,
                                        const std::string& over);

class Decoder {
 public:
  /// `budget`: the bytes the array's variable-length items may still take once decoded
  /// (decremented here; nullptr: no budget).
  Decoder(const DataType& t, const std::string& what, const ReadLimits& limits, size_t* budget = nullptr)
      : type_(t), what_(what), limits_(limits), budget_(budget) {}

  // Runs `codecs` backwards over `bytes` into a chunk of `count` elements.
  Chunk decode(const json& codecs, std::vector<uint8_t> bytes, int64_t count) const {
    if (!codecs.is_array() || codecs.empty()) fail(what_, ": key 'codecs' = ", codecs.dump(), ", expected a list");
    for (size_t i = codecs.size(); i-- > 1;) bytes = bytes_to_bytes(codecs[i], std::move(bytes), count);
    if (budget_ && type_.size == 0) {
      if (bytes.size() > *budget_)
        fail(what_, ": the array's decoded items pass the ", limits_.array_bytes >> 20, " MiB an array may have here");
      *budget_ -= bytes.size();
    }
    return array_to_bytes(codecs[0], bytes, count);
  }

 private:
  std::vector<uint8_t> bytes_to_bytes(const json& codec, std::vector<uint8_t> bytes, int64_t count) const {
    const std::string name = codec_name(codec, what_);
    if (name == "zstd") {
      // Room past the expected size, so that a chunk of the wrong size (a wrong data_type)
      // reaches the size check below, which says what was expected.
      // Variable-length items: no more than the array's budget still allows.
      const size_t chunk_cap = static_cast<size_t>(limits_.chunk_bytes);
      if (type_.size > 0) {
        const size_t bound = 2 * static_cast<size_t>(count) * static_cast<size_t>(type_.size) + kChunkSlack;
        return zstd_decompress_to(bytes.data(), bytes.size(), bound, what_, "");
      }
      if (budget_ && *budget_ < chunk_cap)
        return zstd_decompress_to(bytes.data(), bytes.size(), *budget_, what_,
                                  ", what is left of the " + std::to_string(limits_.array_bytes >> 20) +
                                      " MiB an array may have here once decoded");
      return zstd_decompress_to(bytes.data(), bytes.size(), chunk_cap, what_, ", the most a chunk may decode to here");
    }
    if (name == "crc32c") {
      if (bytes.size() < 4) fail(what_, ": crc32c codec: ", bytes.size(), " bytes, shorter than the checksum");
      const size_t n = bytes.size() - 4;
      const uint32_t stored = load_u32(bytes.data() + n), actual = fs::crc32c(bytes.data(), n);
      if (stored != actual) fail(what_, ": crc32c mismatch (stored ", stored, ", computed ", actual, ")");
      bytes.resize(n);
      return bytes;
    }
    fail(what_, ": unsupported codec '", name, "' (supported: bytes, vlen-bytes, sharding_indexed, zstd, crc32c)");
  }

  Chunk array_to_bytes(const json& codec, const std::vector<uint8_t>& bytes, int64_t count) const {
    const std::string name = codec_name(codec, what_);
    Chunk out;
    if (name == "bytes") {
      if (type_.size == 0) fail(what_, ": codec 'bytes' on variable-length data (expected vlen-bytes)");
      const size_t want = static_cast<size_t>(count) * static_cast<size_t>(type_.size);
      if (bytes.size() != want)
        fail(what_, ": chunk holds ", bytes.size(), " bytes, expected ", want, " (", count, " x ", type_.name, ")");
      out.raw = bytes;
      const json config = codec_config(codec);
      const std::string endian = text_at(config, "endian", "little", what_);
      if (endian != "little" && endian != "big") fail(what_, ": bytes codec endian = '", endian, "'");
      if (endian == "big" && type_.size > 1)
        for (size_t i = 0; i < out.raw.size(); i += static_cast<size_t>(type_.size))
          std::reverse(out.raw.begin() + static_cast<std::ptrdiff_t>(i),
                       out.raw.begin() + static_cast<std::ptrdiff_t>(i) + type_.size);
      return out;
    }
    if (name == "vlen-bytes" || name == "vlen-utf8") {
      if (type_.size != 0) fail(what_, ": codec '", name, "' on fixed-size data type ", type_.name);
      if (bytes.size() < 4) fail(what_, ": vlen chunk of ", bytes.size(), " bytes has no item count");
      const uint32_t n = load_u32(bytes.data());
      if (static_cast<int64_t>(n) != count) fail(what_, ": vlen chunk holds ", n, " items, expected ", count);
      if (n > (bytes.size() - 4) / 4) fail(what_, ": vlen chunk of ", bytes.size(), " bytes cannot hold ", n, " items");
      size_t at = 4;
      out.items.reserve(n);
      for (uint32_t i = 0; i < n; ++i) {
        if (at + 4 > bytes.size()) fail(what_, ": vlen chunk truncated at item ", i, " of ", n);
        const uint32_t len = load_u32(bytes.data() + at);
        at += 4;
        if (len > bytes.size() - at) fail(what_, ": vlen item ", i, " claims ", len, " bytes, ", bytes.size() - at, " left");
        out.items.emplace_back(reinterpret_cast<const char*>(bytes.data() + at), len);
        at += len;
      }
      if (at != bytes.size()) fail(what_, ": vlen chunk has ", bytes.size() - at, " trailing bytes");
      return out;
    }
    fail(what_, ": unsupported codec '", name, "' as the first codec (supported: bytes, vlen-bytes, sharding_indexed)");
  }

  const DataType& type_;
  const std::string& what_;
  const ReadLimits& limits_;
  size_t* budget_;
};

}  // namespace

std::vector<uint8_t> zstd_compress(const void* data, size_t size, int level) {
  std::vector<uint8_t> out(ZSTD_compressBound(size));
  const size_t n = ZSTD_compress(out.data(), out.size(), data, size, level);
  if (ZSTD_isError(n)) fail("zstd compression failed: ", ZSTD_getErrorName(n));
  out.resize(n);
  return out;
}

std::vector<uint8_t> zstd_decompress(const uint8_t* data, size_t size, size_t max_size, const std::string& what) {
  return zstd_decompress_to(data, size, max_size, what, "");
}

namespace {

std::vector<uint8_t> zstd_decompress_to(const uint8_t* data, size_t size, size_t max_size, const std::string& what,
                                        const std::string& over) {
  std::unique_ptr<ZSTD_DStream, size_t (*)(ZSTD_DStream*)> stream(ZSTD_createDStream(), ZSTD_freeDStream);
  if (!stream) fail(what, ": cannot create a zstd stream");
  ZSTD_initDStream(stream.get());
  std::vector<uint8_t> out;
  ZSTD_inBuffer in{data, size, 0};
  std::vector<uint8_t> buffer(ZSTD_DStreamOutSize());
  size_t last = 0;
  // Frames follow one another until the input is used up and the decoder has nothing left to
  // flush (it then leaves part of the output buffer unused); `last` != 0: a frame is unfinished.
  while (true) {
    ZSTD_outBuffer ob{buffer.data(), buffer.size(), 0};
    last = ZSTD_decompressStream(stream.get(), &ob, &in);
    if (ZSTD_isError(last)) fail(what, ": zstd: ", ZSTD_getErrorName(last));
    if (out.size() + ob.pos > max_size) fail(what, ": zstd data decompresses past ", max_size, " bytes", over);
    out.insert(out.end(), buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(ob.pos));
    // Done when the input is used up and the last frame ended (0) or nothing was left to flush.
    // Called again after a frame that ended exactly at a full output buffer, the decoder would
    // start a next frame and ask for its header (non-zero): that is not a truncated frame.
    if (in.pos == in.size && (last == 0 || ob.pos < ob.size)) break;
  }
  if (last != 0) fail(what, ": zstd frame truncated (", size, " bytes)");
  return out;
}

}  // namespace

DataType data_type(const std::string& name, const std::string& where) {
  static const std::vector<DataType> types = {
      {"bool", Kind::kBool, 1},     {"int8", Kind::kInt, 1},     {"int16", Kind::kInt, 2},
      {"int32", Kind::kInt, 4},     {"int64", Kind::kInt, 8},    {"uint8", Kind::kUint, 1},
      {"uint16", Kind::kUint, 2},   {"uint32", Kind::kUint, 4},  {"uint64", Kind::kUint, 8},
      {"float32", Kind::kFloat, 4}, {"float64", Kind::kFloat, 8}};
  for (const auto& t : types)
    if (t.name == name) return t;
  if (name == "variable_length_bytes" || name == "bytes" || name == "vlen-bytes")
    return {"variable_length_bytes", Kind::kBytes, 0};
  fail(where, ": data type '", name, "' is not supported (bool, int8-64, uint8-64, float32/64, variable_length_bytes)");
}

Array Array::open(const std::string& dir, const ReadLimits& limits) {
  Array a;
  a.dir_ = dir;
  a.meta_path_ = fs::join(dir, "zarr.json");
  const json node = read_json(a.meta_path_);
  const std::string& where = a.meta_path_;
  if (text_at(node, "node_type", "", where) != "array")
    fail(where, ": key 'node_type' = ", node.contains("node_type") ? node["node_type"].dump() : "(missing)", ", expected \"array\"");
  a.shape_ = read_extents(node, "shape", where, false);
  const json& type = node.contains("data_type") ? node["data_type"] : json();
  if (type.is_string()) a.dtype_ = data_type(type.get<std::string>(), where);
  else if (type.is_object() && type.contains("name") && type["name"].is_string())
    a.dtype_ = data_type(type["name"].get<std::string>(), where);
  else
    fail(where, ": key 'data_type' = ", type.is_null() ? "(missing)" : type.dump(), ", expected a name");
  const json grid = node.value("chunk_grid", json());
  if (!grid.is_object() || text_at(grid, "name", "", where) != "regular")
    fail(where, ": key 'chunk_grid' = ", grid.dump().substr(0, 80), ", expected a regular grid");
  a.chunk_shape_ = read_extents(codec_config(grid), "chunk_shape", where + " chunk_grid", true);
  if (a.chunk_shape_.size() != a.shape_.size())
    fail(where, ": chunk_shape ", shape_text(a.chunk_shape_), " and shape ", shape_text(a.shape_), " differ in rank");
  const json keys = node.value("chunk_key_encoding", json{{"name", "default"}});
  const std::string encoding = keys.is_object() ? text_at(keys, "name", "", where) : std::string();
  const json key_config = codec_config(keys);
  if (encoding == "default") {
    a.key_prefix_ = "c";
    a.separator_ = '/';
  } else if (encoding == "v2") {
    a.key_prefix_ = "";
    a.separator_ = '.';
  } else {
    fail(where, ": key 'chunk_key_encoding' = ", keys.dump(), ", expected \"default\" or \"v2\"");
  }
  if (key_config.contains("separator")) {
    const std::string sep = key_config["separator"].is_string() ? key_config["separator"].get<std::string>() : "";
    if (sep != "/" && sep != ".") fail(where, ": chunk key separator = ", key_config["separator"].dump());
    a.separator_ = sep[0];
  }
  a.fill_ = node.value("fill_value", json());
  if (a.dtype_.kind != Kind::kBytes) (void)fill_bytes(a.fill_, a.dtype_, where);
  a.codecs_ = node.value("codecs", json());
  if (!a.codecs_.is_array() || a.codecs_.empty())
    fail(where, ": key 'codecs' = ", a.codecs_.is_null() ? "(missing)" : a.codecs_.dump().substr(0, 80), ", expected a list");
  a.attributes_ = node.value("attributes", json::object());
  // Whole-array reads: refuse what cannot sensibly be held, before allocating anything. A
  // number costs its stored bytes and the double or int64 it is read into; a variable-length
  // item a string (its bytes are counted against the same cap as they are decoded).
  const int64_t es = a.dtype_.size > 0 ? a.dtype_.size + 8 : static_cast<int64_t>(sizeof(std::string));
  const int64_t elements = bounded_product(a.shape_, kMaxElements);
  a.limits_ = limits;
  const int64_t cap = limits.array_bytes;
  if (elements < 0 || elements > cap / es)
    fail(where, ": shape ", shape_text(a.shape_), " of ", a.dtype_.name, " is larger than the ", cap >> 20,
         " MiB an array may have here");
  const int64_t chunk_elements = bounded_product(a.chunk_shape_, kMaxElements);
  if (chunk_elements < 0 || chunk_elements > cap / es)
    fail(where, ": chunk_shape ", shape_text(a.chunk_shape_), " is larger than ", cap >> 20, " MiB");
  std::vector<int64_t> counts(a.shape_.size());
  for (size_t d = 0; d < counts.size(); ++d) counts[d] = (a.shape_[d] + a.chunk_shape_[d] - 1) / a.chunk_shape_[d];
  if (bounded_product(counts, kMaxChunks) < 0)
    fail(where, ": shape ", shape_text(a.shape_), " in chunks of ", shape_text(a.chunk_shape_), " makes more than ",
         kMaxChunks, " chunks");
  return a;
}

int64_t Array::size() const { return product(shape_); }

namespace {

// The chunk file of grid position `pos` (default encoding: c/0/1; v2: 0.1; 0-d: c or 0).
std::string chunk_path(const std::string& dir, const std::string& prefix, char sep, const std::vector<int64_t>& pos) {
  std::string key = prefix;
  for (size_t i = 0; i < pos.size(); ++i) {
    if (!key.empty()) key += sep;
    key += std::to_string(pos[i]);
  }
  if (key.empty()) key = "0";
  return fs::join(dir, key);
}

// Reads one stored chunk (or shard) of `count` elements through `codecs`; calls put(chunk,
// block, origin_within_chunk) for each decoded piece: the whole chunk, or each present inner
// chunk of a shard.
template <typename Put>
void read_chunk(const std::string& file, const json& codecs, const DataType& type, const std::vector<int64_t>& chunk,
                const ReadLimits& limits, size_t* budget, Put&& put) {
  const FileRange in(file, static_cast<uint64_t>(limits.chunk_bytes));
  const std::string first = codec_name(codecs[0], file);
  if (first != "sharding_indexed") {
    Decoder decoder(type, file, limits, budget);
    put(decoder.decode(codecs, in.read(0, in.size()), product(chunk)), chunk, std::vector<int64_t>(chunk.size(), 0));
    return;
  }
  if (codecs.size() != 1) fail(file, ": sharding_indexed followed by other codecs is not supported");
  const json config = codec_config(codecs[0]);
  const std::vector<int64_t> inner = read_extents(config, "chunk_shape", file + " sharding_indexed", true);
  if (inner.size() != chunk.size()) fail(file, ": inner chunk_shape ", shape_text(inner), " and shard ", shape_text(chunk), " differ in rank");
  for (size_t d = 0; d < inner.size(); ++d)
    if (chunk[d] % inner[d] != 0)
      fail(file, ": shard shape ", shape_text(chunk), " is not a multiple of the inner chunk_shape ", shape_text(inner));
  const json inner_codecs = config.value("codecs", json());
  const json index_codecs = config.value("index_codecs", json());
  const std::string location = text_at(config, "index_location", "end", file);
  if (location != "end" && location != "start") fail(file, ": index_location = '", location, "'");
  std::vector<int64_t> counts(chunk.size());
  for (size_t d = 0; d < chunk.size(); ++d) counts[d] = chunk[d] / inner[d];
  const int64_t n_inner = bounded_product(counts, kMaxChunks);
  if (n_inner < 0) fail(file, ": shard ", shape_text(chunk), " in inner chunks of ", shape_text(inner), " makes more than ", kMaxChunks, " chunks");
  // The index: n_inner x (u64 offset, u64 nbytes) through index_codecs (bytes + optional crc32c).
  if (!index_codecs.is_array() || index_codecs.empty()) fail(file, ": sharding_indexed has no index_codecs");
  size_t index_size = static_cast<size_t>(n_inner) * 16;
  bool index_crc = false;
  for (size_t i = 0; i < index_codecs.size(); ++i) {
    const std::string name = codec_name(index_codecs[i], file);
    if (i == 0 && name == "bytes") continue;
    if (i > 0 && name == "crc32c") {
      index_crc = true;
      index_size += 4;
      continue;
    }
    fail(file, ": index codec '", name, "' is not supported (bytes, then optionally crc32c)");
  }
  const uint64_t file_size = in.size();
  if (file_size < index_size)
    fail(file, ": shard of ", file_size, " bytes is shorter than its index (", index_size, " bytes for ", n_inner, " chunks)");
  const uint64_t index_at = location == "end" ? file_size - index_size : 0;
  const std::vector<uint8_t> index_bytes = in.read(index_at, index_size);
  const uint8_t* index = index_bytes.data();
  if (index_crc) {
    const size_t n = index_size - 4;
    const uint32_t stored = load_u32(index + n), actual = fs::crc32c(index, n);
    if (stored != actual)
      fail(file, ": shard index crc32c mismatch (stored ", stored, ", computed ", actual, "): corrupted or truncated shard");
  }
  const uint64_t body_begin = location == "end" ? 0 : index_size;
  const uint64_t body_end = location == "end" ? index_at : file_size;
  Decoder decoder(type, file, limits, budget);
  int64_t i = -1;
  for_each_chunk(chunk, inner, [&](const std::vector<int64_t>& position) {
    ++i;
    const uint64_t offset = load_u64(index + 16 * i), nbytes = load_u64(index + 16 * i + 8);
    if (offset == kAbsent && nbytes == kAbsent) return;
    if (offset < body_begin || offset > body_end || nbytes > body_end - offset)
      fail(file, ": inner chunk ", i, " at offset ", offset, " + ", nbytes, " bytes lies outside the shard's data (",
           body_begin, "..", body_end, ")");
    std::vector<uint8_t> body = in.read(offset, nbytes);
    std::vector<int64_t> origin(chunk.size());
    for (size_t d = 0; d < chunk.size(); ++d) origin[d] = position[d] * inner[d];
    put(decoder.decode(inner_codecs, std::move(body), product(inner)), inner, origin);
  });
}

// Decodes every stored chunk of an array (a missing chunk file is all fill value) and calls
// copy(chunk, chunk_offset, array_offset, count) for each run of elements inside the array.
template <typename Copy>
void walk_chunks(const std::string& dir, const std::string& prefix, char sep, const std::vector<int64_t>& shape,
                 const std::vector<int64_t>& chunk_shape, const json& codecs, const DataType& type,
                 const ReadLimits& limits, size_t* budget, Copy&& copy) {
  for_each_chunk(shape, chunk_shape, [&](const std::vector<int64_t>& pos) {
    const std::string file = chunk_path(dir, prefix, sep, pos);
    if (!fs::exists(file)) return;
    std::vector<int64_t> chunk_origin(pos.size());
    for (size_t d = 0; d < pos.size(); ++d) chunk_origin[d] = pos[d] * chunk_shape[d];
    read_chunk(file, codecs, type, chunk_shape, limits, budget,
               [&](const Chunk& c, const std::vector<int64_t>& block, const std::vector<int64_t>& origin) {
                 std::vector<int64_t> at(origin.size());
                 for (size_t d = 0; d < origin.size(); ++d) at[d] = chunk_origin[d] + origin[d];
                 for_each_run(shape, block, at,
                              [&](int64_t src, int64_t dst, int64_t count) { copy(c, src, dst, count); });
               });
  });
}

// Runs a whole-array read; running out of memory is one line naming the array, not bad_alloc.
template <typename F>
auto guard_memory(const std::string& where, const std::vector<int64_t>& shape, const std::string& type, F&& read) {
  try {
    return read();
  } catch (const std::bad_alloc&) {
    fail(where, ": out of memory reading the array (shape ", shape_text(shape), " of ", type, ")");
  }
}

}  // namespace

std::vector<uint8_t> Array::read_raw() const {
  if (dtype_.kind == Kind::kBytes) fail(meta_path_, ": variable-length bytes array read as numbers");
  const std::vector<uint8_t> fill = fill_bytes(fill_, dtype_, meta_path_);
  const size_t es = static_cast<size_t>(dtype_.size);
  const int64_t n = size();
  std::vector<uint8_t> out(static_cast<size_t>(n) * es);
  for (int64_t i = 0; i < n; ++i) std::memcpy(out.data() + static_cast<size_t>(i) * es, fill.data(), es);
  walk_chunks(dir_, key_prefix_, separator_, shape_, chunk_shape_, codecs_, dtype_, limits_, nullptr,
              [&](const Chunk& c, int64_t src, int64_t dst, int64_t count) {
                std::memcpy(out.data() + static_cast<size_t>(dst) * es, c.raw.data() + static_cast<size_t>(src) * es,
                            static_cast<size_t>(count) * es);
              });
  return out;
}

std::vector<double> Array::read_double() const {
  return guard_memory(meta_path_, shape_, dtype_.name, [&] {
    const std::vector<uint8_t> raw = read_raw();
    const size_t es = static_cast<size_t>(dtype_.size);
    const size_t n = raw.size() / es;
    std::vector<double> out(n);
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* p = raw.data() + i * es;
      uint64_t bits = 0;
      for (size_t b = es; b-- > 0;) bits = (bits << 8) | p[b];
      switch (dtype_.kind) {
        case Kind::kFloat:
          if (es == 4) {
            float f;
            std::memcpy(&f, p, 4);
            out[i] = f;
          } else {
            std::memcpy(&out[i], p, 8);
          }
          break;
        case Kind::kInt: {
          const int shift = static_cast<int>(64 - 8 * es);
          out[i] = static_cast<double>(static_cast<int64_t>(bits << shift) >> shift);
          break;
        }
        default:
          out[i] = static_cast<double>(bits);
      }
    }
    return out;
  });
}

std::vector<int64_t> Array::read_int64() const {
  return guard_memory(meta_path_, shape_, dtype_.name, [&] {
    if (dtype_.kind == Kind::kFloat) fail(meta_path_, ": data type ", dtype_.name, ", expected an integer array");
    const std::vector<uint8_t> raw = read_raw();
    const size_t es = static_cast<size_t>(dtype_.size);
    std::vector<int64_t> out(raw.size() / es);
    for (size_t i = 0; i < out.size(); ++i) {
      uint64_t bits = 0;
      for (size_t b = es; b-- > 0;) bits = (bits << 8) | raw[i * es + b];
      const int shift = static_cast<int>(64 - 8 * es);
      out[i] = dtype_.kind == Kind::kInt ? static_cast<int64_t>(bits << shift) >> shift : static_cast<int64_t>(bits);
    }
    return out;
  });
}

std::vector<std::string> Array::read_bytes() const {
  return guard_memory(meta_path_, shape_, dtype_.name, [&] {
    if (dtype_.kind != Kind::kBytes) fail(meta_path_, ": data type ", dtype_.name, ", expected variable_length_bytes");
    std::vector<std::string> out(static_cast<size_t>(size()),
                                 fill_.is_string() ? fill_.get<std::string>() : std::string());
    // The items' bytes, as decoded, share the array's cap with the strings that hold them.
    size_t budget = static_cast<size_t>(limits_.array_bytes) - out.size() * sizeof(std::string);
    walk_chunks(dir_, key_prefix_, separator_, shape_, chunk_shape_, codecs_, dtype_, limits_, &budget,
                [&](const Chunk& c, int64_t src, int64_t dst, int64_t count) {
                  for (int64_t k = 0; k < count; ++k) out[static_cast<size_t>(dst + k)] = c.items[static_cast<size_t>(src + k)];
                });
    return out;
  });
}

Group Group::open(const std::string& dir) {
  Group g;
  g.dir_ = dir;
  const std::string path = fs::join(dir, "zarr.json");
  if (!fs::is_directory(dir)) fail(dir, ": not a folder (expected a Zarr v3 group)");
  const json node = read_json(path);
  if (text_at(node, "node_type", "", path) != "group")
    fail(path, ": key 'node_type' = ", node.contains("node_type") ? node["node_type"].dump() : "(missing)", ", expected \"group\"");
  g.attributes_ = node.value("attributes", json::object());
  if (!g.attributes_.is_object()) fail(path, ": key 'attributes' = ", g.attributes_.dump().substr(0, 60), ", expected an object");
  return g;
}

bool Group::contains(const std::string& key) const { return fs::exists(fs::join(fs::join(dir_, key), "zarr.json")); }

Array Group::array(const std::string& key) const {
  if (!contains(key)) fail(dir_, ": no array '", key, "'");
  return Array::open(fs::join(dir_, key));
}

std::vector<std::string> Group::array_names() const {
  std::vector<std::string> out;
  for (const auto& item : std::filesystem::directory_iterator(dir_))
    if (item.is_directory() && fs::exists(fs::join(item.path().string(), "zarr.json")))
      out.push_back(item.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// ---- writing ----

namespace {

json sharded_codecs(const std::vector<int64_t>& inner, bool vlen, int level) {
  json inner_codecs = json::array();
  if (vlen) inner_codecs.push_back({{"name", "vlen-bytes"}});
  else inner_codecs.push_back({{"name", "bytes"}, {"configuration", {{"endian", "little"}}}});
  inner_codecs.push_back({{"name", "zstd"}, {"configuration", {{"level", level}, {"checksum", false}}}});
  return json::array({{{"name", "sharding_indexed"},
                       {"configuration",
                        {{"chunk_shape", inner},
                         {"codecs", inner_codecs},
                         {"index_codecs", json::array({{{"name", "bytes"}, {"configuration", {{"endian", "little"}}}},
                                                       {{"name", "crc32c"}}})},
                         {"index_location", "end"}}}}});
}

void write_array_meta(const std::string& dir, const std::vector<int64_t>& shape, const std::string& type,
                      const json& fill, const json& codecs) {
  json meta = {{"zarr_format", 3},
               {"node_type", "array"},
               {"shape", shape},
               {"data_type", type},
               {"chunk_grid", {{"name", "regular"}, {"configuration", {{"chunk_shape", shape}}}}},
               {"chunk_key_encoding", {{"name", "default"}, {"configuration", {{"separator", "/"}}}}},
               {"fill_value", fill},
               {"codecs", codecs},
               {"attributes", json::object()},
               {"dimension_names", nullptr}};
  fs::write_text_atomic(fs::join(dir, "zarr.json"), meta.dump(2) + "\n");
}

// Assembles a shard from encoded inner chunks (empty = omitted) and writes it.
void write_shard(const std::string& dir, size_t rank, const std::vector<std::vector<uint8_t>>& bodies) {
  std::vector<uint8_t> shard, index;
  for (const auto& body : bodies) {
    if (body.empty()) {
      store_u64(index, kAbsent);
      store_u64(index, kAbsent);
      continue;
    }
    store_u64(index, shard.size());
    store_u64(index, body.size());
    shard.insert(shard.end(), body.begin(), body.end());
  }
  store_u32(index, fs::crc32c(index.data(), index.size()));
  shard.insert(shard.end(), index.begin(), index.end());
  std::string file = fs::join(dir, "c");
  for (size_t d = 0; d < std::max<size_t>(rank, 1); ++d) file = fs::join(file, "0");
  fs::ensure_dir(std::filesystem::path(file).parent_path().string());
  write_binary_file_atomic(file, shard);
}

std::vector<int64_t> checked_inner(const std::vector<int64_t>& shape, const WriteSpec& spec, const std::string& where) {
  if (spec.inner_chunk.size() != shape.size())
    fail(where, ": inner chunk ", shape_text(spec.inner_chunk), " does not match the rank of shape ", shape_text(shape));
  for (size_t d = 0; d < shape.size(); ++d)
    if (spec.inner_chunk[d] < 1 || shape[d] % spec.inner_chunk[d] != 0)
      fail(where, ": shape ", shape_text(shape), " is not a multiple of the inner chunk ", shape_text(spec.inner_chunk));
  return spec.inner_chunk;
}

}  // namespace

void write_group(const std::string& group_dir, const json& attributes) {
  fs::ensure_dir(group_dir);
  json node = {{"zarr_format", 3}, {"node_type", "group"}, {"attributes", attributes}};
  fs::write_text_atomic(fs::join(group_dir, "zarr.json"), node.dump(2) + "\n");
}

void write_array(const std::string& group_dir, const std::string& key, const DataType& dtype,
                 const std::vector<int64_t>& shape, const void* data, const WriteSpec& spec) {
  const std::string dir = fs::join(group_dir, key);
  if (dtype.kind == Kind::kBytes) fail(dir, ": write_array needs a fixed-size data type");
  const std::vector<int64_t> inner = checked_inner(shape, spec, dir);
  fs::ensure_dir(dir);
  const size_t es = static_cast<size_t>(dtype.size);
  const auto* src = static_cast<const uint8_t*>(data);
  std::vector<std::vector<uint8_t>> bodies;
  std::vector<uint8_t> block(static_cast<size_t>(product(inner)) * es);
  for_each_chunk(shape, inner, [&](const std::vector<int64_t>& pos) {
    std::vector<int64_t> origin(pos.size());
    for (size_t d = 0; d < pos.size(); ++d) origin[d] = pos[d] * inner[d];
    for_each_run(shape, inner, origin, [&](int64_t dst, int64_t at, int64_t count) {
      std::memcpy(block.data() + static_cast<size_t>(dst) * es, src + static_cast<size_t>(at) * es,
                  static_cast<size_t>(count) * es);
    });
    const bool all_fill = std::all_of(block.begin(), block.end(), [](uint8_t b) { return b == 0; });
    bodies.push_back(all_fill ? std::vector<uint8_t>() : zstd_compress(block.data(), block.size(), spec.zstd_level));
  });
  write_shard(dir, shape.size(), bodies);
  write_array_meta(dir, shape, dtype.name, dtype.kind == Kind::kFloat ? json(0.0) : json(0), sharded_codecs(inner, false, spec.zstd_level));
}

void write_bytes_array(const std::string& group_dir, const std::string& key, const std::vector<std::string>& items,
                       const WriteSpec& spec) {
  const std::string dir = fs::join(group_dir, key);
  const std::vector<int64_t> shape = {static_cast<int64_t>(items.size())};
  const std::vector<int64_t> inner = checked_inner(shape, spec, dir);
  fs::ensure_dir(dir);
  std::vector<std::vector<uint8_t>> bodies;
  for (int64_t at = 0; at < shape[0]; at += inner[0]) {
    std::vector<uint8_t> block;
    store_u32(block, static_cast<uint32_t>(inner[0]));
    bool all_fill = true;
    for (int64_t k = at; k < at + inner[0]; ++k) {
      const std::string& item = items[static_cast<size_t>(k)];
      all_fill = all_fill && item.empty();
      store_u32(block, static_cast<uint32_t>(item.size()));
      block.insert(block.end(), item.begin(), item.end());
    }
    bodies.push_back(all_fill ? std::vector<uint8_t>() : zstd_compress(block.data(), block.size(), spec.zstd_level));
  }
  write_shard(dir, 1, bodies);
  write_array_meta(dir, shape, "variable_length_bytes", "", sharded_codecs(inner, true, spec.zstd_level));
}

}  // namespace egowam::io::zarr
