#pragma once
// HDF5 helpers of every egowam HDF5 format (the episode store, the target caches): a
// process-wide lock, key existence, shape and dtype checks that throw one-line egowam::Error
// naming file and key, typed reads and writes, attributes, and conversion of H5::Exception
// into egowam::Error.
#include <H5Cpp.h>

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "egowam/core/error.h"

namespace egowam::io::h5 {

/// Serialises every HDF5 call of the io area (the C++ API's reference counting is not
/// thread-safe). Recursive so helpers may nest. Calls quiet() for the calling thread.
std::recursive_mutex& mutex();

/// Switches HDF5's automatic error printing off for the calling thread (idempotent).
void quiet();

/// "[120,4,4]".
std::string shape_string(const std::vector<hsize_t>& dims);

/// The stored element type in numpy terms: "uint8", "int64", "float32", "string", ...
std::string dtype_name(const H5::DataType& type);

/// Element types the store uses.
enum class DType { kU8, kI32, kI64, kF32, kF64 };
const char* dtype_name(DType dtype);
/// The little-endian file type and native memory type of a DType.
const H5::PredType& file_type(DType dtype);
const H5::PredType& mem_type(DType dtype);

template <typename T> constexpr DType dtype_of();
template <> constexpr DType dtype_of<uint8_t>() { return DType::kU8; }
template <> constexpr DType dtype_of<int32_t>() { return DType::kI32; }
template <> constexpr DType dtype_of<int64_t>() { return DType::kI64; }
template <> constexpr DType dtype_of<float>() { return DType::kF32; }
template <> constexpr DType dtype_of<double>() { return DType::kF64; }

/// True when every group on the way to `key` and `key` itself exist; throws H5::Exception
/// when the lookup fails (damaged metadata) rather than reporting the key absent.
bool exists(const H5::Group& root, const std::string& key);

/// Creates the groups on the way to `key` ("a/b/c" -> groups a and a/b).
void ensure_parent_groups(H5::Group& root, const std::string& key);

/// Throws "<file>: <what> (HDF5: <detail>)" keeping HDF5's detail on one line.
[[noreturn]] void rethrow(const std::string& file, const std::string& what, const H5::Exception& e);

/// Runs `f` (HDF5 calls) under mutex() with HDF5's printing off; an H5::Exception becomes one
/// egowam::Error "<file>: <what> (HDF5: ...)".
template <typename F>
auto guarded(const std::string& file, const std::string& what, F&& f) -> decltype(f()) {
  std::lock_guard<std::recursive_mutex> lock(mutex());
  quiet();
  try {
    return f();
  } catch (const H5::Exception& e) {
    rethrow(file, what, e);
  }
}
/// An HDF5 file assembled in memory (HDF5's core driver, no backing store) and written to
/// disk in one go by save(). HDF5 itself never writes the disk, so a full disk or another I/O
/// error is one egowam::Error from save() naming the path and the system's reason, and no
/// HDF5 close can fail half-way (HDF5 1.10 crashes closing a file whose close failed). Use
/// under mutex().
class MemoryFile {
 public:
  /// `path` names the file in messages; the in-memory file gets a unique name from it.
  /// `expected_bytes`: about how large the file will be (its buffer grows in steps of that
  /// size, at least 1 MiB, so a large file is not copied at every step).
  explicit MemoryFile(const std::string& path, size_t expected_bytes = 0);
  /// Closes the in-memory file without throwing.
  ~MemoryFile();
  MemoryFile(const MemoryFile&) = delete;
  MemoryFile& operator=(const MemoryFile&) = delete;

  H5::H5File& file() { return file_; }
  /// Flushes and writes the file image to `path` atomically (temporary name, renamed when
  /// complete; nothing is left at either name when the write fails).
  void save(const std::string& path);

 private:
  H5::H5File file_;
};

/// Throws naming the path and the system's reason when `path` cannot be opened for reading
/// (permission denied, a directory, missing): checked before HDF5 opens a file, whose own
/// message would be "corrupt or truncated?".
void check_readable(const std::string& path);

/// Opens a dataset, checking that it exists, has element type `dtype` and the shape
/// `expected` (-1: any extent). Throws naming file and key. With `length_key` set, a shape
/// that differs only in its first dimension is reported as a length mismatch against that key.
H5::DataSet open_checked(const H5::Group& root, const std::string& file, const std::string& key, DType dtype,
                         const std::vector<int64_t>& expected, std::vector<hsize_t>* dims_out = nullptr,
                         const char* length_key = nullptr);

/// The dimensions of a dataset.
std::vector<hsize_t> dims_of(const H5::DataSet& dataset);

/// Reads a whole dataset of element type T (already checked) into a vector.
template <typename T>
std::vector<T> read_all(const H5::DataSet& dataset, const std::string& file, const std::string& key) {
  std::vector<hsize_t> dims = dims_of(dataset);
  size_t count = 1;
  for (hsize_t d : dims) count *= d;
  std::vector<T> values(count);
  try {
    if (count > 0) dataset.read(values.data(), mem_type(dtype_of<T>()));
  } catch (const H5::Exception& e) {
    rethrow(file, "cannot read key '" + key + "' (corrupt or truncated file?)", e);
  }
  return values;
}

/// Writes a dataset at `key`, creating parent groups. `chunk` (same rank as dims) enables
/// chunking with deflate level `compression` (and the shuffle filter when `shuffle`).
void write(H5::Group& root, const std::string& key, DType dtype, const std::vector<hsize_t>& dims,
           const void* data, const std::vector<hsize_t>& chunk = {}, int compression = 0, bool shuffle = false);

template <typename T>
void write(H5::Group& root, const std::string& key, const std::vector<hsize_t>& dims, const T* data,
           const std::vector<hsize_t>& chunk = {}, int compression = 0, bool shuffle = false) {
  write(root, key, dtype_of<T>(), dims, data, chunk, compression, shuffle);
}

/// Deflate-compressed chunks of a dataset chunked one frame at a time ([T, ...] in chunks of
/// [1, ...]): frame t of `frames` (frame_bytes each) compressed with zlib at `level`, as
/// HDF5's deflate filter stores it. Runs on `threads` threads (0: the core count) and touches
/// no HDF5 state, so it can run before taking h5::mutex(), in parallel with other writers.
std::vector<std::vector<uint8_t>> deflate_frames(const void* frames, size_t frame_bytes, size_t count, int level,
                                                 int threads = 0);

/// Writes a dataset at `key` chunked [1, dims[1..]] with the deflate filter at `compression`
/// from chunks that deflate_frames() compressed (one per frame; no HDF5 filter runs here).
void write_deflated_frames(H5::Group& root, const std::string& key, DType dtype, const std::vector<hsize_t>& dims,
                           int compression, const std::vector<std::vector<uint8_t>>& chunks);

/// Root attributes.
void write_attr(H5::H5Object& object, const std::string& name, const std::string& value);
void write_attr(H5::H5Object& object, const std::string& name, double value);
void write_attr(H5::H5Object& object, const std::string& name, int64_t value);
bool has_attr(const H5::H5Object& object, const std::string& name);
/// Reads a string attribute; throws naming file and attribute when it is not a string.
std::string read_attr_string(const H5::H5Object& object, const std::string& file, const std::string& name);
/// Reads a numeric attribute converted to double; throws naming file and attribute.
double read_attr_double(const H5::H5Object& object, const std::string& file, const std::string& name);

}  // namespace egowam::io::h5
