#include "egowam/io/safetensors.h"

#include "egowam/core/fs.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <limits>

#include "egowam/core/error.h"
#include "egowam/io/npy.h"

namespace egowam::io {
namespace {

using json = nlohmann::json;

std::string shape_str(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

torch::ScalarType torch_dtype(const std::string& dtype, const std::string& where) {
  if (dtype == "BOOL") return torch::kBool;
  if (dtype == "U8") return torch::kUInt8;
  if (dtype == "I8") return torch::kInt8;
  if (dtype == "I16") return torch::kInt16;
  if (dtype == "I32") return torch::kInt32;
  if (dtype == "I64") return torch::kInt64;
  if (dtype == "F16") return torch::kFloat16;
  if (dtype == "BF16") return torch::kBFloat16;
  if (dtype == "F32") return torch::kFloat32;
  if (dtype == "F64") return torch::kFloat64;
  fail(where, ": dtype '", dtype, "' cannot be loaded into a LibTorch tensor");
}

std::string st_dtype(torch::ScalarType t, const std::string& name) {
  switch (t) {
    case torch::kBool: return "BOOL";
    case torch::kUInt8: return "U8";
    case torch::kInt8: return "I8";
    case torch::kInt16: return "I16";
    case torch::kInt32: return "I32";
    case torch::kInt64: return "I64";
    case torch::kFloat16: return "F16";
    case torch::kBFloat16: return "BF16";
    case torch::kFloat32: return "F32";
    case torch::kFloat64: return "F64";
    default: fail("save_safetensors: tensor '", name, "' has unsupported dtype ", t);
  }
}

}  // namespace

size_t safetensors_dtype_size(const std::string& dtype, const std::string& source) {
  if (dtype == "BOOL" || dtype == "U8" || dtype == "I8" || dtype == "F8_E4M3" || dtype == "F8_E5M2") return 1;
  if (dtype == "I16" || dtype == "U16" || dtype == "F16" || dtype == "BF16") return 2;
  if (dtype == "I32" || dtype == "U32" || dtype == "F32") return 4;
  if (dtype == "I64" || dtype == "U64" || dtype == "F64") return 8;
  fail(source, ": unknown safetensors dtype '", dtype, "'");
}

SafetensorsRaw parse_safetensors(const uint8_t* bytes, size_t size, const std::string& source) {
  if (size < 8) fail(source, ": truncated safetensors file (", size, " bytes, no header length)");
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | bytes[i];
  if (n > kSafetensorsMaxHeader)
    fail(source, ": safetensors header length ", n, " exceeds the 100 MB limit");
  if (n > size - 8) fail(source, ": truncated safetensors file (header needs ", n, " bytes, file has ", size - 8, ")");
  json header;
  try {
    header = json::parse(bytes + 8, bytes + 8 + n);
  } catch (const json::exception& e) {
    fail(source, ": safetensors header is not valid JSON (", e.what(), ")");
  }
  if (!header.is_object()) fail(source, ": safetensors header is not a JSON object");
  const uint8_t* buffer = bytes + 8 + n;
  const uint64_t buffer_size = size - 8 - n;

  SafetensorsRaw raw;
  struct Span {
    uint64_t begin, end;
    std::string name;
  };
  std::vector<Span> spans;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const std::string where = source + ": tensor '" + name + "'";
    if (name == "__metadata__") {
      if (!it->is_object()) fail(source, ": __metadata__ is not a string map");
      for (auto m = it->begin(); m != it->end(); ++m) {
        if (!m->is_string()) fail(source, ": __metadata__ key '", m.key(), "' is not a string");
        raw.metadata[m.key()] = m->get<std::string>();
      }
      continue;
    }
    const json& e = *it;
    if (!e.is_object() || !e.contains("dtype") || !e.contains("shape") || !e.contains("data_offsets"))
      fail(where, ": entry lacks dtype, shape or data_offsets: ", e.dump().substr(0, 200));
    if (!e["dtype"].is_string()) fail(where, ": dtype is not a string");
    SafetensorsEntry entry;
    entry.dtype = e["dtype"].get<std::string>();
    const size_t item = safetensors_dtype_size(entry.dtype, where);
    if (!e["shape"].is_array()) fail(where, ": shape is not a list");
    uint64_t numel = 1;
    for (const json& d : e["shape"]) {
      if (!d.is_number_unsigned()) fail(where, ": shape ", e["shape"].dump(), " holds a non-integer or negative");
      const uint64_t dim = d.get<uint64_t>();
      if (dim != 0 && numel > std::numeric_limits<uint64_t>::max() / 16 / dim)
        fail(where, ": shape ", e["shape"].dump(), " overflows");
      numel *= dim;
      entry.shape.push_back(static_cast<int64_t>(dim));
    }
    const json& off = e["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      fail(where, ": data_offsets ", off.dump(), " is not [begin, end]");
    const uint64_t begin = off[0].get<uint64_t>(), end = off[1].get<uint64_t>();
    if (begin > end || end > buffer_size)
      fail(where, ": data_offsets [", begin, ", ", end, ") out of range of the ", buffer_size, "-byte data buffer",
           end > buffer_size ? " (truncated file?)" : "");
    if (numel * item != end - begin)
      fail(where, ": shape ", shape_str(entry.shape), " x ", entry.dtype, " (", item, " bytes) needs ", numel * item,
           " bytes but data_offsets span ", end - begin);
    entry.bytes.assign(buffer + begin, buffer + end);
    spans.push_back({begin, end, name});
    raw.tensors[name] = std::move(entry);
  }
  std::sort(spans.begin(), spans.end(), [](const Span& a, const Span& b) { return a.begin < b.begin; });
  for (size_t i = 1; i < spans.size(); ++i) {
    if (spans[i].begin < spans[i - 1].end)
      fail(source, ": tensors '", spans[i - 1].name, "' and '", spans[i].name, "' overlap in the data buffer ([",
           spans[i - 1].begin, ", ", spans[i - 1].end, ") and [", spans[i].begin, ", ", spans[i].end, "))");
  }
  return raw;
}

std::vector<uint8_t> serialize_safetensors(const SafetensorsRaw& raw) {
  json header = json::object();
  uint64_t offset = 0;
  for (const auto& [name, entry] : raw.tensors) {
    check(name != "__metadata__", "save_safetensors: '__metadata__' is reserved");
    uint64_t numel = 1;
    for (int64_t d : entry.shape) numel *= static_cast<uint64_t>(d);
    check(numel * safetensors_dtype_size(entry.dtype) == entry.bytes.size(), "save_safetensors: tensor '", name,
          "' has ", entry.bytes.size(), " bytes for shape ", shape_str(entry.shape), " x ", entry.dtype);
    header[name] = {{"dtype", entry.dtype}, {"shape", entry.shape}, {"data_offsets", {offset, offset + entry.bytes.size()}}};
    offset += entry.bytes.size();
  }
  if (!raw.metadata.empty()) header["__metadata__"] = raw.metadata;
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');
  std::vector<uint8_t> out;
  out.reserve(8 + text.size() + offset);
  const uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>((n >> (8 * i)) & 0xff));
  out.insert(out.end(), text.begin(), text.end());
  for (const auto& [name, entry] : raw.tensors) out.insert(out.end(), entry.bytes.begin(), entry.bytes.end());
  return out;
}

std::map<std::string, torch::Tensor> load_safetensors_bytes(const uint8_t* bytes, size_t size, const std::string& source,
                                                            std::map<std::string, std::string>* metadata) {
  SafetensorsRaw raw = parse_safetensors(bytes, size, source);
  std::map<std::string, torch::Tensor> out;
  for (auto& [name, entry] : raw.tensors) {
    const std::string where = source + ": tensor '" + name + "'";
    torch::Tensor t;
    if (entry.dtype == "U16" || entry.dtype == "U32") {
      // Widen unsigned types LibTorch 1.13 lacks, losslessly.
      const bool u16 = entry.dtype == "U16";
      const size_t item = u16 ? 2 : 4;
      const int64_t numel = static_cast<int64_t>(entry.bytes.size() / item);
      t = torch::empty({numel}, u16 ? torch::kInt32 : torch::kInt64);
      for (int64_t i = 0; i < numel; ++i) {
        uint32_t v = 0;
        std::memcpy(&v, &entry.bytes[i * item], item);
        if (u16) t.data_ptr<int32_t>()[i] = static_cast<int32_t>(v);
        else t.data_ptr<int64_t>()[i] = static_cast<int64_t>(v);
      }
      t = t.reshape(entry.shape);
    } else {
      const torch::ScalarType type = torch_dtype(entry.dtype, where);
      t = torch::empty(entry.shape, torch::TensorOptions().dtype(type));
      if (!entry.bytes.empty()) std::memcpy(t.data_ptr(), entry.bytes.data(), entry.bytes.size());
    }
    out[name] = t;
  }
  if (metadata) *metadata = raw.metadata;
  return out;
}

std::map<std::string, torch::Tensor> load_safetensors(const std::string& path,
                                                      std::map<std::string, std::string>* metadata) {
  std::vector<uint8_t> bytes = read_binary_file(path);
  return load_safetensors_bytes(bytes.data(), bytes.size(), path, metadata);
}

std::vector<uint8_t> serialize_safetensors(const std::map<std::string, torch::Tensor>& tensors,
                                           const std::map<std::string, std::string>& metadata) {
  SafetensorsRaw raw;
  raw.metadata = metadata;
  for (const auto& [name, tensor] : tensors) {
    torch::Tensor t = tensor.detach().to(torch::kCPU).contiguous();
    SafetensorsEntry entry;
    entry.dtype = st_dtype(t.scalar_type(), name);
    entry.shape = t.sizes().vec();
    const size_t n = static_cast<size_t>(t.numel()) * t.element_size();
    entry.bytes.resize(n);
    if (n) std::memcpy(entry.bytes.data(), t.data_ptr(), n);
    raw.tensors[name] = std::move(entry);
  }
  return serialize_safetensors(raw);
}

void save_safetensors(const std::string& path, const std::map<std::string, torch::Tensor>& tensors,
                      const std::map<std::string, std::string>& metadata) {
  write_binary_file_atomic(path, serialize_safetensors(tensors, metadata));
}

}  // namespace egowam::io
