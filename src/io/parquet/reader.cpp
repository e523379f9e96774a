// Parquet reading (io/parquet.h): footer, schema, row groups, pages, levels and values.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>

#include "egowam/core/error.h"
#include "egowam/io/parquet.h"
#include "encoding.h"
#include "thrift.h"

namespace egowam::io::parquet {
namespace {

constexpr int kMaxSchemaDepth = 16;
constexpr int64_t kMaxPageBytes = int64_t{1} << 31;  // Parquet pages are int32-sized
constexpr int kPageData = 0, kPageIndex = 1, kPageDictionary = 2, kPageDataV2 = 3;
constexpr int kPlain = 0, kPlainDictionary = 2, kRle = 3, kBitPacked = 4, kDeltaBinaryPacked = 5,
              kDeltaLengthByteArray = 6, kDeltaByteArray = 7, kRleDictionary = 8, kByteStreamSplit = 9;
constexpr int kConvertedUtf8 = 0, kConvertedList = 3;

std::string read_range(const std::string& path, int64_t offset, int64_t size) {
  std::ifstream in(path, std::ios::binary);
  check(in.good(), path, ": cannot open");
  in.seekg(offset);
  std::string out(static_cast<size_t>(size), '\0');
  in.read(out.data(), size);
  check(in.gcount() == size, path, ": short read of ", size, " bytes at offset ", offset);
  return out;
}

uint32_t le32(const uint8_t* p) { return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
                                         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24; }

// Values of one physical type, appended page by page.
struct Values {
  std::vector<int64_t>* ints;
  std::vector<double>* reals;
  std::vector<std::string>* bytes;
};

// PLAIN: `count` values of `info`'s type from [p, end); returns the end of what it read.
const uint8_t* decode_plain(const ColumnInfo& info, const uint8_t* p, const uint8_t* end, size_t count, Values out,
                            const std::string& what) {
  auto need = [&](uint64_t n) {
    check(n <= static_cast<uint64_t>(end - p), what, ": PLAIN ", physical_name(info.type), " values run past the page end");
  };
  // `count` little-endian values of type T, appended to `into`.
  auto fixed = [&](auto tag, const uint8_t* q, size_t count_, auto& into) {
    using T = decltype(tag);
    need(sizeof(T) * static_cast<uint64_t>(count_));
    for (size_t i = 0; i < count_; ++i) {
      T v;
      std::memcpy(&v, q + sizeof(T) * i, sizeof(T));
      into.push_back(v);
    }
    return q + sizeof(T) * count_;
  };
  switch (info.type) {
    case Physical::kBoolean:
      need((count + 7) / 8);
      for (size_t i = 0; i < count; ++i) out.ints->push_back((p[i >> 3] >> (i & 7)) & 1);
      return p + (count + 7) / 8;
    case Physical::kInt32:
      return fixed(int32_t{}, p, count, *out.ints);
    case Physical::kInt64:
      return fixed(int64_t{}, p, count, *out.ints);
    case Physical::kFloat:
      return fixed(float{}, p, count, *out.reals);
    case Physical::kDouble:
      return fixed(double{}, p, count, *out.reals);
    case Physical::kByteArray:
      for (size_t i = 0; i < count; ++i) {
        need(4);
        const uint32_t n = le32(p);
        p += 4;
        need(n);
        out.bytes->emplace_back(reinterpret_cast<const char*>(p), n);
        p += n;
      }
      return p;
    case Physical::kFixedLenByteArray:
      check(info.type_length > 0, what, ": fixed-length byte array of length ", info.type_length);
      need(static_cast<uint64_t>(info.type_length) * count);
      for (size_t i = 0; i < count; ++i) out.bytes->emplace_back(reinterpret_cast<const char*>(p + i * info.type_length),
                                                                 static_cast<size_t>(info.type_length));
      return p + static_cast<size_t>(info.type_length) * count;
    case Physical::kInt96:
      break;
  }
  fail(what, ": physical type ", physical_name(info.type), " is not supported");
}

// DELTA_LENGTH_BYTE_ARRAY: lengths (delta-packed), then the concatenated bytes.
const uint8_t* decode_delta_length(const uint8_t* p, const uint8_t* end, size_t count, std::vector<std::string>& out,
                                   const std::string& what) {
  std::vector<int64_t> lengths;
  p += encoding::decode_delta(p, static_cast<size_t>(end - p), lengths, what);
  check(lengths.size() == count, what, ": DELTA_LENGTH_BYTE_ARRAY has ", lengths.size(), " lengths for ", count, " values");
  for (int64_t n : lengths) {
    check(n >= 0 && n <= end - p, what, ": DELTA_LENGTH_BYTE_ARRAY value of ", n, " bytes runs past the page end");
    out.emplace_back(reinterpret_cast<const char*>(p), static_cast<size_t>(n));
    p += n;
  }
  return p;
}

void decode_values(const ColumnInfo& info, int encoding_id, const uint8_t* p, const uint8_t* end, size_t count,
                   const Column* dictionary, Values out, const std::string& what) {
  switch (encoding_id) {
    case kPlain:
      decode_plain(info, p, end, count, out, what);
      return;
    case kPlainDictionary:
    case kRleDictionary: {
      check(dictionary != nullptr, what, ": dictionary-encoded page without a dictionary page");
      if (count == 0) return;
      check(p < end, what, ": dictionary page indices are missing");
      const int width = *p++;
      std::vector<int32_t> indices;
      encoding::decode_hybrid(p, static_cast<size_t>(end - p), width, count, indices, what);
      const size_t size = std::max({dictionary->ints.size(), dictionary->reals.size(), dictionary->bytes.size()});
      for (int32_t i : indices) {
        check(i >= 0 && static_cast<size_t>(i) < size, what, ": dictionary index ", i, " is past the dictionary's ",
              size, " values");
        if (!dictionary->ints.empty()) out.ints->push_back(dictionary->ints[static_cast<size_t>(i)]);
        else if (!dictionary->reals.empty()) out.reals->push_back(dictionary->reals[static_cast<size_t>(i)]);
        else out.bytes->push_back(dictionary->bytes[static_cast<size_t>(i)]);
      }
      return;
    }
    case kRle: {
      check(info.type == Physical::kBoolean, what, ": RLE values for a ", physical_name(info.type), " column");
      check(end - p >= 4, what, ": RLE boolean values lack their length");
      const uint32_t n = le32(p);
      check(n <= static_cast<uint64_t>(end - p - 4), what, ": RLE boolean values run past the page end");
      std::vector<int32_t> bits;
      encoding::decode_hybrid(p + 4, n, 1, count, bits, what);
      out.ints->insert(out.ints->end(), bits.begin(), bits.end());
      return;
    }
    case kDeltaBinaryPacked: {
      check(info.type == Physical::kInt32 || info.type == Physical::kInt64, what, ": DELTA_BINARY_PACKED for a ",
            physical_name(info.type), " column");
      std::vector<int64_t> v;
      encoding::decode_delta(p, static_cast<size_t>(end - p), v, what);
      check(v.size() == count, what, ": DELTA_BINARY_PACKED has ", v.size(), " values, the levels say ", count);
      for (int64_t x : v) out.ints->push_back(info.type == Physical::kInt32 ? static_cast<int32_t>(x) : x);
      return;
    }
    case kDeltaLengthByteArray:
      check(info.type == Physical::kByteArray, what, ": DELTA_LENGTH_BYTE_ARRAY for a ", physical_name(info.type), " column");
      decode_delta_length(p, end, count, *out.bytes, what);
      return;
    case kDeltaByteArray: {
      check(info.type == Physical::kByteArray || info.type == Physical::kFixedLenByteArray, what,
            ": DELTA_BYTE_ARRAY for a ", physical_name(info.type), " column");
      std::vector<int64_t> prefixes;
      p += encoding::decode_delta(p, static_cast<size_t>(end - p), prefixes, what);
      check(prefixes.size() == count, what, ": DELTA_BYTE_ARRAY has ", prefixes.size(), " prefixes for ", count, " values");
      std::vector<std::string> suffixes;
      decode_delta_length(p, end, count, suffixes, what);
      std::string previous;
      for (size_t i = 0; i < count; ++i) {
        check(prefixes[i] >= 0 && static_cast<size_t>(prefixes[i]) <= previous.size(), what,
              ": DELTA_BYTE_ARRAY prefix ", prefixes[i], " is longer than the previous value");
        previous = previous.substr(0, static_cast<size_t>(prefixes[i])) + suffixes[i];
        out.bytes->push_back(previous);
      }
      return;
    }
    case kByteStreamSplit: {
      const size_t width = info.type == Physical::kFloat || info.type == Physical::kInt32 ? 4
                           : info.type == Physical::kDouble || info.type == Physical::kInt64 ? 8 : 0;
      check(width > 0, what, ": BYTE_STREAM_SPLIT for a ", physical_name(info.type), " column");
      check(static_cast<uint64_t>(end - p) >= width * count, what, ": BYTE_STREAM_SPLIT values run past the page end");
      std::string joined(width * count, '\0');
      for (size_t i = 0; i < count; ++i)
        for (size_t b = 0; b < width; ++b) joined[i * width + b] = static_cast<char>(p[b * count + i]);
      const auto* q = reinterpret_cast<const uint8_t*>(joined.data());
      decode_plain(info, q, q + joined.size(), count, out, what);
      return;
    }
    case kBitPacked:
    default:
      fail(what, ": unsupported value encoding ", encoding_id,
           " (supported: PLAIN, PLAIN_DICTIONARY, RLE, DELTA_BINARY_PACKED, DELTA_LENGTH_BYTE_ARRAY, DELTA_BYTE_ARRAY, "
           "RLE_DICTIONARY, BYTE_STREAM_SPLIT)");
  }
}

}  // namespace

const char* physical_name(Physical type) {
  switch (type) {
    case Physical::kBoolean: return "BOOLEAN";
    case Physical::kInt32: return "INT32";
    case Physical::kInt64: return "INT64";
    case Physical::kInt96: return "INT96";
    case Physical::kFloat: return "FLOAT";
    case Physical::kDouble: return "DOUBLE";
    case Physical::kByteArray: return "BYTE_ARRAY";
    case Physical::kFixedLenByteArray: return "FIXED_LEN_BYTE_ARRAY";
  }
  return "?";
}

std::string ColumnInfo::dotted() const {
  std::string s;
  for (const auto& p : path) s += (s.empty() ? "" : ".") + p;
  return s;
}

File File::open(const std::string& path) {
  File f;
  f.path_ = path;
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  check(in.good(), path, ": cannot open Parquet file");
  f.file_size_ = static_cast<int64_t>(in.tellg());
  check(f.file_size_ >= 12, path, ": not a Parquet file (", f.file_size_, " bytes, too short)");
  const std::string head = read_range(path, 0, 4), tail = read_range(path, f.file_size_ - 8, 8);
  check(head == "PAR1" && tail.substr(4) == "PAR1", path, ": not a Parquet file (no PAR1 magic at both ends)");
  const int64_t footer = le32(reinterpret_cast<const uint8_t*>(tail.data()));
  check(footer > 0 && footer <= f.file_size_ - 12, path, ": footer length ", footer, " does not fit the file of ",
        f.file_size_, " bytes");
  const std::string meta_bytes = read_range(path, f.file_size_ - 8 - footer, footer);
  const std::string what = path + ": footer";
  size_t used = 0;
  const thrift::Value meta =
      thrift::read_struct(reinterpret_cast<const uint8_t*>(meta_bytes.data()), meta_bytes.size(), used, what);
  f.rows_ = meta.int_field(3, what + " num_rows");
  check(f.rows_ >= 0, what, ": num_rows = ", f.rows_);
  if (meta.contains(5)) {
    for (const auto& kv : meta.list_field(5, what + " key_value_metadata")) {
      const std::string key = kv.string_field(1, what + " key_value_metadata key");
      f.metadata_[key] = kv.contains(2) ? kv.string_field(2, what + " key_value_metadata value") : "";
    }
  }

  // Schema: a depth-first list; element 0 is the root, groups say how many children follow.
  const auto& schema = meta.list_field(2, what + " schema");
  check(!schema.empty(), what, ": empty schema");
  size_t next = 1;
  // element_def: the definition level of the first repeated field; inner_def: of the second.
  std::function<void(std::vector<std::string>, int, int, int, bool, int, int, int)> walk;
  walk = [&](std::vector<std::string> parent, int def, int rep, int depth, bool top_list, int row_def, int element_def,
             int inner_def) {
    check(next < schema.size(), what, ": schema ends inside a group");
    check(depth <= kMaxSchemaDepth, what, ": schema nested deeper than ", kMaxSchemaDepth);
    const thrift::Value& e = schema[next++];
    const std::string name = e.string_field(4, what + " schema element name");
    const int repetition = static_cast<int>(e.int_field_or(3, 0));
    check(repetition >= 0 && repetition <= 2, what, ": schema element '", name, "' has repetition ", repetition);
    if (repetition != 0) ++def;
    if (repetition == 2) {
      ++rep;
      (rep == 1 ? element_def : inner_def) = def;
    }
    parent.push_back(name);
    const int64_t converted = e.int_field_or(6, -1);
    const bool logical_list = e.contains(10) && e.fields.at(10).kind == thrift::Value::Kind::kStruct &&
                              e.fields.at(10).contains(3);
    const bool logical_string = e.contains(10) && e.fields.at(10).kind == thrift::Value::Kind::kStruct &&
                                e.fields.at(10).contains(1);
    if (depth == 0) {
      top_list = converted == kConvertedList || logical_list;
      row_def = def;
    }
    const int64_t children = e.int_field_or(5, 0);
    if (children > 0) {
      check(children <= static_cast<int64_t>(schema.size() - next), what, ": schema group '", name, "' claims ",
            children, " children, ", schema.size() - next, " elements follow");
      for (int64_t c = 0; c < children; ++c)
        walk(parent, def, rep, depth + 1, top_list, row_def, element_def, inner_def);
      return;
    }
    ColumnInfo info;
    info.path = parent;
    info.name = parent.front();
    const int64_t type = e.int_field(1, what + " schema element '" + name + "' type");
    check(type >= 0 && type <= 7, what, ": schema element '", name, "' has physical type ", type);
    info.type = static_cast<Physical>(type);
    info.type_length = static_cast<int>(e.int_field_or(2, 0));
    info.max_def = def;
    info.max_rep = rep;
    check(rep <= 2, path, ": column '", info.dotted(), "' is nested ", rep, " lists deep (two levels are supported)");
    info.list = top_list && rep >= 1;
    check(rep == 0 || info.list, path, ": column '", info.dotted(), "' is repeated outside a LIST field");
    info.row_def = row_def;
    info.element_def = element_def;
    info.inner_element_def = inner_def;
    info.utf8 = converted == kConvertedUtf8 || logical_string;
    f.columns_.push_back(info);
  };
  const int64_t top = schema[0].int_field_or(5, 0);
  for (int64_t c = 0; c < top; ++c) walk({}, 0, 0, 0, false, 0, 0, 0);
  check(next == schema.size(), what, ": schema has ", schema.size() - next, " elements outside the root");

  // Row groups: one chunk per leaf, in schema order.
  int64_t rows = 0;
  const auto& groups = meta.contains(4) ? meta.list_field(4, what + " row_groups") : std::vector<thrift::Value>{};
  for (size_t g = 0; g < groups.size(); ++g) {
    const std::string gwhat = what + " row group " + std::to_string(g);
    const auto& chunks = groups[g].list_field(1, gwhat + " columns");
    check(chunks.size() == f.columns_.size(), gwhat, ": ", chunks.size(), " column chunks for ", f.columns_.size(),
          " leaf columns");
    std::vector<Chunk> out;
    const int64_t group_rows = groups[g].int_field(3, gwhat + " num_rows");
    rows += group_rows;
    for (size_t c = 0; c < chunks.size(); ++c) {
      const ColumnInfo& info = f.columns_[c];
      const std::string cwhat = path + ": column '" + info.dotted() + "' row group " + std::to_string(g);
      check(!chunks[c].contains(1), cwhat, ": column data in another file is not supported");
      const thrift::Value& m = chunks[c].field(3, cwhat + " meta_data");
      check(m.int_field(1, cwhat + " type") == static_cast<int64_t>(info.type), cwhat,
            ": chunk type differs from the schema's ", physical_name(info.type));
      const auto& path_in_schema = m.list_field(3, cwhat + " path_in_schema");
      std::vector<std::string> p;
      for (const auto& s : path_in_schema) p.push_back(s.s);
      check(p == info.path, cwhat, ": path_in_schema does not match the schema");
      Chunk chunk;
      chunk.codec_id = static_cast<int>(m.int_field(4, cwhat + " codec"));
      chunk.values = m.int_field(5, cwhat + " num_values");
      chunk.size = m.int_field(7, cwhat + " total_compressed_size");
      const int64_t data = m.int_field(9, cwhat + " data_page_offset");
      const int64_t dict = m.int_field_or(11, 0);
      chunk.offset = dict > 0 ? std::min(dict, data) : data;
      chunk.rows = group_rows;
      check(chunk.values >= 0 && chunk.size >= 0 && chunk.offset >= 4 && chunk.offset + chunk.size <= f.file_size_ - 8 - footer,
            cwhat, ": chunk at offset ", chunk.offset, " of ", chunk.size, " bytes lies outside the data area");
      out.push_back(chunk);
    }
    f.chunks_.push_back(std::move(out));
  }
  check(rows == f.rows_, what, ": row groups hold ", rows, " rows, num_rows says ", f.rows_);
  return f;
}

size_t File::index(const std::string& name) const {
  for (size_t i = 0; i < columns_.size(); ++i) {
    const auto& c = columns_[i];
    if ((c.path.size() == 1 || c.list) && c.name == name) return i;
  }
  for (size_t i = 0; i < columns_.size(); ++i)
    if (columns_[i].dotted() == name) return i;
  std::string known;
  for (const auto& c : columns_) known += (known.empty() ? "" : ", ") + (c.path.size() == 1 || c.list ? c.name : c.dotted());
  fail(path_, ": no column '", name, "' (columns: ", known, ")");
}

bool File::contains(const std::string& name) const {
  for (const auto& c : columns_)
    if (((c.path.size() == 1 || c.list) && c.name == name) || c.dotted() == name) return true;
  return false;
}

const ColumnInfo& File::column(const std::string& name) const { return columns_[index(name)]; }

Column File::read(const std::string& name) const {
  const size_t leaf = index(name);
  Column col;
  col.info = columns_[leaf];
  const ColumnInfo& info = col.info;
  const std::string what = path_ + ": column '" + info.dotted() + "'";
  Values out{&col.ints, &col.reals, &col.bytes};
  std::vector<int32_t> defs, reps;
  for (size_t g = 0; g < chunks_.size(); ++g) {
    const Chunk& chunk = chunks_[g][leaf];
    const std::string gwhat = what + " row group " + std::to_string(g);
    const std::string bytes = read_range(path_, chunk.offset, chunk.size);
    const auto* p = reinterpret_cast<const uint8_t*>(bytes.data());
    const uint8_t* end = p + bytes.size();
    Column dictionary;
    bool have_dictionary = false;
    int64_t values = 0;
    while (values < chunk.values) {
      check(p < end, gwhat, ": pages hold ", values, " of the chunk's ", chunk.values, " values");
      size_t used = 0;
      const thrift::Value header = thrift::read_struct(p, static_cast<size_t>(end - p), used, gwhat + " page header");
      p += used;
      const int type = static_cast<int>(header.int_field(1, gwhat + " page type"));
      const int64_t raw_size = header.int_field(2, gwhat + " uncompressed_page_size");
      const int64_t size = header.int_field(3, gwhat + " compressed_page_size");
      check(size >= 0 && size <= end - p && raw_size >= 0 && raw_size < kMaxPageBytes, gwhat, ": page of ", size,
            " bytes (", raw_size, " uncompressed) does not fit the chunk");
      const uint8_t* page = p;
      p += size;
      if (type == kPageIndex) continue;
      if (type == kPageDictionary) {
        const thrift::Value& h = header.field(7, gwhat + " dictionary_page_header");
        const int64_t n = h.int_field(1, gwhat + " dictionary num_values");
        const int enc = static_cast<int>(h.int_field(2, gwhat + " dictionary encoding"));
        check(enc == kPlain || enc == kPlainDictionary, gwhat, ": dictionary page encoding ", enc, " is not PLAIN");
        const auto raw = encoding::decompress(chunk.codec_id, page, static_cast<size_t>(size), static_cast<size_t>(raw_size),
                                              gwhat + " dictionary page");
        check(n >= 0 && static_cast<uint64_t>(n) <= raw.size() * 8 + 1, gwhat, ": dictionary of ", n, " values in ",
              raw.size(), " bytes");
        dictionary = Column();
        decode_plain(info, raw.data(), raw.data() + raw.size(), static_cast<size_t>(n),
                     {&dictionary.ints, &dictionary.reals, &dictionary.bytes}, gwhat + " dictionary page");
        have_dictionary = true;
        continue;
      }
      check(type == kPageData || type == kPageDataV2, gwhat, ": unknown page type ", type);
      const bool v2 = type == kPageDataV2;
      const thrift::Value& h = header.field(v2 ? 8 : 5, gwhat + (v2 ? " data_page_header_v2" : " data_page_header"));
      const int64_t n = h.int_field(1, gwhat + " page num_values");
      check(n >= 0 && n <= chunk.values - values, gwhat, ": page of ", n, " values past the chunk's ", chunk.values);
      const int enc = static_cast<int>(h.int_field(v2 ? 4 : 2, gwhat + " page encoding"));
      std::vector<uint8_t> raw;
      const uint8_t *q, *qend;
      std::vector<int32_t> page_defs, page_reps;
      const std::string pwhat = gwhat + " data page";
      if (v2) {
        const int64_t def_len = h.int_field(5, gwhat + " definition_levels_byte_length");
        const int64_t rep_len = h.int_field(6, gwhat + " repetition_levels_byte_length");
        check(def_len >= 0 && rep_len >= 0 && def_len + rep_len <= size, pwhat, ": level lengths ", rep_len, " + ",
              def_len, " exceed the page's ", size, " bytes");
        if (info.max_rep > 0)
          encoding::decode_hybrid(page, static_cast<size_t>(rep_len), encoding::bit_width(info.max_rep),
                                  static_cast<size_t>(n), page_reps, pwhat + " repetition levels");
        if (info.max_def > 0)
          encoding::decode_hybrid(page + rep_len, static_cast<size_t>(def_len), encoding::bit_width(info.max_def),
                                  static_cast<size_t>(n), page_defs, pwhat + " definition levels");
        const bool compressed = h.int_field_or(7, 1) != 0;
        const uint8_t* body = page + rep_len + def_len;
        const size_t body_size = static_cast<size_t>(size - rep_len - def_len);
        check(raw_size >= rep_len + def_len, pwhat, ": uncompressed size ", raw_size, " is smaller than its levels");
        raw = compressed ? encoding::decompress(chunk.codec_id, body, body_size,
                                                static_cast<size_t>(raw_size - rep_len - def_len), pwhat)
                         : std::vector<uint8_t>(body, body + body_size);
        q = raw.data();
        qend = q + raw.size();
      } else {
        raw = encoding::decompress(chunk.codec_id, page, static_cast<size_t>(size), static_cast<size_t>(raw_size), pwhat);
        q = raw.data();
        qend = q + raw.size();
        auto levels = [&](int max, std::vector<int32_t>& target, const char* kind) {
          check(qend - q >= 4, pwhat, ": ", kind, " levels lack their length");
          const uint32_t len = le32(q);
          check(len <= static_cast<uint64_t>(qend - q - 4), pwhat, ": ", kind, " levels of ", len, " bytes run past the page end");
          encoding::decode_hybrid(q + 4, len, encoding::bit_width(static_cast<uint64_t>(max)), static_cast<size_t>(n), target,
                                  pwhat + " " + kind + " levels");
          q += 4 + len;
        };
        if (info.max_rep > 0) {
          check(h.int_field_or(4, kRle) == kRle, pwhat, ": repetition level encoding ", h.int_field_or(4, kRle), " is not RLE");
          levels(info.max_rep, page_reps, "repetition");
        }
        if (info.max_def > 0) {
          check(h.int_field_or(3, kRle) == kRle, pwhat, ": definition level encoding ", h.int_field_or(3, kRle), " is not RLE");
          levels(info.max_def, page_defs, "definition");
        }
      }
      if (info.max_def == 0) page_defs.assign(static_cast<size_t>(n), 0);
      if (info.max_rep == 0) page_reps.assign(static_cast<size_t>(n), 0);
      for (int32_t d : page_defs) check(d >= 0 && d <= info.max_def, pwhat, ": definition level ", d, " above ", info.max_def);
      const size_t present = static_cast<size_t>(std::count(page_defs.begin(), page_defs.end(), info.max_def));
      decode_values(info, enc, q, qend, present, have_dictionary ? &dictionary : nullptr, out, pwhat);
      defs.insert(defs.end(), page_defs.begin(), page_defs.end());
      reps.insert(reps.end(), page_reps.begin(), page_reps.end());
      values += n;
    }
  }

  // Rows from the levels: a row starts at repetition level 0.
  for (size_t i = 0; i < defs.size(); ++i) {
    if (reps[i] == 0) {
      col.present.push_back(defs[i] >= (info.list ? info.row_def : info.max_def));
      if (info.list) col.offsets.push_back(0);
    }
    check(!col.present.empty(), what, ": the first value continues a list (repetition level ", reps[i], ")");
    if (info.list && info.max_rep == 1) {
      if (defs[i] >= info.element_def) {
        if (defs[i] == info.max_def) ++col.offsets.back();
        else ++col.null_elements;
      }
    } else if (info.list) {  // a list of lists: an outer element starts at repetition <= 1
      if (defs[i] >= info.element_def) {
        if (reps[i] <= 1) {
          ++col.offsets.back();
          col.inner_offsets.push_back(0);
        }
        if (defs[i] == info.max_def) ++col.inner_offsets.back();
        else ++col.null_elements;  // a null or empty inner list, or a null element
      }
    }
  }
  col.rows = static_cast<int64_t>(col.present.size());
  check(col.rows == rows_, what, ": holds ", col.rows, " rows, the file ", rows_);
  if (info.list) {  // counts per row -> offsets
    std::vector<int64_t> offsets{0};
    for (int64_t count : col.offsets) offsets.push_back(offsets.back() + count);
    col.offsets = std::move(offsets);
  }
  if (info.list && info.max_rep == 2) {
    std::vector<int64_t> offsets{0};
    for (int64_t count : col.inner_offsets) offsets.push_back(offsets.back() + count);
    col.inner_offsets = std::move(offsets);
  }
  return col;
}

namespace {
void no_nulls(const Column& c, const std::string& file) {
  for (size_t r = 0; r < c.present.size(); ++r)
    check(c.present[r], file, ": column '", c.info.dotted(), "' is null at row ", r);
  check(c.null_elements == 0, file, ": column '", c.info.dotted(), "' has ", c.null_elements, " null list elements");
}
}  // namespace

std::vector<int64_t> File::int64s(const std::string& name) const {
  Column c = read(name);
  check(!c.info.list && (c.info.type == Physical::kInt64 || c.info.type == Physical::kInt32 || c.info.type == Physical::kBoolean),
        path_, ": column '", name, "' is ", c.info.list ? "a list of " : "", physical_name(c.info.type), ", not an integer");
  no_nulls(c, path_);
  return c.ints;
}

std::vector<double> File::doubles(const std::string& name) const {
  Column c = read(name);
  check(!c.info.list && c.info.type != Physical::kByteArray && c.info.type != Physical::kFixedLenByteArray &&
            c.info.type != Physical::kInt96,
        path_, ": column '", name, "' is ", c.info.list ? "a list of " : "", physical_name(c.info.type), ", not a number");
  no_nulls(c, path_);
  if (!c.reals.empty() || c.ints.empty()) return c.reals;
  return std::vector<double>(c.ints.begin(), c.ints.end());
}

std::vector<std::string> File::strings(const std::string& name) const {
  Column c = read(name);
  check(!c.info.list && (c.info.type == Physical::kByteArray || c.info.type == Physical::kFixedLenByteArray), path_,
        ": column '", name, "' is ", c.info.list ? "a list of " : "", physical_name(c.info.type), ", not bytes");
  no_nulls(c, path_);
  return c.bytes;
}

int64_t File::float_matrix(const std::string& name, std::vector<float>& values) const {
  Column c = read(name);
  check(c.info.list && (c.info.type == Physical::kFloat || c.info.type == Physical::kDouble), path_, ": column '",
        name, "' is ", c.info.list ? "a list of " : "", physical_name(c.info.type), ", not a list of floats");
  check(c.info.max_rep == 1, path_, ": column '", name, "' is a list of lists, not a list of floats");
  no_nulls(c, path_);
  const int64_t width = c.rows > 0 ? c.offsets[1] - c.offsets[0] : 0;
  for (int64_t r = 0; r < c.rows; ++r)
    check(c.offsets[static_cast<size_t>(r) + 1] - c.offsets[static_cast<size_t>(r)] == width, path_, ": column '",
          name, "' row ", r, " has ", c.offsets[static_cast<size_t>(r) + 1] - c.offsets[static_cast<size_t>(r)],
          " elements, row 0 has ", width, " (fixed-size vectors expected)");
  values.assign(c.reals.begin(), c.reals.end());
  return width;
}

std::pair<int64_t, int64_t> File::float_tensor3(const std::string& name, std::vector<float>& values) const {
  Column c = read(name);
  check(c.info.list && c.info.max_rep == 2 && (c.info.type == Physical::kFloat || c.info.type == Physical::kDouble),
        path_, ": column '", name, "' is ", c.info.list ? (c.info.max_rep == 2 ? "a list of lists of " : "a list of ") : "",
        physical_name(c.info.type), ", not a list of lists of floats");
  no_nulls(c, path_);
  const auto count = [](const std::vector<int64_t>& offsets, size_t i) { return offsets[i + 1] - offsets[i]; };
  const int64_t outer = c.rows > 0 ? count(c.offsets, 0) : 0;
  const int64_t inner = outer > 0 ? count(c.inner_offsets, 0) : 0;
  for (int64_t r = 0; r < c.rows; ++r) {
    const size_t ri = static_cast<size_t>(r);
    check(count(c.offsets, ri) == outer, path_, ": column '", name, "' row ", r, " has ", count(c.offsets, ri),
          " lists, row 0 has ", outer, " (one shape per row expected)");
    for (int64_t j = c.offsets[ri]; j < c.offsets[ri + 1]; ++j)
      check(count(c.inner_offsets, static_cast<size_t>(j)) == inner, path_, ": column '", name, "' row ", r, " list ",
            j - c.offsets[ri], " has ", count(c.inner_offsets, static_cast<size_t>(j)), " elements, row 0's have ",
            inner, " (one shape per row expected)");
  }
  values.assign(c.reals.begin(), c.reals.end());
  return {outer, inner};
}

}  // namespace egowam::io::parquet
