#pragma once
// Thrift compact protocol (the encoding of Parquet's footer and page headers), internal to
// io/parquet. Reading decodes any struct into a generic tree (field id -> value), so unknown or
// newer fields are skipped by construction; writing emits the fields egowam's writer needs.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace egowam::io::parquet::thrift {

/// One decoded value. Structs keep their fields by id; lists (and sets) their elements; maps are
/// read and dropped (Parquet's metadata has none that egowam needs).
struct Value {
  enum class Kind { kBool, kInt, kDouble, kBinary, kList, kStruct, kMap } kind = Kind::kStruct;
  int64_t i = 0;  // bool (0/1) and every integer width
  double d = 0;
  std::string s;  // binary and string
  std::vector<Value> list;
  std::map<int, Value> fields;

  bool contains(int id) const { return fields.count(id) > 0; }
  /// Field `id` of a struct; throws naming `what` when absent or of another kind.
  const Value& field(int id, const std::string& what) const;
  int64_t int_field(int id, const std::string& what) const;
  int64_t int_field_or(int id, int64_t fallback) const;
  const std::string& string_field(int id, const std::string& what) const;
  const std::vector<Value>& list_field(int id, const std::string& what) const;
};

/// Decodes one struct from `data` (at most `size` bytes); `consumed` receives its length.
/// Errors (truncation, nesting deeper than 64, unknown types, sizes past the buffer) throw
/// egowam::Error naming `what`.
Value read_struct(const uint8_t* data, size_t size, size_t& consumed, const std::string& what);

/// Compact-protocol writer: fields must be written in increasing id order within a struct.
class Writer {
 public:
  void begin_struct();
  void end_struct();  // writes the stop byte
  void field_i32(int id, int32_t v) { field_int(id, 5, v); }
  void field_i64(int id, int64_t v) { field_int(id, 6, v); }
  void field_bool(int id, bool v);
  void field_binary(int id, const std::string& v);
  /// A list field of `count` elements of compact type `elem_type` (5 i32, 8 binary, 12 struct);
  /// then write each element with i32()/binary()/begin_struct()...end_struct().
  void field_list(int id, int elem_type, size_t count);
  void field_struct(int id);  // then the struct's fields and end_struct()
  void i32(int32_t v) { varint(zigzag(v)); }
  void binary(const std::string& v);
  const std::string& bytes() const { return out_; }

 private:
  void field_header(int id, int type);
  void field_int(int id, int type, int64_t v);
  void varint(uint64_t v);
  static uint64_t zigzag(int64_t v) { return (static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63); }
  std::string out_;
  std::vector<int> last_id_{0};
};

}  // namespace egowam::io::parquet::thrift
