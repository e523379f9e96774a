#pragma once
// Zarr v3 stores on the local file system: the subset EgoVerse episodes use (docs/egoverse.md),
// written from the Zarr v3 specification (no Zarr library in Debian).
//
//   <group>/zarr.json            {"zarr_format": 3, "node_type": "group", "attributes": {...}}
//   <group>/<key>/zarr.json      an array: shape, data_type, chunk_grid (regular),
//                                chunk_key_encoding (default "c/i/j", or v2 "i.j"), fill_value, codecs
//   <group>/<key>/c/<i>/<j>...   one file per chunk (or shard); a missing file is all fill value
//
// Codecs: array->bytes `bytes` (endian little|big) and `vlen-bytes` (u32 count, then per item u32
// length + bytes), `sharding_indexed` (inner chunk grid, inner codecs, index codecs, index at the
// start or end: per inner chunk u64 offset + u64 nbytes, (2^64-1, 2^64-1) = all fill value;
// bodies in any order); bytes->bytes `zstd` (streaming, frames without a content size) and
// `crc32c` (4-byte little-endian checksum after the data). Data types: bool, int8/16/32/64,
// uint8/16/32/64, float32/64, and variable_length_bytes (also spelt "bytes", "vlen-bytes").
// Edge chunks are stored at full chunk size. Every problem is one egowam::Error naming the file
// (and the key and value): bad JSON, unknown codec or data type, CRC mismatch, an offset past the
// file, a short or long chunk, a shape that does not match.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace egowam::io::zarr {

/// zstd frame of `size` bytes at `level` (content size recorded).
std::vector<uint8_t> zstd_compress(const void* data, size_t size, int level);
/// All frames of `in` decompressed; `max_size` bounds the output (a bad or hostile frame is an
/// error, not an allocation). `what` names the source in errors.
std::vector<uint8_t> zstd_decompress(const uint8_t* data, size_t size, size_t max_size, const std::string& what);

enum class Kind { kBool, kInt, kUint, kFloat, kBytes };

struct DataType {
  std::string name;  // "float64", "variable_length_bytes", ...
  Kind kind = Kind::kFloat;
  int size = 8;  // bytes per element (0 for variable-length bytes)
};
/// The data type named `name` ("float32", "int64", "variable_length_bytes", ...); throws
/// naming `where` when unknown.
DataType data_type(const std::string& name, const std::string& where);

/// What reading one array may cost. Arrays are read whole, one stored chunk (or inner chunk of a
/// shard) at a time: the shape is checked against `array_bytes` before anything is allocated
/// (a number costs its stored bytes and the double or int64 it is read into, a
/// variable-length item a string), decoded variable-length items count against it as they
/// are decoded, and no chunk may be (or decompress to) more than `chunk_bytes`. Peak memory
/// of a read is then about array_bytes + 2 x chunk_bytes, whatever the files declare.
struct ReadLimits {
  int64_t array_bytes = int64_t{1} << 30;  ///< 1 GiB
  int64_t chunk_bytes = int64_t{1} << 28;  ///< 256 MiB
};

/// One array of a store, read whole.
class Array {
 public:
  /// Reads and validates `<dir>/zarr.json`; refuses a shape the limits cannot hold.
  static Array open(const std::string& dir, const ReadLimits& limits = {});

  const std::string& dir() const { return dir_; }
  const std::vector<int64_t>& shape() const { return shape_; }
  const DataType& dtype() const { return dtype_; }
  int64_t size() const;  // elements
  const nlohmann::json& attributes() const { return attributes_; }

  /// Every element as double (numeric and bool data types), C order.
  std::vector<double> read_double() const;
  /// Every element as int64 (integer and bool data types); float arrays are an error.
  std::vector<int64_t> read_int64() const;
  /// Every element of a variable-length bytes array.
  std::vector<std::string> read_bytes() const;

 private:
  /// Raw elements (little endian, C order) of a fixed-size array, fill value where absent.
  std::vector<uint8_t> read_raw() const;

  std::string dir_, meta_path_;
  std::vector<int64_t> shape_, chunk_shape_;
  DataType dtype_;
  ReadLimits limits_;
  nlohmann::json fill_, codecs_, attributes_;
  std::string key_prefix_ = "c";  // default encoding: "c/0/1"; v2 encoding: "0.1"
  char separator_ = '/';
};

/// A group: its attributes and the arrays below it (dotted names such as "left.obs_ee_pose").
class Group {
 public:
  /// Reads and validates `<dir>/zarr.json` (a group node).
  static Group open(const std::string& dir);

  const std::string& dir() const { return dir_; }
  const nlohmann::json& attributes() const { return attributes_; }
  bool contains(const std::string& key) const;
  /// The array `key`; throws naming the group and the key when absent.
  Array array(const std::string& key) const;
  /// Names of the arrays directly below the group, sorted.
  std::vector<std::string> array_names() const;

 private:
  std::string dir_;
  nlohmann::json attributes_;
};

/// How write_array stores an array: one shard spanning the whole array, cut into inner chunks
/// (inner_chunk has one extent per dimension; an inner chunk that is all fill value is omitted),
/// each `bytes` (little endian) or `vlen-bytes`, then `zstd` at `zstd_level`; index at the end
/// with a crc32c.
struct WriteSpec {
  std::vector<int64_t> inner_chunk;
  int zstd_level = 3;
};

/// Writes `<group_dir>/zarr.json`. The folder is created if missing.
void write_group(const std::string& group_dir, const nlohmann::json& attributes);
/// Writes a fixed-size array `<group_dir>/<key>` of `dtype` (fill value 0) from `data` (C order,
/// little endian, prod(shape) * dtype.size bytes).
void write_array(const std::string& group_dir, const std::string& key, const DataType& dtype,
                 const std::vector<int64_t>& shape, const void* data, const WriteSpec& spec);
/// Writes a 1-D variable-length bytes array (fill value "").
void write_bytes_array(const std::string& group_dir, const std::string& key, const std::vector<std::string>& items,
                       const WriteSpec& spec);

}  // namespace egowam::io::zarr
