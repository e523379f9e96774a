#include "encoding.h"

#include <snappy-c.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>

#include "egowam/core/error.h"
#include "egowam/io/zarr.h"

namespace egowam::io::parquet::encoding {
namespace {

uint64_t uleb(const uint8_t*& p, const uint8_t* end, const std::string& what) {
  uint64_t v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    check(p < end, what, ": varint runs past the end of the data");
    const uint8_t b = *p++;
    v |= static_cast<uint64_t>(b & 0x7f) << shift;
    if (!(b & 0x80)) return v;
  }
  fail(what, ": varint longer than 10 bytes");
}
int64_t zigzag_decode(uint64_t v) { return static_cast<int64_t>(v >> 1) ^ -static_cast<int64_t>(v & 1); }

void put_uleb(uint64_t v, std::string& out) {
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
}

// `count` values of `width` bits, least significant bit first, from p.
template <typename T>
void unpack(const uint8_t* p, int width, size_t count, T* out) {
  uint64_t bit = 0;
  for (size_t i = 0; i < count; ++i, bit += static_cast<uint64_t>(width)) {
    uint64_t v = 0;
    for (int b = 0; b < width; ++b) {
      const uint64_t at = bit + static_cast<uint64_t>(b);
      v |= static_cast<uint64_t>((p[at >> 3] >> (at & 7)) & 1) << b;
    }
    out[i] = static_cast<T>(v);
  }
}

}  // namespace

int bit_width(uint64_t max_value) {
  int w = 0;
  while (max_value > 0) {
    ++w;
    max_value >>= 1;
  }
  return w;
}

void decode_hybrid(const uint8_t* p, size_t n, int width, size_t count, std::vector<int32_t>& out,
                   const std::string& what) {
  check(width >= 0 && width <= 32, what, ": RLE bit width ", width, " is not in 0..32");
  const uint8_t* end = p + n;
  out.clear();
  out.reserve(count);
  if (width == 0) {  // every value is 0 and the data may be empty
    out.assign(count, 0);
    return;
  }
  const size_t value_bytes = static_cast<size_t>((width + 7) / 8);
  while (out.size() < count) {
    const uint64_t header = uleb(p, end, what);
    if (header & 1) {
      const uint64_t groups = header >> 1;
      check(groups > 0, what, ": empty bit-packed run");
      check(groups <= static_cast<uint64_t>(end - p) / static_cast<uint64_t>(width), what,
            ": bit-packed run of ", groups * 8, " values runs past the end of the data");
      const size_t values = static_cast<size_t>(groups * 8);
      const size_t take = std::min(values, count - out.size());
      const size_t at = out.size();
      out.resize(at + take);
      unpack(p, width, take, out.data() + at);
      p += groups * static_cast<uint64_t>(width);
    } else {
      const uint64_t run = header >> 1;
      check(run > 0, what, ": empty RLE run");
      check(static_cast<size_t>(end - p) >= value_bytes, what, ": RLE run value runs past the end of the data");
      uint32_t v = 0;
      for (size_t b = 0; b < value_bytes; ++b) v |= static_cast<uint32_t>(p[b]) << (8 * b);
      p += value_bytes;
      check(width == 32 || v < (1u << width), what, ": RLE value ", v, " does not fit ", width, " bits");
      const size_t take = static_cast<size_t>(std::min<uint64_t>(run, count - out.size()));
      out.insert(out.end(), take, static_cast<int32_t>(v));
    }
  }
}

void encode_hybrid(const std::vector<int32_t>& values, int width, std::string& out) {
  if (width == 0) return;
  const size_t value_bytes = static_cast<size_t>((width + 7) / 8);
  size_t i = 0;
  while (i < values.size()) {
    size_t j = i + 1;
    while (j < values.size() && values[j] == values[i]) ++j;
    put_uleb(static_cast<uint64_t>(j - i) << 1, out);
    for (size_t b = 0; b < value_bytes; ++b) out.push_back(static_cast<char>((static_cast<uint32_t>(values[i]) >> (8 * b)) & 0xff));
    i = j;
  }
}

size_t decode_delta(const uint8_t* p, size_t n, std::vector<int64_t>& out, const std::string& what) {
  const uint8_t* begin = p;
  const uint8_t* end = p + n;
  const uint64_t block = uleb(p, end, what), miniblocks = uleb(p, end, what), total = uleb(p, end, what);
  int64_t value = zigzag_decode(uleb(p, end, what));
  check(block > 0 && block % 128 == 0 && miniblocks > 0 && block % miniblocks == 0 && (block / miniblocks) % 32 == 0,
        what, ": DELTA_BINARY_PACKED block size ", block, " with ", miniblocks, " miniblocks is invalid");
  check(total <= static_cast<uint64_t>(n) * 64 + 1, what, ": DELTA_BINARY_PACKED claims ", total,
        " values in ", n, " bytes");
  const uint64_t per_mini = block / miniblocks;
  if (total == 0) return static_cast<size_t>(p - begin);
  out.push_back(value);
  uint64_t left = total - 1;
  std::vector<uint64_t> deltas(static_cast<size_t>(per_mini));
  while (left > 0) {
    const int64_t min_delta = zigzag_decode(uleb(p, end, what));
    check(static_cast<uint64_t>(end - p) >= miniblocks, what, ": DELTA_BINARY_PACKED bit widths run past the end");
    const uint8_t* widths = p;
    p += miniblocks;
    for (uint64_t m = 0; m < miniblocks && left > 0; ++m) {
      const int w = widths[m];
      check(w <= 64, what, ": DELTA_BINARY_PACKED bit width ", w, " is over 64");
      const uint64_t bytes = per_mini * static_cast<uint64_t>(w) / 8;
      check(bytes <= static_cast<uint64_t>(end - p), what, ": DELTA_BINARY_PACKED miniblock runs past the end");
      unpack(p, w, static_cast<size_t>(per_mini), deltas.data());
      p += bytes;
      const uint64_t take = std::min(left, per_mini);
      for (uint64_t k = 0; k < take; ++k) {
        value = static_cast<int64_t>(static_cast<uint64_t>(value) + static_cast<uint64_t>(min_delta) + deltas[k]);
        out.push_back(value);
      }
      left -= take;
    }
  }
  return static_cast<size_t>(p - begin);
}

std::vector<uint8_t> decompress(int codec, const uint8_t* p, size_t n, size_t expected, const std::string& what) {
  std::vector<uint8_t> out;
  switch (codec) {
    case static_cast<int>(Codec::kUncompressed):
      check(n == expected, what, ": uncompressed page of ", n, " bytes, header says ", expected);
      out.assign(p, p + n);
      return out;
    case static_cast<int>(Codec::kSnappy): {
      size_t length = 0;
      check(snappy_uncompressed_length(reinterpret_cast<const char*>(p), n, &length) == SNAPPY_OK && length == expected,
            what, ": snappy page does not decompress to the ", expected, " bytes its header says");
      out.resize(length);
      check(snappy_uncompress(reinterpret_cast<const char*>(p), n, reinterpret_cast<char*>(out.data()), &length) ==
                    SNAPPY_OK && length == expected,
            what, ": corrupt snappy page");
      return out;
    }
    case static_cast<int>(Codec::kGzip): {
      out.resize(expected);
      z_stream s{};
      check(inflateInit2(&s, 15 + 32) == Z_OK, what, ": cannot start zlib");
      s.next_in = const_cast<Bytef*>(p);
      s.avail_in = static_cast<uInt>(n);
      s.next_out = out.data();
      s.avail_out = static_cast<uInt>(expected);
      int rc = Z_OK;
      while (rc == Z_OK) {
        rc = inflate(&s, Z_FINISH);
        // Concatenated gzip members: restart after each one while input remains.
        if (rc == Z_STREAM_END && s.avail_in > 0 && s.avail_out > 0) rc = inflateReset(&s);
      }
      const size_t produced = expected - s.avail_out;
      inflateEnd(&s);
      check(rc == Z_STREAM_END && produced == expected, what, ": gzip page does not decompress to the ", expected,
            " bytes its header says");
      return out;
    }
    case static_cast<int>(Codec::kZstd): {
      out = zarr::zstd_decompress(p, n, expected, what);
      check(out.size() == expected, what, ": zstd page decompresses to ", out.size(), " bytes, header says ", expected);
      return out;
    }
    default:
      fail(what, ": unsupported compression codec ", codec,
           " (supported: 0 uncompressed, 1 snappy, 2 gzip, 6 zstd)");
  }
}

std::string compress(Codec codec, const std::string& in) {
  switch (codec) {
    case Codec::kUncompressed:
      return in;
    case Codec::kSnappy: {
      size_t length = snappy_max_compressed_length(in.size());
      std::string out(length, '\0');
      check(snappy_compress(in.data(), in.size(), out.data(), &length) == SNAPPY_OK, "parquet: snappy compression failed");
      out.resize(length);
      return out;
    }
    case Codec::kGzip: {
      z_stream s{};
      check(deflateInit2(&s, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) == Z_OK, "parquet: cannot start zlib");
      std::string out(deflateBound(&s, static_cast<uLong>(in.size())) + 32, '\0');
      s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
      s.avail_in = static_cast<uInt>(in.size());
      s.next_out = reinterpret_cast<Bytef*>(out.data());
      s.avail_out = static_cast<uInt>(out.size());
      const int rc = deflate(&s, Z_FINISH);
      out.resize(s.total_out);
      deflateEnd(&s);
      check(rc == Z_STREAM_END, "parquet: gzip compression failed");
      return out;
    }
    case Codec::kZstd: {
      auto v = zarr::zstd_compress(in.data(), in.size(), 3);
      return std::string(v.begin(), v.end());
    }
  }
  fail("parquet: unknown codec");
}

}  // namespace egowam::io::parquet::encoding
