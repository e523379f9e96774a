#pragma once
// A small msgpack codec (https://github.com/msgpack/msgpack/blob/master/spec.md) for the policy
// server's wire format. Decoding is bounded (nesting depth, value count, declared lengths
// checked against the bytes left) so that any input either decodes or throws DecodeError;
// strings and binaries are views into the decoded buffer, which must outlive the Value.
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "egowam/core/error.h"

namespace egowam::serve::msgpack {

/// Input that is not (bounded) msgpack.
class DecodeError : public Error {
 public:
  explicit DecodeError(const std::string& message) : Error(message) {}
};

struct Value {
  enum class Type { kNil, kBool, kInt, kFloat, kStr, kBin, kArray, kMap, kExt };
  Type type = Type::kNil;
  bool boolean = false;
  /// kInt: `integer`, or `uinteger` when `is_unsigned` (values above INT64_MAX).
  int64_t integer = 0;
  uint64_t uinteger = 0;
  bool is_unsigned = false;
  double number = 0;       // kFloat (float32 widened)
  std::string_view bytes;  // kStr, kBin, kExt (payload)
  std::vector<Value> array;
  std::vector<std::pair<Value, Value>> map;  // in message order

  bool is_map() const { return type == Type::kMap; }
  /// str or bin (numpy's msgpack keys are bin, Python's str keys str).
  bool is_text() const { return type == Type::kStr || type == Type::kBin; }
  /// The value under `key` (a str or bin key), nullptr when absent or not a map.
  const Value* find(std::string_view key) const;
  /// "nil", "bool", "int", "float", "str", "bin", "array", "map", "ext": for messages.
  const char* type_name() const;
};

struct DecodeLimits {
  /// Deepest nesting of arrays and maps.
  int max_depth = 32;
  /// Most values (every array element, map key and map value counts).
  int64_t max_values = 100000;
};

/// Decodes one msgpack value spanning all of `data`; throws DecodeError ("not msgpack: ...")
/// naming the byte offset on truncated, trailing or over-limit input.
Value decode(std::string_view data, const DecodeLimits& limits = {});

/// Appends msgpack to a buffer; the caller writes map and array headers before their items.
class Writer {
 public:
  void nil();
  void boolean(bool value);
  void integer(int64_t value);
  void uinteger(uint64_t value);
  void float32(float value);
  void float64(double value);
  void str(std::string_view value);
  void bin(std::string_view value);
  void array(uint32_t size);
  void map(uint32_t size);
  const std::string& bytes() const { return out_; }
  std::string take() { return std::move(out_); }

 private:
  void header(uint8_t type, uint64_t value, int bytes);
  std::string out_;
};

}  // namespace egowam::serve::msgpack
