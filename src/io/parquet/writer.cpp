// Parquet writing (io/parquet.h): required flat columns and fixed-size float lists, PLAIN
// values, one v1 data page per column chunk, RLE levels.
#include <algorithm>
#include <cstring>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/parquet.h"
#include "encoding.h"
#include "thrift.h"

namespace egowam::io::parquet {
namespace {

constexpr int kRequired = 0, kRepeated = 2;
constexpr int kTypeI32 = 5, kTypeBinary = 8, kTypeStruct = 12;  // thrift compact list element types

void put_le32(uint32_t v, std::string& out) {
  for (int b = 0; b < 4; ++b) out.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
}

// PLAIN bytes of entry `e`'s values [from, to) (list entries: element indices).
std::string plain(const Table::Entry& e, size_t from, size_t to) {
  std::string out;
  switch (e.type) {
    case Physical::kBoolean: {
      out.assign((to - from + 7) / 8, '\0');
      for (size_t i = from; i < to; ++i)
        if (e.ints[i]) out[(i - from) >> 3] = static_cast<char>(out[(i - from) >> 3] | (1 << ((i - from) & 7)));
      return out;
    }
    case Physical::kInt32:
      for (size_t i = from; i < to; ++i) put_le32(static_cast<uint32_t>(static_cast<int32_t>(e.ints[i])), out);
      return out;
    case Physical::kInt64:
      out.resize(8 * (to - from));
      std::memcpy(out.data(), e.ints.data() + from, out.size());
      return out;
    case Physical::kFloat:
      for (size_t i = from; i < to; ++i) {
        const float f = static_cast<float>(e.reals[i]);
        uint32_t bits;
        std::memcpy(&bits, &f, 4);
        put_le32(bits, out);
      }
      return out;
    case Physical::kDouble:
      out.resize(8 * (to - from));
      std::memcpy(out.data(), e.reals.data() + from, out.size());
      return out;
    case Physical::kByteArray:
      for (size_t i = from; i < to; ++i) {
        put_le32(static_cast<uint32_t>(e.bytes[i].size()), out);
        out += e.bytes[i];
      }
      return out;
    default:
      fail("parquet: writing ", physical_name(e.type), " is not supported");
  }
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
  int64_t values = 0, offset = 0, raw_size = 0, size = 0;
};

}  // namespace

void Table::add(Entry e, size_t count) {
  check(!e.name.empty(), "parquet table: a column needs a name");
  for (const auto& other : entries_) check(other.name != e.name, "parquet table: column '", e.name, "' added twice");
  const size_t expected = static_cast<size_t>(rows_) * static_cast<size_t>(e.width > 0 ? e.width : 1);
  check(count == expected, "parquet table: column '", e.name, "' has ", count, " values, expected ", expected,
        e.width > 0 ? " (rows x width)" : " (one per row)");
  entries_.push_back(std::move(e));
}
void Table::add_int64(const std::string& name, std::vector<int64_t> values) {
  const size_t n = values.size();
  add({name, Physical::kInt64, false, 0, std::move(values), {}, {}}, n);
}
void Table::add_int32(const std::string& name, std::vector<int32_t> values) {
  const size_t n = values.size();
  add({name, Physical::kInt32, false, 0, std::vector<int64_t>(values.begin(), values.end()), {}, {}}, n);
}
void Table::add_bool(const std::string& name, std::vector<uint8_t> values) {
  const size_t n = values.size();
  std::vector<int64_t> v;
  for (uint8_t b : values) v.push_back(b != 0);
  add({name, Physical::kBoolean, false, 0, std::move(v), {}, {}}, n);
}
void Table::add_float(const std::string& name, std::vector<float> values) {
  const size_t n = values.size();
  add({name, Physical::kFloat, false, 0, {}, std::vector<double>(values.begin(), values.end()), {}}, n);
}
void Table::add_double(const std::string& name, std::vector<double> values) {
  const size_t n = values.size();
  add({name, Physical::kDouble, false, 0, {}, std::move(values), {}}, n);
}
void Table::add_string(const std::string& name, std::vector<std::string> values) {
  const size_t n = values.size();
  add({name, Physical::kByteArray, true, 0, {}, {}, std::move(values)}, n);
}
void Table::add_binary(const std::string& name, std::vector<std::string> values) {
  const size_t n = values.size();
  add({name, Physical::kByteArray, false, 0, {}, {}, std::move(values)}, n);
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
void Table::add_list(const std::string& name, Physical type, bool utf8, int64_t width, std::vector<int64_t> ints,
                     std::vector<double> reals, std::vector<std::string> bytes) {
  check(width > 0, "parquet table: list column '", name, "' needs a positive width, got ", width);
  const size_t n = ints.size() + reals.size() + bytes.size();
  add({name, type, utf8, width, std::move(ints), std::move(reals), std::move(bytes)}, n);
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
      const size_t width = static_cast<size_t>(e.width > 0 ? e.width : 1);
      const size_t from = static_cast<size_t>(first) * width, to = from + static_cast<size_t>(rows) * width;
      std::string page;
      if (e.width > 0) {  // levels: repetition 0 at each row's first element, definition 1 everywhere
        std::vector<int32_t> reps(to - from, 1), defs(to - from, 1);
        for (size_t i = 0; i < reps.size(); i += width) reps[i] = 0;
        std::string r, d;
        encoding::encode_hybrid(reps, 1, r);
        encoding::encode_hybrid(defs, 1, d);
        put_le32(static_cast<uint32_t>(r.size()), page);
        page += r;
        put_le32(static_cast<uint32_t>(d.size()), page);
        page += d;
      }
      page += plain(e, from, to);
      const std::string body = encoding::compress(options.codec, page);
      check(page.size() < (size_t{1} << 31) && body.size() < (size_t{1} << 31), path, ": column '", e.name,
            "' needs a page over 2 GiB; write smaller row groups");
      thrift::Writer h;
      h.begin_struct();
      h.field_i32(1, 0);  // DATA_PAGE
      h.field_i32(2, static_cast<int32_t>(page.size()));
      h.field_i32(3, static_cast<int32_t>(body.size()));
      h.field_struct(5);
      h.field_i32(1, static_cast<int32_t>(to - from));
      h.field_i32(2, 0);  // PLAIN
      h.field_i32(3, 3);  // RLE
      h.field_i32(4, 3);  // RLE
      h.end_struct();
      h.end_struct();
      ChunkMeta m;
      m.type = e.type;
      m.path = e.width > 0 ? std::vector<std::string>{e.name, "list", "element"} : std::vector<std::string>{e.name};
      m.values = static_cast<int64_t>(to - from);
      m.offset = static_cast<int64_t>(file.size());
      m.raw_size = static_cast<int64_t>(h.bytes().size() + page.size());
      m.size = static_cast<int64_t>(h.bytes().size() + body.size());
      file += h.bytes();
      file += body;
      chunks.push_back(std::move(m));
    }
    groups.push_back(std::move(chunks));
    group_rows.push_back(rows);
  }

  thrift::Writer w;
  w.begin_struct();
  w.field_i32(1, 1);  // version
  size_t leaves = 1;
  for (const auto& e : table.entries()) leaves += e.width > 0 ? 3 : 1;
  w.field_list(2, kTypeStruct, leaves);
  schema_group(w, kRequired, "schema", static_cast<int>(table.entries().size()), false);
  for (const auto& e : table.entries()) {
    if (e.width > 0) {
      schema_group(w, kRequired, e.name, 1, true);
      schema_group(w, kRepeated, "list", 1, false);
      schema_leaf(w, e.type, kRequired, "element", e.utf8);
    } else {
      schema_leaf(w, e.type, kRequired, e.name, e.utf8);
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
      w.field_list(2, kTypeI32, 2);
      w.i32(0);  // PLAIN
      w.i32(3);  // RLE
      w.field_list(3, kTypeBinary, m.path.size());
      for (const auto& p : m.path) w.binary(p);
      w.field_i32(4, static_cast<int32_t>(options.codec));
      w.field_i64(5, m.values);
      w.field_i64(6, m.raw_size);
      w.field_i64(7, m.size);
      w.field_i64(9, m.offset);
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
