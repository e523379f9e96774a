#pragma once
// Parquet's value and level encodings and page codecs, internal to io/parquet.
#include <cstdint>
#include <string>
#include <vector>

#include "egowam/io/parquet.h"

namespace egowam::io::parquet::encoding {

/// Bits needed for values 0..max_value.
int bit_width(uint64_t max_value);

/// RLE / bit-packed hybrid: exactly `count` values of `bit_width` bits from [p, p + n).
void decode_hybrid(const uint8_t* p, size_t n, int bit_width, size_t count, std::vector<int32_t>& out,
                   const std::string& what);
/// The hybrid encoding of `values` as RLE runs (and bit-packed groups for changing values).
void encode_hybrid(const std::vector<int32_t>& values, int bit_width, std::string& out);

/// DELTA_BINARY_PACKED: appends the block's values to `out`; returns the bytes it used.
size_t decode_delta(const uint8_t* p, size_t n, std::vector<int64_t>& out, const std::string& what);

/// Page payloads. `expected` is the page header's uncompressed size (checked exactly).
std::vector<uint8_t> decompress(int codec, const uint8_t* p, size_t n, size_t expected, const std::string& what);
std::string compress(Codec codec, const std::string& in);

}  // namespace egowam::io::parquet::encoding
