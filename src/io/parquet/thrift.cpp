#include "thrift.h"

#include <cstring>

#include "egowam/core/error.h"

namespace egowam::io::parquet::thrift {
namespace {

constexpr int kMaxDepth = 64;

// Compact protocol type ids.
enum : int {
  kStop = 0, kTrue = 1, kFalse = 2, kByte = 3, kI16 = 4, kI32 = 5, kI64 = 6, kDouble = 7,
  kBinary = 8, kList = 9, kSet = 10, kMap = 11, kStruct = 12,
};

class Reader {
 public:
  Reader(const uint8_t* data, size_t size, const std::string& what) : p_(data), begin_(data), end_(data + size), what_(what) {}
  size_t offset() const { return static_cast<size_t>(p_ - begin_); }

  Value read_struct(int depth) {
    check(depth < kMaxDepth, what_, ": thrift structs nested deeper than ", kMaxDepth, " at byte ", offset());
    Value v;
    v.kind = Value::Kind::kStruct;
    int last = 0;
    while (true) {
      const uint8_t header = byte();
      const int type = header & 0x0f;
      if (type == kStop) return v;
      const int delta = header >> 4;
      const int id = delta != 0 ? last + delta : static_cast<int>(unzigzag(varint()));
      last = id;
      if (type == kTrue || type == kFalse) {
        Value b;
        b.kind = Value::Kind::kBool;
        b.i = type == kTrue;
        v.fields[id] = std::move(b);
      } else {
        v.fields[id] = read_value(type, depth);
      }
    }
  }

 private:
  Value read_value(int type, int depth) {
    Value v;
    switch (type) {
      case kTrue:
      case kFalse:  // a bool inside a list: one byte, 1 = true
        v.kind = Value::Kind::kBool;
        v.i = byte() == kTrue;
        return v;
      case kByte:
        v.kind = Value::Kind::kInt;
        v.i = static_cast<int8_t>(byte());
        return v;
      case kI16:
      case kI32:
      case kI64:
        v.kind = Value::Kind::kInt;
        v.i = unzigzag(varint());
        return v;
      case kDouble: {
        need(8);
        v.kind = Value::Kind::kDouble;
        std::memcpy(&v.d, p_, 8);
        p_ += 8;
        return v;
      }
      case kBinary: {
        const uint64_t n = varint();
        need(n);
        v.kind = Value::Kind::kBinary;
        v.s.assign(reinterpret_cast<const char*>(p_), static_cast<size_t>(n));
        p_ += n;
        return v;
      }
      case kList:
      case kSet: {
        check(depth + 1 < kMaxDepth, what_, ": thrift lists nested deeper than ", kMaxDepth);
        const uint8_t header = byte();
        uint64_t n = header >> 4;
        if (n == 15) n = varint();
        const int elem = header & 0x0f;
        // Every element takes at least one byte: a count past the buffer is corrupt.
        check(n <= static_cast<uint64_t>(end_ - p_), what_, ": thrift list of ", n, " elements past the end at byte ", offset());
        v.kind = Value::Kind::kList;
        v.list.reserve(static_cast<size_t>(n));
        for (uint64_t k = 0; k < n; ++k) v.list.push_back(elem == kStruct ? read_struct(depth + 1) : read_value(elem, depth + 1));
        return v;
      }
      case kMap: {
        const uint64_t n = varint();
        v.kind = Value::Kind::kMap;
        if (n == 0) return v;
        check(n <= static_cast<uint64_t>(end_ - p_), what_, ": thrift map of ", n, " entries past the end at byte ", offset());
        const uint8_t types = byte();
        for (uint64_t k = 0; k < n; ++k) {
          const int kt = types >> 4, vt = types & 0x0f;
          if (kt == kStruct) read_struct(depth + 1); else read_value(kt, depth + 1);
          if (vt == kStruct) read_struct(depth + 1); else read_value(vt, depth + 1);
        }
        return v;
      }
      case kStruct:
        return read_struct(depth + 1);
      default:
        fail(what_, ": unknown thrift compact type ", type, " at byte ", offset());
    }
  }
  uint8_t byte() {
    need(1);
    return *p_++;
  }
  uint64_t varint() {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      const uint8_t b = byte();
      v |= static_cast<uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
    fail(what_, ": thrift varint longer than 10 bytes at byte ", offset());
  }
  static int64_t unzigzag(uint64_t v) { return static_cast<int64_t>(v >> 1) ^ -static_cast<int64_t>(v & 1); }
  void need(uint64_t n) {
    check(n <= static_cast<uint64_t>(end_ - p_), what_, ": thrift data truncated at byte ", offset(), " (", n,
          " more bytes needed)");
  }

  const uint8_t* p_;
  const uint8_t* begin_;
  const uint8_t* end_;
  const std::string& what_;
};

const char* kind_name(Value::Kind k) {
  switch (k) {
    case Value::Kind::kBool: return "bool";
    case Value::Kind::kInt: return "integer";
    case Value::Kind::kDouble: return "double";
    case Value::Kind::kBinary: return "binary";
    case Value::Kind::kList: return "list";
    case Value::Kind::kStruct: return "struct";
    case Value::Kind::kMap: return "map";
  }
  return "?";
}

const Value& typed(const Value& v, Value::Kind kind, int id, const std::string& what) {
  check(v.kind == kind, what, ": thrift field ", id, " is a ", kind_name(v.kind), ", expected a ", kind_name(kind));
  return v;
}

}  // namespace

const Value& Value::field(int id, const std::string& what) const {
  auto it = fields.find(id);
  check(it != fields.end(), what, ": required thrift field ", id, " is missing");
  return it->second;
}
int64_t Value::int_field(int id, const std::string& what) const {
  const Value& v = field(id, what);
  check(v.kind == Kind::kInt || v.kind == Kind::kBool, what, ": thrift field ", id, " is a ", kind_name(v.kind),
        ", expected an integer");
  return v.i;
}
int64_t Value::int_field_or(int id, int64_t fallback) const {
  auto it = fields.find(id);
  return it != fields.end() && (it->second.kind == Kind::kInt || it->second.kind == Kind::kBool) ? it->second.i : fallback;
}
const std::string& Value::string_field(int id, const std::string& what) const {
  return typed(field(id, what), Kind::kBinary, id, what).s;
}
const std::vector<Value>& Value::list_field(int id, const std::string& what) const {
  return typed(field(id, what), Kind::kList, id, what).list;
}

Value read_struct(const uint8_t* data, size_t size, size_t& consumed, const std::string& what) {
  Reader reader(data, size, what);
  Value v = reader.read_struct(0);
  consumed = reader.offset();
  return v;
}

void Writer::varint(uint64_t v) {
  while (v >= 0x80) {
    out_.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out_.push_back(static_cast<char>(v));
}
void Writer::field_header(int id, int type) {
  const int delta = id - last_id_.back();
  if (delta > 0 && delta <= 15) {
    out_.push_back(static_cast<char>((delta << 4) | type));
  } else {
    out_.push_back(static_cast<char>(type));
    varint(zigzag(id));
  }
  last_id_.back() = id;
}
void Writer::field_int(int id, int type, int64_t v) {
  field_header(id, type);
  varint(zigzag(v));
}
void Writer::field_bool(int id, bool v) { field_header(id, v ? kTrue : kFalse); }
void Writer::field_binary(int id, const std::string& v) {
  field_header(id, kBinary);
  binary(v);
}
void Writer::binary(const std::string& v) {
  varint(v.size());
  out_ += v;
}
void Writer::field_list(int id, int elem_type, size_t count) {
  field_header(id, kList);
  if (count < 15) {
    out_.push_back(static_cast<char>((count << 4) | static_cast<size_t>(elem_type)));
  } else {
    out_.push_back(static_cast<char>(0xf0 | elem_type));
    varint(count);
  }
}
void Writer::field_struct(int id) {
  field_header(id, kStruct);
  last_id_.push_back(0);
}
void Writer::begin_struct() { last_id_.push_back(0); }
void Writer::end_struct() {
  out_.push_back(static_cast<char>(kStop));
  last_id_.pop_back();
}

}  // namespace egowam::io::parquet::thrift
