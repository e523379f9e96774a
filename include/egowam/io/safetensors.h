#pragma once
// safetensors files (Hugging Face): u64 LE header length N, N bytes of JSON mapping tensor
// name -> {dtype, shape, data_offsets [begin, end)} (offsets relative to the data buffer),
// optional "__metadata__" string map, then the little-endian row-major data buffer.
// Read and written by the project's own code. Malformed files (truncated, header over
// 100 MB, offsets out of range or overlapping, shape x dtype size != byte length, unknown
// dtype) throw egowam::Error naming the file, the tensor and the value.
#include <torch/types.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace egowam::io {

/// Largest header accepted (the format's own limit).
inline constexpr uint64_t kSafetensorsMaxHeader = 100ull * 1000 * 1000;

/// One tensor's raw entry as stored: dtype string ("F32", "BF16", ...), shape, bytes.
struct SafetensorsEntry {
  std::string dtype;
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;  // little-endian, row-major
};

/// A parsed file at the byte level (every dtype of the format, F8 variants included).
struct SafetensorsRaw {
  std::map<std::string, SafetensorsEntry> tensors;
  std::map<std::string, std::string> metadata;
};

/// Bytes per element of a safetensors dtype string; throws for unknown dtypes.
size_t safetensors_dtype_size(const std::string& dtype, const std::string& source = "safetensors");

/// Parses a safetensors image; `source` names it in error messages.
SafetensorsRaw parse_safetensors(const uint8_t* bytes, size_t size, const std::string& source);
/// The safetensors image of `raw` (tensors in name order, header padded to 8 bytes).
std::vector<uint8_t> serialize_safetensors(const SafetensorsRaw& raw);

/// Tensors of a file, loaded into CPU torch tensors of the matching dtype
/// (U16 -> int32 and U32 -> int64 widened, since LibTorch 1.13 lacks them; U64 and F8 rejected).
std::map<std::string, torch::Tensor> load_safetensors(const std::string& path,
                                                      std::map<std::string, std::string>* metadata = nullptr);
/// As load_safetensors, from an in-memory image.
std::map<std::string, torch::Tensor> load_safetensors_bytes(const uint8_t* bytes, size_t size, const std::string& source,
                                                            std::map<std::string, std::string>* metadata = nullptr);
/// Writes tensors (any device; made contiguous on CPU) atomically, with optional metadata.
void save_safetensors(const std::string& path, const std::map<std::string, torch::Tensor>& tensors,
                      const std::map<std::string, std::string>& metadata = {});
/// The image save_safetensors would write.
std::vector<uint8_t> serialize_safetensors(const std::map<std::string, torch::Tensor>& tensors,
                                           const std::map<std::string, std::string>& metadata = {});

}  // namespace egowam::io
