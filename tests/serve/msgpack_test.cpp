#include "egowam/serve/msgpack.h"

#include <gtest/gtest.h>

#include <cmath>

namespace egowam::serve::msgpack {
namespace {

// The msgpack spec's example {"compact": true, "schema": 0}, as any packer writes it.
TEST(Msgpack, DecodesTheSpecExample) {
  const std::string bytes("\x82\xa7" "compact" "\xc3\xa6" "schema" "\x00", 18);
  const Value v = decode(bytes);
  ASSERT_TRUE(v.is_map());
  ASSERT_EQ(v.map.size(), 2u);
  ASSERT_NE(v.find("compact"), nullptr);
  EXPECT_TRUE(v.find("compact")->boolean);
  EXPECT_EQ(v.find("schema")->integer, 0);
  EXPECT_EQ(v.find("missing"), nullptr);
}

TEST(Msgpack, WriterRoundTripsEveryType) {
  Writer w;
  w.map(11);
  const int64_t ints[] = {0, 127, 128, 65535, 65536, int64_t(1) << 40, -1, -32, -33, -(int64_t(1) << 40)};
  for (int i = 0; i < 10; ++i) {
    w.str("i" + std::to_string(i));
    w.integer(ints[i]);
  }
  w.bin("rest");
  w.array(6);
  w.nil();
  w.boolean(false);
  w.float32(1.5f);
  w.float64(-2.25);
  w.str(std::string(300, 'x'));
  w.bin(std::string(70000, '\x01'));
  const std::string bytes = w.take();
  const Value v = decode(bytes);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(v.find("i" + std::to_string(i))->integer, ints[i]) << i;
  const Value* rest = v.find("rest");  // a bin key is found like a str key
  ASSERT_NE(rest, nullptr);
  ASSERT_EQ(rest->array.size(), 6u);
  EXPECT_EQ(rest->array[0].type, Value::Type::kNil);
  EXPECT_EQ(rest->array[1].type, Value::Type::kBool);
  EXPECT_FALSE(rest->array[1].boolean);
  EXPECT_EQ(rest->array[2].number, 1.5);
  EXPECT_EQ(rest->array[3].number, -2.25);
  EXPECT_EQ(rest->array[4].bytes, std::string(300, 'x'));
  EXPECT_EQ(rest->array[5].type, Value::Type::kBin);
  EXPECT_EQ(rest->array[5].bytes.size(), 70000u);
}

TEST(Msgpack, UnsignedAboveInt64IsKept) {
  const std::string bytes = "\xcf\xff\xff\xff\xff\xff\xff\xff\xff";
  const Value v = decode(bytes);
  EXPECT_TRUE(v.is_unsigned);
  EXPECT_EQ(v.uinteger, ~uint64_t(0));
  Writer w;
  w.uinteger(~uint64_t(0));
  EXPECT_EQ(w.bytes(), bytes);
}

void expect_error(const std::string& bytes, const std::string& part, const DecodeLimits& limits = {}) {
  try {
    decode(bytes, limits);
    FAIL() << "expected an error containing '" << part << "'";
  } catch (const DecodeError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(Msgpack, BadInputThrowsNamingTheOffset) {
  expect_error("", "truncated");
  expect_error("\xc1", "0xc1");
  expect_error("\xa5" "abc", "truncated (5-byte str)");
  expect_error("\x92\x01", "truncated");
  expect_error("\x01\x02", "1 bytes after the first value");
  // A declared length far beyond the message is refused before anything is allocated.
  expect_error("\xdd\xff\xff\xff\xff", "items declared");
  expect_error(std::string("\xdf\x7f\xff\xff\xff\x00", 6), "items declared");
  expect_error("\xc6\xff\xff\xff\xff", "truncated");
  expect_error(std::string(100, '\x91') + "\x00", "nesting deeper than 32");
  DecodeLimits few;
  few.max_values = 10;
  expect_error("\x9f" + std::string(15, '\x00'), "more than 10 values", few);
}

}  // namespace
}  // namespace egowam::serve::msgpack
