#include "egowam/serve/msgpack.h"

#include <cstring>
#include <limits>

namespace egowam::serve::msgpack {
namespace {

class Reader {
 public:
  Reader(std::string_view data, const DecodeLimits& limits) : data_(data), limits_(limits) {}

  Value value(int depth) {
    if (depth > limits_.max_depth) error("nesting deeper than ", limits_.max_depth);
    if (++values_ > limits_.max_values) error("more than ", limits_.max_values, " values");
    const uint8_t tag = byte();
    Value v;
    // Fixed-size forms: positive/negative fixint, fixmap, fixarray, fixstr.
    if (tag <= 0x7f) return integer(tag);
    if (tag >= 0xe0) return integer(static_cast<int8_t>(tag));
    if ((tag & 0xf0) == 0x80) return map(tag & 0x0f, depth);
    if ((tag & 0xf0) == 0x90) return array(tag & 0x0f, depth);
    if ((tag & 0xe0) == 0xa0) return text(Value::Type::kStr, tag & 0x1f);
    switch (tag) {
      case 0xc0: return v;
      case 0xc2: case 0xc3:
        v.type = Value::Type::kBool;
        v.boolean = tag == 0xc3;
        return v;
      case 0xc4: return text(Value::Type::kBin, big(1));
      case 0xc5: return text(Value::Type::kBin, big(2));
      case 0xc6: return text(Value::Type::kBin, big(4));
      case 0xc7: return ext(big(1));
      case 0xc8: return ext(big(2));
      case 0xc9: return ext(big(4));
      case 0xca: {
        const uint32_t bits = static_cast<uint32_t>(big(4));
        float f;
        std::memcpy(&f, &bits, 4);
        v.type = Value::Type::kFloat;
        v.number = f;
        return v;
      }
      case 0xcb: {
        const uint64_t bits = big(8);
        v.type = Value::Type::kFloat;
        std::memcpy(&v.number, &bits, 8);
        return v;
      }
      case 0xcc: return integer(static_cast<int64_t>(big(1)));
      case 0xcd: return integer(static_cast<int64_t>(big(2)));
      case 0xce: return integer(static_cast<int64_t>(big(4)));
      case 0xcf: {
        const uint64_t u = big(8);
        if (u <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) return integer(static_cast<int64_t>(u));
        v.type = Value::Type::kInt;
        v.is_unsigned = true;
        v.uinteger = u;
        return v;
      }
      case 0xd0: return integer(static_cast<int8_t>(big(1)));
      case 0xd1: return integer(static_cast<int16_t>(big(2)));
      case 0xd2: return integer(static_cast<int32_t>(big(4)));
      case 0xd3: return integer(static_cast<int64_t>(big(8)));
      case 0xd4: return ext(1);
      case 0xd5: return ext(2);
      case 0xd6: return ext(4);
      case 0xd7: return ext(8);
      case 0xd8: return ext(16);
      case 0xd9: return text(Value::Type::kStr, big(1));
      case 0xda: return text(Value::Type::kStr, big(2));
      case 0xdb: return text(Value::Type::kStr, big(4));
      case 0xdc: return array(big(2), depth);
      case 0xdd: return array(big(4), depth);
      case 0xde: return map(big(2), depth);
      case 0xdf: return map(big(4), depth);
      default: error("byte 0x", hex(tag), " is not a msgpack type (0xc1 is never used)");
    }
  }

  size_t offset() const { return pos_; }
  bool at_end() const { return pos_ == data_.size(); }

  template <typename... Args>
  [[noreturn]] void error(Args&&... args) const {
    throw DecodeError(detail::concat("not msgpack: at byte ", pos_, " of ", data_.size(), ": ",
                                     std::forward<Args>(args)...));
  }

 private:
  static std::string hex(uint8_t b) {
    const char* digits = "0123456789abcdef";
    return {digits[b >> 4], digits[b & 15]};
  }
  uint8_t byte() {
    if (pos_ >= data_.size()) error("truncated (a value was expected)");
    return static_cast<uint8_t>(data_[pos_++]);
  }
  uint64_t big(int n) {
    if (data_.size() - pos_ < static_cast<size_t>(n)) error("truncated (", n, "-byte field)");
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v = (v << 8) | static_cast<uint8_t>(data_[pos_++]);
    return v;
  }
  Value integer(int64_t i) {
    Value v;
    v.type = Value::Type::kInt;
    v.integer = i;
    return v;
  }
  Value text(Value::Type type, uint64_t n) {
    if (data_.size() - pos_ < n) error("truncated (", n, "-byte ", type == Value::Type::kStr ? "str" : "bin", ")");
    Value v;
    v.type = type;
    v.bytes = data_.substr(pos_, n);
    pos_ += n;
    return v;
  }
  Value ext(uint64_t n) {
    big(1);  // the extension type
    Value v = text(Value::Type::kBin, n);
    v.type = Value::Type::kExt;
    return v;
  }
  // Every element takes at least one byte: a declared count above the bytes left is truncated.
  void check_count(uint64_t items) {
    if (items > data_.size() - pos_) error("truncated (", items, " items declared, ", data_.size() - pos_, " bytes left)");
  }
  Value array(uint64_t n, int depth) {
    check_count(n);
    Value v;
    v.type = Value::Type::kArray;
    v.array.reserve(n);
    for (uint64_t i = 0; i < n; ++i) v.array.push_back(value(depth + 1));
    return v;
  }
  Value map(uint64_t n, int depth) {
    check_count(2 * n);
    Value v;
    v.type = Value::Type::kMap;
    v.map.reserve(n);
    for (uint64_t i = 0; i < n; ++i) {
      Value key = value(depth + 1);
      Value item = value(depth + 1);
      v.map.emplace_back(std::move(key), std::move(item));
    }
    return v;
  }

  std::string_view data_;
  DecodeLimits limits_;
  size_t pos_ = 0;
  int64_t values_ = 0;
};

}  // namespace

const Value* Value::find(std::string_view key) const {
  if (type != Type::kMap) return nullptr;
  for (const auto& [k, v] : map)
    if (k.is_text() && k.bytes == key) return &v;
  return nullptr;
}

const char* Value::type_name() const {
  switch (type) {
    case Type::kNil: return "nil";
    case Type::kBool: return "bool";
    case Type::kInt: return "int";
    case Type::kFloat: return "float";
    case Type::kStr: return "str";
    case Type::kBin: return "bin";
    case Type::kArray: return "array";
    case Type::kMap: return "map";
    case Type::kExt: return "ext";
  }
  return "?";
}

Value decode(std::string_view data, const DecodeLimits& limits) {
  Reader reader(data, limits);
  Value v = reader.value(0);
  if (!reader.at_end()) reader.error(data.size() - reader.offset(), " bytes after the first value");
  return v;
}

void Writer::header(uint8_t type, uint64_t value, int bytes) {
  out_.push_back(static_cast<char>(type));
  for (int i = bytes - 1; i >= 0; --i) out_.push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

void Writer::nil() { out_.push_back(static_cast<char>(0xc0)); }
void Writer::boolean(bool value) { out_.push_back(static_cast<char>(value ? 0xc3 : 0xc2)); }

void Writer::integer(int64_t value) {
  if (value >= 0 && value <= 0x7f) {
    out_.push_back(static_cast<char>(value));
  } else if (value < 0 && value >= -32) {
    out_.push_back(static_cast<char>(static_cast<int8_t>(value)));
  } else if (value >= 0) {
    if (value <= 0xffff) header(0xcd, static_cast<uint64_t>(value), 2);
    else if (value <= 0xffffffffLL) header(0xce, static_cast<uint64_t>(value), 4);
    else header(0xcf, static_cast<uint64_t>(value), 8);
  } else {
    if (value >= std::numeric_limits<int32_t>::min()) header(0xd2, static_cast<uint32_t>(static_cast<int32_t>(value)), 4);
    else header(0xd3, static_cast<uint64_t>(value), 8);
  }
}

void Writer::uinteger(uint64_t value) {
  if (value <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) return integer(static_cast<int64_t>(value));
  header(0xcf, value, 8);
}

void Writer::float32(float value) {
  uint32_t bits;
  std::memcpy(&bits, &value, 4);
  header(0xca, bits, 4);
}

void Writer::float64(double value) {
  uint64_t bits;
  std::memcpy(&bits, &value, 8);
  header(0xcb, bits, 8);
}

void Writer::str(std::string_view value) {
  const uint64_t n = value.size();
  if (n < 32) out_.push_back(static_cast<char>(0xa0 | n));
  else if (n <= 0xff) header(0xd9, n, 1);
  else if (n <= 0xffff) header(0xda, n, 2);
  else header(0xdb, n, 4);
  out_.append(value);
}

void Writer::bin(std::string_view value) {
  const uint64_t n = value.size();
  if (n <= 0xff) header(0xc4, n, 1);
  else if (n <= 0xffff) header(0xc5, n, 2);
  else header(0xc6, n, 4);
  out_.append(value);
}

void Writer::array(uint32_t size) {
  if (size < 16) out_.push_back(static_cast<char>(0x90 | size));
  else if (size <= 0xffff) header(0xdc, size, 2);
  else header(0xdd, size, 4);
}

void Writer::map(uint32_t size) {
  if (size < 16) out_.push_back(static_cast<char>(0x80 | size));
  else if (size <= 0xffff) header(0xde, size, 2);
  else header(0xdf, size, 4);
}

}  // namespace egowam::serve::msgpack
