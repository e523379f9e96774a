// The .npy format: float16 codecs, the Python-literal header dict, parse and serialize.
// The .npz container is in npz.cpp, whole-file I/O in binary_file.cpp.
#include "egowam/io/npy.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>

#include "egowam/core/error.h"

namespace egowam::io {
namespace {

constexpr uint8_t kMagic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
constexpr uint64_t kMaxHeaderLen = 1 << 20;  // real headers are < 1 KiB

uint16_t rd16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t rd32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
         (static_cast<uint32_t>(p[3]) << 24);
}
uint64_t rd64(const uint8_t* p) { return static_cast<uint64_t>(rd32(p)) | (static_cast<uint64_t>(rd32(p + 4)) << 32); }
void wr16(std::vector<uint8_t>& out, uint16_t v) {
  out.push_back(v & 0xff);
  out.push_back(v >> 8);
}
void wr32(std::vector<uint8_t>& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back((v >> (8 * i)) & 0xff);
}

float half_to_float(uint16_t h) {
  uint32_t sign = (h >> 15) & 1, exp = (h >> 10) & 0x1f, mant = h & 0x3ff;
  float value;
  if (exp == 0) {
    value = std::ldexp(static_cast<float>(mant), -24);
  } else if (exp == 31) {
    value = mant ? std::numeric_limits<float>::quiet_NaN() : std::numeric_limits<float>::infinity();
  } else {
    value = std::ldexp(static_cast<float>(mant | 0x400), static_cast<int>(exp) - 25);
  }
  return sign ? -value : value;
}

uint16_t float_to_half(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  uint32_t sign = (x >> 16) & 0x8000;
  int32_t exp = static_cast<int32_t>((x >> 23) & 0xff) - 127 + 15;
  uint32_t mant = x & 0x7fffff;
  if (((x >> 23) & 0xff) == 0xff) return static_cast<uint16_t>(sign | 0x7c00 | (mant ? 0x200 : 0));
  if (exp >= 31) return static_cast<uint16_t>(sign | 0x7c00);
  if (exp <= 0) {
    if (exp < -10) return static_cast<uint16_t>(sign);
    mant |= 0x800000;
    uint32_t shift = static_cast<uint32_t>(14 - exp);
    uint32_t half = mant >> shift;
    uint32_t rem = mant & ((1u << shift) - 1), mid = 1u << (shift - 1);
    if (rem > mid || (rem == mid && (half & 1))) ++half;
    return static_cast<uint16_t>(sign | half);
  }
  uint32_t half = sign | (static_cast<uint32_t>(exp) << 10) | (mant >> 13);
  uint32_t rem = mant & 0x1fff;
  if (rem > 0x1000 || (rem == 0x1000 && (half & 1))) ++half;  // may carry into the exponent: correct
  return static_cast<uint16_t>(half);
}

// ---- Minimal parser for the Python-literal header dict ----
struct HeaderParser {
  const std::string& text;
  const std::string& source;
  size_t pos = 0;

  [[noreturn]] void error(const std::string& what) const {
    fail(source, ": malformed .npy header (", what, " at offset ", pos, "): '", text.substr(0, 200), "'");
  }
  void skip_ws() {
    while (pos < text.size() && std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
  }
  bool consume(char c) {
    skip_ws();
    if (pos < text.size() && text[pos] == c) {
      ++pos;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!consume(c)) error(std::string("expected '") + c + "'");
  }
  std::string parse_string() {
    skip_ws();
    if (pos >= text.size() || (text[pos] != '\'' && text[pos] != '"')) error("expected a string");
    char quote = text[pos++];
    size_t end = text.find(quote, pos);
    if (end == std::string::npos) error("unterminated string");
    std::string s = text.substr(pos, end - pos);
    pos = end + 1;
    return s;
  }
  bool parse_bool() {
    skip_ws();
    if (text.compare(pos, 4, "True") == 0) {
      pos += 4;
      return true;
    }
    if (text.compare(pos, 5, "False") == 0) {
      pos += 5;
      return false;
    }
    error("expected True or False");
  }
  std::vector<int64_t> parse_shape() {
    expect('(');
    std::vector<int64_t> shape;
    while (true) {
      if (consume(')')) break;
      skip_ws();
      size_t start = pos;
      while (pos < text.size() && std::isdigit(static_cast<unsigned char>(text[pos]))) ++pos;
      if (start == pos || pos - start > 18) error("expected a non-negative dimension");
      shape.push_back(std::stoll(text.substr(start, pos - start)));
      skip_ws();
      if (pos < text.size() && text[pos] == 'L') ++pos;  // Python 2 long suffix
      if (consume(')')) break;
      expect(',');
    }
    return shape;
  }
};

struct Header {
  std::string descr;
  bool fortran_order = false;
  std::vector<int64_t> shape;
};

Header parse_header(const std::string& text, const std::string& source) {
  HeaderParser p{text, source};
  Header header;
  bool have_descr = false, have_order = false, have_shape = false;
  p.expect('{');
  while (!p.consume('}')) {
    std::string key = p.parse_string();
    p.expect(':');
    if (key == "descr") {
      p.skip_ws();
      if (p.pos < text.size() && text[p.pos] == '[')
        fail(source, ": unsupported .npy descr (structured dtype): '", text.substr(0, 200), "'");
      header.descr = p.parse_string();
      have_descr = true;
    } else if (key == "fortran_order") {
      header.fortran_order = p.parse_bool();
      have_order = true;
    } else if (key == "shape") {
      header.shape = p.parse_shape();
      have_shape = true;
    } else {
      p.error("unknown key '" + key + "'");
    }
    if (p.consume('}')) break;
    p.expect(',');
  }
  if (!have_descr || !have_order || !have_shape)
    fail(source, ": .npy header lacks ", !have_descr ? "'descr'" : !have_order ? "'fortran_order'" : "'shape'",
         ": '", text.substr(0, 200), "'");
  return header;
}

// descr -> dtype; sets `swap` for big-endian multi-byte types.
NpyDtype parse_descr(const std::string& descr, const std::string& source, bool& swap) {
  swap = false;
  if (descr.size() < 3) fail(source, ": unsupported .npy descr '", descr, "'");
  char order = descr[0];
  std::string code = descr.substr(1);
  NpyDtype dtype;
  if (code == "b1") dtype = NpyDtype::kBool;
  else if (code == "u1") dtype = NpyDtype::kU8;
  else if (code == "i1") dtype = NpyDtype::kI8;
  else if (code == "u2") dtype = NpyDtype::kU16;
  else if (code == "i2") dtype = NpyDtype::kI16;
  else if (code == "u4") dtype = NpyDtype::kU32;
  else if (code == "i4") dtype = NpyDtype::kI32;
  else if (code == "u8") dtype = NpyDtype::kU64;
  else if (code == "i8") dtype = NpyDtype::kI64;
  else if (code == "f2") dtype = NpyDtype::kF16;
  else if (code == "f4") dtype = NpyDtype::kF32;
  else if (code == "f8") dtype = NpyDtype::kF64;
  else fail(source, ": unsupported .npy descr '", descr, "' (numeric b1/u1-8/i1-8/f2/f4/f8 only)");
  if (order == '>') {
    swap = npy_itemsize(dtype) > 1;
  } else if (order != '<' && order != '|' && order != '=') {
    fail(source, ": unsupported byte order in .npy descr '", descr, "'");
  }
  return dtype;
}

// Fortran (column-major) -> C (row-major) element order.
std::vector<uint8_t> fortran_to_c(const std::vector<uint8_t>& in, const std::vector<int64_t>& shape, size_t item) {
  std::vector<uint8_t> out(in.size());
  const size_t nd = shape.size();
  int64_t numel = 1;
  for (int64_t d : shape) numel *= d;
  std::vector<int64_t> index(nd, 0);
  for (int64_t c = 0; c < numel; ++c) {
    // Column-major offset of the C-order multi-index `index`.
    int64_t f = 0, stride = 1;
    for (size_t d = 0; d < nd; ++d) {
      f += index[d] * stride;
      stride *= shape[d];
    }
    std::memcpy(&out[c * item], &in[f * item], item);
    for (size_t d = nd; d-- > 0;) {
      if (++index[d] < shape[d]) break;
      index[d] = 0;
    }
  }
  return out;
}

}  // namespace

size_t npy_itemsize(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::kBool:
    case NpyDtype::kU8:
    case NpyDtype::kI8: return 1;
    case NpyDtype::kU16:
    case NpyDtype::kI16:
    case NpyDtype::kF16: return 2;
    case NpyDtype::kU32:
    case NpyDtype::kI32:
    case NpyDtype::kF32: return 4;
    case NpyDtype::kU64:
    case NpyDtype::kI64:
    case NpyDtype::kF64: return 8;
  }
  return 0;
}

std::string npy_descr(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::kBool: return "|b1";
    case NpyDtype::kU8: return "|u1";
    case NpyDtype::kI8: return "|i1";
    case NpyDtype::kU16: return "<u2";
    case NpyDtype::kI16: return "<i2";
    case NpyDtype::kF16: return "<f2";
    case NpyDtype::kU32: return "<u4";
    case NpyDtype::kI32: return "<i4";
    case NpyDtype::kF32: return "<f4";
    case NpyDtype::kU64: return "<u8";
    case NpyDtype::kI64: return "<i8";
    case NpyDtype::kF64: return "<f8";
  }
  return "?";
}

int64_t NpyArray::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::vector<double> NpyArray::to_double() const {
  const int64_t n = numel();
  check(data.size() == static_cast<size_t>(n) * itemsize(), "NpyArray: data size ", data.size(),
        " does not match shape (", n, " elements of ", itemsize(), " bytes)");
  std::vector<double> out(static_cast<size_t>(n));
  const uint8_t* p = data.data();
  for (int64_t i = 0; i < n; ++i) {
    const uint8_t* e = p + i * itemsize();
    double v = 0;
    switch (dtype) {
      case NpyDtype::kBool: v = e[0] != 0; break;
      case NpyDtype::kU8: v = e[0]; break;
      case NpyDtype::kI8: v = static_cast<int8_t>(e[0]); break;
      case NpyDtype::kU16: v = rd16(e); break;
      case NpyDtype::kI16: v = static_cast<int16_t>(rd16(e)); break;
      case NpyDtype::kF16: v = half_to_float(rd16(e)); break;
      case NpyDtype::kU32: v = rd32(e); break;
      case NpyDtype::kI32: v = static_cast<int32_t>(rd32(e)); break;
      case NpyDtype::kF32: {
        float f;
        std::memcpy(&f, e, 4);
        v = f;
        break;
      }
      case NpyDtype::kU64: v = static_cast<double>(rd64(e)); break;
      case NpyDtype::kI64: v = static_cast<double>(static_cast<int64_t>(rd64(e))); break;
      case NpyDtype::kF64: std::memcpy(&v, e, 8); break;
    }
    out[static_cast<size_t>(i)] = v;
  }
  return out;
}

std::vector<float> NpyArray::to_float() const {
  if (dtype == NpyDtype::kF32) {
    std::vector<float> out(static_cast<size_t>(numel()));
    check(data.size() == out.size() * 4, "NpyArray: data size ", data.size(), " does not match shape");
    std::memcpy(out.data(), data.data(), data.size());
    return out;
  }
  std::vector<double> d = to_double();
  return std::vector<float>(d.begin(), d.end());
}

NpyArray NpyArray::from_double(NpyDtype dtype, std::vector<int64_t> shape, const std::vector<double>& values) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = std::move(shape);
  check(static_cast<int64_t>(values.size()) == a.numel(), "NpyArray::from_double: ", values.size(),
        " values for ", a.numel(), " elements");
  const size_t item = a.itemsize();
  a.data.resize(values.size() * item);
  for (size_t i = 0; i < values.size(); ++i) {
    uint8_t* e = &a.data[i * item];
    double v = values[i];
    switch (dtype) {
      case NpyDtype::kBool: e[0] = v != 0; break;
      case NpyDtype::kU8: e[0] = static_cast<uint8_t>(v); break;
      case NpyDtype::kI8: e[0] = static_cast<uint8_t>(static_cast<int8_t>(v)); break;
      case NpyDtype::kU16: { uint16_t x = static_cast<uint16_t>(v); std::memcpy(e, &x, 2); break; }
      case NpyDtype::kI16: { int16_t x = static_cast<int16_t>(v); std::memcpy(e, &x, 2); break; }
      case NpyDtype::kF16: { uint16_t x = float_to_half(static_cast<float>(v)); std::memcpy(e, &x, 2); break; }
      case NpyDtype::kU32: { uint32_t x = static_cast<uint32_t>(v); std::memcpy(e, &x, 4); break; }
      case NpyDtype::kI32: { int32_t x = static_cast<int32_t>(v); std::memcpy(e, &x, 4); break; }
      case NpyDtype::kF32: { float x = static_cast<float>(v); std::memcpy(e, &x, 4); break; }
      case NpyDtype::kU64: { uint64_t x = static_cast<uint64_t>(v); std::memcpy(e, &x, 8); break; }
      case NpyDtype::kI64: { int64_t x = static_cast<int64_t>(v); std::memcpy(e, &x, 8); break; }
      case NpyDtype::kF64: std::memcpy(e, &v, 8); break;
    }
  }
  return a;
}

NpyArray NpyArray::from_float(std::vector<int64_t> shape, const std::vector<float>& values) {
  NpyArray a;
  a.dtype = NpyDtype::kF32;
  a.shape = std::move(shape);
  check(static_cast<int64_t>(values.size()) == a.numel(), "NpyArray::from_float: ", values.size(),
        " values for ", a.numel(), " elements");
  a.data.resize(values.size() * 4);
  std::memcpy(a.data.data(), values.data(), a.data.size());
  return a;
}

NpyArray parse_npy(const uint8_t* bytes, size_t size, const std::string& source) {
  if (size < 10 || std::memcmp(bytes, kMagic, 6) != 0)
    fail(source, ": not an .npy file (bad magic; ", size, " bytes)");
  const int major = bytes[6];
  uint64_t header_len = 0;
  size_t header_start = 0;
  if (major == 1) {
    header_len = rd16(bytes + 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (size < 12) fail(source, ": truncated .npy preamble (", size, " bytes)");
    header_len = rd32(bytes + 8);
    header_start = 12;
  } else {
    fail(source, ": unsupported .npy format version ", major, ".", static_cast<int>(bytes[7]));
  }
  if (header_len > kMaxHeaderLen) fail(source, ": .npy header length ", header_len, " is implausible");
  if (header_start + header_len > size)
    fail(source, ": truncated .npy header (needs ", header_len, " bytes, file has ", size - header_start, ")");
  std::string text(reinterpret_cast<const char*>(bytes + header_start), header_len);
  Header header = parse_header(text, source);
  bool swap = false;
  NpyArray array;
  array.dtype = parse_descr(header.descr, source, swap);
  array.shape = header.shape;
  // Element count with overflow protection.
  const size_t item = array.itemsize();
  uint64_t numel = 1;
  for (int64_t d : array.shape) {
    if (d != 0 && numel > std::numeric_limits<uint64_t>::max() / item / static_cast<uint64_t>(d))
      fail(source, ": .npy shape overflows (", text, ")");
    numel *= static_cast<uint64_t>(d);
  }
  const uint64_t data_size = numel * item;
  const size_t data_start = header_start + header_len;
  if (size - data_start != data_size)
    fail(source, ": .npy data is ", size - data_start, " bytes but shape and descr '", header.descr, "' need ",
         data_size, size - data_start < data_size ? " (truncated)" : " (trailing bytes)");
  array.data.assign(bytes + data_start, bytes + size);
  if (swap) {
    for (size_t i = 0; i < array.data.size(); i += item) std::reverse(&array.data[i], &array.data[i] + item);
  }
  if (header.fortran_order && array.shape.size() > 1) array.data = fortran_to_c(array.data, array.shape, item);
  return array;
}

NpyArray read_npy(const std::string& path) {
  std::vector<uint8_t> bytes = read_binary_file(path);
  return parse_npy(bytes.data(), bytes.size(), path);
}

std::vector<uint8_t> serialize_npy(const NpyArray& array) {
  check(array.data.size() == static_cast<size_t>(array.numel()) * array.itemsize(), "serialize_npy: data size ",
        array.data.size(), " does not match shape");
  std::string dict = "{'descr': '" + npy_descr(array.dtype) + "', 'fortran_order': False, 'shape': (";
  for (size_t i = 0; i < array.shape.size(); ++i) {
    dict += std::to_string(array.shape[i]);
    if (array.shape.size() == 1 || i + 1 < array.shape.size()) dict += ",";
    if (i + 1 < array.shape.size()) dict += " ";
  }
  dict += "), }";
  // Pad with spaces so that the data starts on a 64-byte boundary; header ends with '\n'.
  const bool v2 = dict.size() + 1 + 10 > 65535;
  const size_t preamble = v2 ? 12 : 10;
  size_t total = preamble + dict.size() + 1;
  size_t pad = (64 - total % 64) % 64;
  dict.append(pad, ' ');
  dict += '\n';
  std::vector<uint8_t> out;
  out.reserve(preamble + dict.size() + array.data.size());
  for (const uint8_t byte : kMagic) out.push_back(byte);  // (an insert or a 6-byte start: GCC 12 or 16 warns)
  out.push_back(v2 ? 2 : 1);
  out.push_back(0);
  if (v2) wr32(out, static_cast<uint32_t>(dict.size()));
  else wr16(out, static_cast<uint16_t>(dict.size()));
  out.insert(out.end(), dict.begin(), dict.end());
  out.insert(out.end(), array.data.begin(), array.data.end());
  return out;
}

void write_npy(const std::string& path, const NpyArray& array) { write_binary_file_atomic(path, serialize_npy(array)); }

}  // namespace egowam::io
