// Parquet writing (io/parquet.h): flat columns, fixed-size lists and structs of flat members,
// required or nullable; per column chunk an optional dictionary page and one v1 data page (PLAIN
// values or RLE_DICTIONARY indices), RLE levels.
#include <algorithm>
#include <cstring>
#include <unordered_map>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/parquet.h"
#include "encoding.h"
#include "thrift.h"

namespace egowam::io::parquet {
namespace {

constexpr int kRequired = 0, kOptional = 1, kRepeated = 2;
constexpr int kDataPage = 0, kDictionaryPage = 2;             // PageType
constexpr int kPlain = 0, kRle = 3, kRleDictionary = 8;       // Encoding
constexpr int kTypeI32 = 5, kTypeBinary = 8, kTypeStruct = 12;  // thrift compact list element types

void put_le32(uint32_t v, std::string& out) {
  for (int b = 0; b < 4; ++b) out.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
}

// PLAIN bytes of entry `e`'s values at `index` (list entries: element indices).
std::string plain(const Table::Entry& e, const std::vector<size_t>& index) {
  std::string out;
  switch (e.type) {
    case Physical::kBoolean: {
      out.assign((index.size() + 7) / 8, '\0');
      for (size_t j = 0; j < index.size(); ++j)
        if (e.ints[index[j]]) out[j >> 3] = static_cast<char>(out[j >> 3] | (1 << (j & 7)));
      return out;
    }
    case Physical::kInt32:
      for (size_t i : index) put_le32(static_cast<uint32_t>(static_cast<int32_t>(e.ints[i])), out);
      return out;
    case Physical::kInt64:
      out.resize(8 * index.size());
      for (size_t j = 0; j < index.size(); ++j) std::memcpy(&out[8 * j], &e.ints[index[j]], 8);
      return out;
    case Physical::kFloat:
      for (size_t i : index) {
        const float f = static_cast<float>(e.reals[i]);
        uint32_t bits;
        std::memcpy(&bits, &f, 4);
        put_le32(bits, out);
      }
      return out;
    case Physical::kDouble:
      out.resize(8 * index.size());
      for (size_t j = 0; j < index.size(); ++j) std::memcpy(&out[8 * j], &e.reals[index[j]], 8);
      return out;
    case Physical::kByteArray:
      for (size_t i : index) {
        put_le32(static_cast<uint32_t>(e.bytes[i].size()), out);
        out += e.bytes[i];
      }
      return out;
    default:
      fail("parquet: writing ", physical_name(e.type), " is not supported");
  }
}

// A chunk's dictionary: the first occurrence of each distinct value, and every value's id.
// Empty when the values do not repeat enough (or the type is not dictionary-encoded).
struct Dictionary {
  std::vector<size_t> values;  // indices into the entry of the distinct values, in id order
  std::vector<int32_t> ids;    // per written value
};

Dictionary dictionary_of(const Table::Entry& e, const std::vector<size_t>& index) {
  Dictionary d;
  constexpr size_t kMaxBytes = 256;  // longer byte arrays (images) are not worth hashing
  const bool ints = e.type == Physical::kInt32 || e.type == Physical::kInt64;
  if (index.size() < 2 || !(ints || e.type == Physical::kByteArray)) return d;
  const size_t limit = index.size() / 2;
  std::unordered_map<int64_t, int32_t> int_ids;
  std::unordered_map<std::string, int32_t> byte_ids;
  d.ids.reserve(index.size());
  for (size_t i : index) {
    int32_t id = static_cast<int32_t>(d.values.size());
    bool added;
    if (ints) {
      auto [it, inserted] = int_ids.emplace(e.ints[i], id);
      added = inserted;
      id = it->second;
    } else {
      if (e.bytes[i].size() > kMaxBytes) return {};
      auto [it, inserted] = byte_ids.emplace(e.bytes[i], id);
      added = inserted;
      id = it->second;
    }
    if (added) {
      d.values.push_back(i);
      if (d.values.size() > limit) return {};
    }
    d.ids.push_back(id);
  }
  return d;
}

void schema_leaf(thrift::Writer& w, Physical type, int repetition, const std::string& name, bool utf8) {
  w.begin_struct();
  w.field_i32(1, static_cast<int32_t>(type));
  w.field_i32(3, repetition);
  w.field_binary(4, name);
  if (utf8) {
    w.field_i32(6, 0);  // ConvertedType UTF8
    w.field_struct(10);  // LogicalType: STRING
    w.field_struct(1);
    w.end_struct();
    w.end_struct();
  }
  w.end_struct();
}

void schema_group(thrift::Writer& w, int repetition, const std::string& name, int children, bool list) {
  w.begin_struct();
  w.field_i32(3, repetition);
  w.field_binary(4, name);
  w.field_i32(5, children);
  if (list) {
    w.field_i32(6, 3);  // ConvertedType LIST
    w.field_struct(10);  // LogicalType: LIST
    w.field_struct(3);
    w.end_struct();
    w.end_struct();
  }
  w.end_struct();
}

struct ChunkMeta {
  Physical type;
  std::vector<std::string> path;
  bool dictionary = false;
  int64_t values = 0, offset = 0, data_offset = 0, raw_size = 0, size = 0;
};

// One page (header + compressed body) of a column chunk.
std::string page(int type, const std::string& raw, const std::string& body, int64_t values, int encoding) {
  thrift::Writer h;
  h.begin_struct();
  h.field_i32(1, type);
  h.field_i32(2, static_cast<int32_t>(raw.size()));
  h.field_i32(3, static_cast<int32_t>(body.size()));
  h.field_struct(type == kDictionaryPage ? 7 : 5);
  h.field_i32(1, static_cast<int32_t>(values));
  h.field_i32(2, encoding);
  if (type == kDataPage) {
    h.field_i32(3, kRle);  // definition levels
    h.field_i32(4, kRle);  // repetition levels
  }
  h.end_struct();
  h.end_struct();
  return h.bytes() + body;
}

Table::Entry entry(std::string name, Physical type, bool utf8, int64_t width, std::vector<int64_t> ints,
                   std::vector<double> reals, std::vector<std::string> bytes) {
  Table::Entry e;
  e.name = std::move(name);
  e.type = type;
  e.utf8 = utf8;
  e.width = width;
  e.ints = std::move(ints);
  e.reals = std::move(reals);
  e.bytes = std::move(bytes);
  return e;
}

}  // namespace

void Table::add(Entry e, size_t count) {
  check(!e.name.empty(), "parquet table: a column needs a name");
  const std::string top = e.parent.empty() ? e.name : e.parent;
  for (const auto& other : entries_) {
    check(other.dotted() != e.dotted(), "parquet table: column '", e.dotted(), "' added twice");
    // A struct's members are added one after another.
    const bool same_struct = !e.parent.empty() && other.parent == e.parent && entries_.back().parent == e.parent;
    check((other.parent.empty() ? other.name : other.parent) != top || same_struct, "parquet table: field '", top,
          "' added twice");
  }
  const size_t expected = static_cast<size_t>(rows_) * static_cast<size_t>(e.width > 0 ? e.width : 1);
  check(count == expected, "parquet table: column '", e.dotted(), "' has ", count, " values, expected ", expected,
        e.width > 0 ? " (rows x width)" : " (one per row)");
  entries_.push_back(std::move(e));
}
void Table::add_int64(const std::string& name, std::vector<int64_t> values) {
  const size_t n = values.size();
  add(entry(name, Physical::kInt64, false, 0, std::move(values), {}, {}), n);
}
void Table::add_int32(const std::string& name, std::vector<int32_t> values) {
  const size_t n = values.size();
  add(entry(name, Physical::kInt32, false, 0, std::vector<int64_t>(values.begin(), values.end()), {}, {}), n);
}
void Table::add_bool(const std::string& name, std::vector<uint8_t> values) {
  const size_t n = values.size();
  std::vector<int64_t> v;
  for (uint8_t b : values) v.push_back(b != 0);
  add(entry(name, Physical::kBoolean, false, 0, std::move(v), {}, {}), n);
}
void Table::add_float(const std::string& name, std::vector<float> values) {
  const size_t n = values.size();
  add(entry(name, Physical::kFloat, false, 0, {}, std::vector<double>(values.begin(), values.end()), {}), n);
}
void Table::add_double(const std::string& name, std::vector<double> values) {
  const size_t n = values.size();
  add(entry(name, Physical::kDouble, false, 0, {}, std::move(values), {}), n);
}
void Table::add_string(const std::string& name, std::vector<std::string> values) {
  const size_t n = values.size();
  add(entry(name, Physical::kByteArray, true, 0, {}, {}, std::move(values)), n);
}
void Table::add_binary(const std::string& name, std::vector<std::string> values) {
  const size_t n = values.size();
  add(entry(name, Physical::kByteArray, false, 0, {}, {}, std::move(values)), n);
}
void Table::add_float_list(const std::string& name, std::vector<float> values, int64_t width) {
  add_list(name, Physical::kFloat, false, width, {}, std::vector<double>(values.begin(), values.end()), {});
}
void Table::add_double_list(const std::string& name, std::vector<double> values, int64_t width) {
  add_list(name, Physical::kDouble, false, width, {}, std::move(values), {});
}
void Table::add_int64_list(const std::string& name, std::vector<int64_t> values, int64_t width) {
  add_list(name, Physical::kInt64, false, width, std::move(values), {}, {});
}
void Table::add_string_list(const std::string& name, std::vector<std::string> values, int64_t width) {
  add_list(name, Physical::kByteArray, true, width, {}, {}, std::move(values));
}
void Table::add_image(const std::string& name, std::vector<std::string> encoded) {
  const size_t n = encoded.size();
  Entry bytes = entry("bytes", Physical::kByteArray, false, 0, {}, {}, std::move(encoded));
  bytes.parent = name;
  add(std::move(bytes), n);
  Entry path = entry("path", Physical::kByteArray, true, 0, {}, {}, std::vector<std::string>(static_cast<size_t>(rows_)));
  path.parent = name;
  path.present.assign(static_cast<size_t>(rows_), 0);
  add(std::move(path), static_cast<size_t>(rows_));
}
void Table::set_nulls(const std::string& column, std::vector<uint8_t> present) {
  auto it = std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.dotted() == column; });
  check(it != entries_.end(), "parquet table: no column '", column, "' to make nullable");
  check(static_cast<int64_t>(present.size()) == rows_, "parquet table: column '", column, "' has ", present.size(),
        " null flags, expected ", rows_, " (one per row)");
  it->present = std::move(present);
}
void Table::add_list(const std::string& name, Physical type, bool utf8, int64_t width, std::vector<int64_t> ints,
                     std::vector<double> reals, std::vector<std::string> bytes) {
  check(width > 0, "parquet table: list column '", name, "' needs a positive width, got ", width);
  const size_t n = ints.size() + reals.size() + bytes.size();
  add(entry(name, type, utf8, width, std::move(ints), std::move(reals), std::move(bytes)), n);
}

void write(const std::string& path, const Table& table, const WriteOptions& options) {
  check(options.row_group_rows > 0, path, ": row_group_rows must be positive, got ", options.row_group_rows);
  std::string file = "PAR1";
  std::vector<std::vector<ChunkMeta>> groups;
  std::vector<int64_t> group_rows;
  for (int64_t first = 0; first < table.rows(); first += options.row_group_rows) {
    const int64_t rows = std::min(options.row_group_rows, table.rows() - first);
    std::vector<ChunkMeta> chunks;
    for (const auto& e : table.entries()) {
      // Levels and the indices of the values to write. A list's elements: repetition 0 at each
      // row's first, 1 after; definition max_def where present, 0 for a null row (and its list).
      const bool list = e.width > 0, optional = !e.present.empty();
      const int max_def = (optional ? 1 : 0) + (list ? 1 : 0);
      const size_t width = static_cast<size_t>(list ? e.width : 1);
      std::vector<int32_t> reps, defs;
      std::vector<size_t> index;
      for (int64_t r = first; r < first + rows; ++r) {
        const size_t row = static_cast<size_t>(r);
        const bool present = !optional || e.present[row] != 0;
        if (!present) {
          if (list) reps.push_back(0);
          defs.push_back(0);
          continue;
        }
        for (size_t k = 0; k < width; ++k) {
          if (list) reps.push_back(k == 0 ? 0 : 1);
          if (max_def > 0) defs.push_back(max_def);
          index.push_back(row * width + k);
        }
      }
      const int64_t levels = list ? static_cast<int64_t>(reps.size()) : rows;
      std::string raw;
      auto append_levels = [&raw](const std::vector<int32_t>& l, int max_level) {  // length-prefixed RLE
        std::string encoded;
        encoding::encode_hybrid(l, encoding::bit_width(static_cast<uint64_t>(max_level)), encoded);
        put_le32(static_cast<uint32_t>(encoded.size()), raw);
        raw += encoded;
      };
      if (list) append_levels(reps, 1);
      if (max_def > 0) append_levels(defs, max_def);
      const Dictionary dict = options.dictionary ? dictionary_of(e, index) : Dictionary{};
      ChunkMeta m;
      m.type = e.type;
      m.path = list ? std::vector<std::string>{e.name, "list", "element"} : std::vector<std::string>{e.name};
      if (!e.parent.empty()) m.path.insert(m.path.begin(), e.parent);
      m.values = levels;
      m.offset = static_cast<int64_t>(file.size());
      m.dictionary = !dict.values.empty();
      std::string chunk;
      auto add_page = [&](int type, const std::string& page_raw, int64_t values, int encoding) {
        const std::string body = encoding::compress(options.codec, page_raw);
        check(page_raw.size() < (size_t{1} << 31) && body.size() < (size_t{1} << 31), path, ": column '", e.dotted(),
              "' needs a page over 2 GiB; write smaller row groups");
        const std::string p = page(type, page_raw, body, values, encoding);
        m.raw_size += static_cast<int64_t>(p.size() - body.size() + page_raw.size());
        chunk += p;
      };
      if (m.dictionary) {
        add_page(kDictionaryPage, plain(e, dict.values), static_cast<int64_t>(dict.values.size()), kPlain);
        m.data_offset = m.offset + static_cast<int64_t>(chunk.size());
        const int bits = std::max(1, encoding::bit_width(dict.values.size() - 1));
        raw.push_back(static_cast<char>(bits));
        encoding::encode_hybrid(dict.ids, bits, raw);
        add_page(kDataPage, raw, levels, kRleDictionary);
      } else {
        m.data_offset = m.offset;
        add_page(kDataPage, raw + plain(e, index), levels, kPlain);
      }
      m.size = static_cast<int64_t>(chunk.size());
      file += chunk;
      chunks.push_back(std::move(m));
    }
    groups.push_back(std::move(chunks));
    group_rows.push_back(rows);
  }

  thrift::Writer w;
  w.begin_struct();
  w.field_i32(1, 1);  // version
  // Schema elements: the root, then each top-level field (a struct's members follow its group).
  const auto& entries = table.entries();
  size_t elements = 1, fields = 0;
  for (size_t i = 0; i < entries.size(); ++i) {
    const bool struct_start = !entries[i].parent.empty() && (i == 0 || entries[i - 1].parent != entries[i].parent);
    elements += (entries[i].width > 0 ? 3 : 1) + (struct_start ? 1 : 0);
    fields += entries[i].parent.empty() || struct_start;
  }
  w.field_list(2, kTypeStruct, elements);
  schema_group(w, kRequired, "schema", static_cast<int>(fields), false);
  for (size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    if (!e.parent.empty() && (i == 0 || entries[i - 1].parent != e.parent)) {
      size_t members = 0;
      while (i + members < entries.size() && entries[i + members].parent == e.parent) ++members;
      schema_group(w, kRequired, e.parent, static_cast<int>(members), false);
    }
    const int repetition = e.present.empty() ? kRequired : kOptional;
    if (e.width > 0) {
      schema_group(w, repetition, e.name, 1, true);
      schema_group(w, kRepeated, "list", 1, false);
      schema_leaf(w, e.type, kRequired, "element", e.utf8);
    } else {
      schema_leaf(w, e.type, repetition, e.name, e.utf8);
    }
  }
  w.field_i64(3, table.rows());
  w.field_list(4, kTypeStruct, groups.size());
  for (size_t g = 0; g < groups.size(); ++g) {
    w.begin_struct();
    w.field_list(1, kTypeStruct, groups[g].size());
    int64_t raw_total = 0;
    for (const auto& m : groups[g]) {
      raw_total += m.raw_size;
      w.begin_struct();
      w.field_i64(2, m.offset);
      w.field_struct(3);
      w.field_i32(1, static_cast<int32_t>(m.type));
      w.field_list(2, kTypeI32, m.dictionary ? 3 : 2);
      w.i32(kPlain);
      w.i32(kRle);
      if (m.dictionary) w.i32(kRleDictionary);
      w.field_list(3, kTypeBinary, m.path.size());
      for (const auto& p : m.path) w.binary(p);
      w.field_i32(4, static_cast<int32_t>(options.codec));
      w.field_i64(5, m.values);
      w.field_i64(6, m.raw_size);
      w.field_i64(7, m.size);
      w.field_i64(9, m.data_offset);
      if (m.dictionary) w.field_i64(11, m.offset);
      w.end_struct();
      w.end_struct();
    }
    w.field_i64(2, raw_total);
    w.field_i64(3, group_rows[g]);
    w.end_struct();
  }
  if (!table.metadata().empty()) {
    w.field_list(5, kTypeStruct, table.metadata().size());
    for (const auto& [key, value] : table.metadata()) {
      w.begin_struct();
      w.field_binary(1, key);
      w.field_binary(2, value);
      w.end_struct();
    }
  }
  w.field_binary(6, options.created_by);
  w.end_struct();
  file += w.bytes();
  put_le32(static_cast<uint32_t>(w.bytes().size()), file);
  file += "PAR1";
  fs::write_text_atomic(path, file);
}

}  // namespace egowam::io::parquet
