#pragma once
// NumPy .npy arrays and .npz archives (a zip of "<key>.npy" members, stored or deflated).
// The .npy format is the project's own code (src/io/npy.cpp); the zip container goes through
// libzip (src/io/npz.cpp), with member sizes capped against the archive's size. Malformed
// input throws egowam::Error naming the file (and member), the field and the offending value.
// Plain C++: no torch.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace egowam::io {

/// Element types an .npy file may hold here (numeric scalars only; no structured dtypes).
enum class NpyDtype { kBool, kU8, kI8, kU16, kI16, kU32, kI32, kU64, kI64, kF16, kF32, kF64 };

/// Bytes per element of `dtype`.
size_t npy_itemsize(NpyDtype dtype);
/// The little-endian NumPy descr string of `dtype`: "<f4", "|u1", "|b1", ...
std::string npy_descr(NpyDtype dtype);

/// One array in memory: C order, little-endian, `data.size() == numel() * itemsize()`.
struct NpyArray {
  NpyDtype dtype = NpyDtype::kF32;
  std::vector<int64_t> shape;  // empty: a 0-d scalar
  std::vector<uint8_t> data;

  int64_t numel() const;
  size_t itemsize() const { return npy_itemsize(dtype); }
  /// Every element converted to double (F16 decoded; bool -> 0/1).
  std::vector<double> to_double() const;
  /// Every element converted to float.
  std::vector<float> to_float() const;

  /// An array of the given shape holding `values` (converted to `dtype`).
  static NpyArray from_double(NpyDtype dtype, std::vector<int64_t> shape, const std::vector<double>& values);
  static NpyArray from_float(std::vector<int64_t> shape, const std::vector<float>& values);
};

/// Parses one .npy image. `source` names it in error messages. Big-endian data is
/// byte-swapped and Fortran-order data is transposed, so the result is always C order, LE.
NpyArray parse_npy(const uint8_t* bytes, size_t size, const std::string& source);
/// Reads an .npy file.
NpyArray read_npy(const std::string& path);
/// The .npy image (format version 1.0; 2.0 when the header needs it) of `array`.
std::vector<uint8_t> serialize_npy(const NpyArray& array);
/// Writes an .npy file atomically.
void write_npy(const std::string& path, const NpyArray& array);

/// Parses an .npz (zip) image: member name without the ".npy" suffix -> array.
std::map<std::string, NpyArray> parse_npz(const uint8_t* bytes, size_t size, const std::string& source);
/// Reads an .npz archive.
std::map<std::string, NpyArray> read_npz(const std::string& path);
/// The .npz image of `arrays`; members deflated when `compress` (np.savez_compressed) else stored.
std::vector<uint8_t> serialize_npz(const std::map<std::string, NpyArray>& arrays, bool compress);
/// Writes an .npz archive atomically.
void write_npz(const std::string& path, const std::map<std::string, NpyArray>& arrays, bool compress = false);

/// Reads a whole binary file; throws naming the path and the system's reason (permission
/// denied, is a directory, no such file).
std::vector<uint8_t> read_binary_file(const std::string& path);
/// Writes a binary file atomically (temporary name, renamed when complete); a failed write
/// (e.g. a full disk) throws naming the path and the system's reason and leaves nothing.
void write_binary_file_atomic(const std::string& path, const std::vector<uint8_t>& bytes);
void write_binary_file_atomic(const std::string& path, const void* data, size_t size);

}  // namespace egowam::io
