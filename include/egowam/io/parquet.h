#pragma once
// Apache Parquet files: the subset LeRobot datasets use (issue 20), written from the Parquet
// format specification (Debian has no Arrow/Parquet C++ library). Torch-free.
//
// Reading: the footer (Thrift compact protocol), every row group, dictionary pages, data pages
// v1 and v2; encodings PLAIN, PLAIN_DICTIONARY / RLE_DICTIONARY, RLE (levels and booleans),
// DELTA_BINARY_PACKED, DELTA_LENGTH_BYTE_ARRAY, DELTA_BYTE_ARRAY; codecs uncompressed, snappy,
// gzip, zstd; physical types boolean, int32, int64, float, double, byte arrays and fixed-length
// byte arrays; flat columns, members of structs (an image's `bytes`), LISTs (3-level lists, as Arrow
// writes fixed-size vectors such as `observation.state`) and LISTs of LISTs (Hugging Face's Array2D).
// Writing: flat columns, fixed-size lists and structs of flat members (Hugging Face's Image:
// {bytes, path}), each required or nullable; PLAIN values, or a dictionary page and RLE_DICTIONARY
// indices where a chunk's values repeat; data pages v1; uncompressed / snappy / gzip / zstd;
// key-value metadata; row groups of a chosen size.
//
// Every malformed file gives one egowam::Error naming the file (and the column): a bad magic or
// footer, an offset past the file, a page that does not decompress to its stated size, levels
// or values that run out, an unsupported encoding or codec.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace egowam::io::parquet {

enum class Physical { kBoolean = 0, kInt32 = 1, kInt64 = 2, kInt96 = 3, kFloat = 4, kDouble = 5, kByteArray = 6,
                      kFixedLenByteArray = 7 };
enum class Codec { kUncompressed = 0, kSnappy = 1, kGzip = 2, kZstd = 6 };

const char* physical_name(Physical type);

/// A leaf column of the schema.
struct ColumnInfo {
  std::vector<std::string> path;  // from the top-level field down: {"observation.state", "list", "element"}
  std::string name;               // the top-level field's name ("observation.state", "timestamp")
  Physical type = Physical::kInt64;
  int type_length = 0;            // fixed-length byte arrays
  int max_def = 0, max_rep = 0;
  bool list = false;              // the top-level field is a LIST (max_rep 1, or 2: a LIST of LISTs) of this leaf
  int row_def = 0;                // definition level from which a row's value (or list) is not null
  int element_def = 0;            // list columns: definition level from which a list element exists
  int inner_element_def = 0;      // lists of lists: from which an inner list's element exists
  bool utf8 = false;              // byte arrays annotated as strings
  std::string dotted() const;     // path joined with '.'
};

/// One leaf column's values over the whole file.
struct Column {
  ColumnInfo info;
  int64_t rows = 0;
  // Present values in order; which vector is filled depends on the physical type.
  std::vector<int64_t> ints;       // boolean (0/1), int32, int64
  std::vector<double> reals;       // float, double
  std::vector<std::string> bytes;  // byte arrays, fixed-length byte arrays
  std::vector<uint8_t> present;    // per row: 0 where the row's value (or list) is null
  std::vector<int64_t> offsets;    // list columns: rows + 1 offsets into the values (lists of lists:
                                   // into inner_offsets)
  std::vector<int64_t> inner_offsets;  // lists of lists: inner lists + 1 offsets into the values
  int64_t null_elements = 0;       // list columns: null elements inside lists (not in the values;
                                   // lists of lists: also null or empty inner lists)
};

class File {
 public:
  /// Reads and checks the footer; throws naming the file.
  static File open(const std::string& path);

  const std::string& path() const { return path_; }
  int64_t rows() const { return rows_; }
  const std::vector<ColumnInfo>& columns() const { return columns_; }
  /// The footer's key-value metadata (e.g. "huggingface", "ARROW:schema").
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  /// Whether a leaf column answers to `name`: a top-level flat or list field's name, or a
  /// struct member's dotted path ("observation.image.bytes" for {"observation.image", "bytes"}).
  bool contains(const std::string& name) const;
  const ColumnInfo& column(const std::string& name) const;

  /// Every value of a column; throws naming the file and column on any problem.
  Column read(const std::string& name) const;

  // Typed views, each checking the column's type and that it has no nulls.
  std::vector<int64_t> int64s(const std::string& name) const;   // boolean, int32, int64
  std::vector<double> doubles(const std::string& name) const;   // float, double, int32, int64
  std::vector<std::string> strings(const std::string& name) const;  // byte arrays
  /// A list column whose rows all have the same length (fixed-size vectors): row-major
  /// [rows x width] in `values`; returns the width. Empty rows count as width 0 only if all are.
  int64_t float_matrix(const std::string& name, std::vector<float>& values) const;
  /// A list-of-lists column of one shape in every row (Hugging Face's Array2D, as EgoVerse's
  /// `prestacked_float32` chunks are stored): row-major [rows x outer x inner] in `values`;
  /// returns {outer, inner}. Any null, empty or differently sized list is an error naming the row.
  std::pair<int64_t, int64_t> float_tensor3(const std::string& name, std::vector<float>& values) const;

 private:
  struct Chunk {  // one column chunk of one row group
    int64_t offset = 0, size = 0, values = 0, rows = 0;
    Codec codec = Codec::kUncompressed;
    int codec_id = 0;
  };
  std::string path_;
  int64_t rows_ = 0, file_size_ = 0;
  std::vector<ColumnInfo> columns_;
  std::vector<std::vector<Chunk>> chunks_;  // [row group][leaf]
  std::map<std::string, std::string> metadata_;
  size_t index(const std::string& name) const;
};

/// A table to write: columns of equal length, in the order added.
class Table {
 public:
  explicit Table(int64_t rows) : rows_(rows) {}
  int64_t rows() const { return rows_; }
  void add_int64(const std::string& name, std::vector<int64_t> values);
  void add_int32(const std::string& name, std::vector<int32_t> values);
  void add_bool(const std::string& name, std::vector<uint8_t> values);
  void add_float(const std::string& name, std::vector<float> values);
  void add_double(const std::string& name, std::vector<double> values);
  void add_string(const std::string& name, std::vector<std::string> values);  // UTF-8 annotated
  void add_binary(const std::string& name, std::vector<std::string> values);
  /// A fixed-size vector per row (a 3-level LIST of required elements): row-major values.
  void add_float_list(const std::string& name, std::vector<float> values, int64_t width);
  void add_double_list(const std::string& name, std::vector<double> values, int64_t width);
  void add_int64_list(const std::string& name, std::vector<int64_t> values, int64_t width);
  void add_string_list(const std::string& name, std::vector<std::string> values, int64_t width);
  /// An image per row as Hugging Face's `Image` feature stores it: a struct of `bytes` (the
  /// encoded PNG/JPEG file) and `path` (null). Read back as "<name>.bytes".
  void add_image(const std::string& name, std::vector<std::string> encoded);
  /// Makes column `column` (a struct member by its dotted name) nullable: row i is null where
  /// present[i] == 0 (a list column's whole list); the values given for null rows are not written.
  void set_nulls(const std::string& column, std::vector<uint8_t> present);
  void set_metadata(const std::string& key, const std::string& value) { metadata_[key] = value; }

  struct Entry {
    std::string name;  // a struct member's own name ("bytes"); `parent` holds the struct's
    Physical type = Physical::kInt64;
    bool utf8 = false;
    int64_t width = 0;  // > 0: list of this many elements per row
    std::vector<int64_t> ints;
    std::vector<double> reals;
    std::vector<std::string> bytes;
    std::string parent;            // struct members: the top-level struct's name
    std::vector<uint8_t> present;  // empty: required; else per row, 0 = null
    std::string dotted() const { return parent.empty() ? name : parent + "." + name; }
  };
  const std::vector<Entry>& entries() const { return entries_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

 private:
  void add(Entry e, size_t count);
  void add_list(const std::string& name, Physical type, bool utf8, int64_t width, std::vector<int64_t> ints,
                std::vector<double> reals, std::vector<std::string> bytes);
  int64_t rows_;
  std::vector<Entry> entries_;
  std::map<std::string, std::string> metadata_;
};

struct WriteOptions {
  Codec codec = Codec::kSnappy;
  /// Dictionary-encode int32, int64 and short byte-array chunks whose values repeat (at most half
  /// as many distinct values as values), as Arrow does; otherwise PLAIN.
  bool dictionary = true;
  int64_t row_group_rows = 1 << 20;
  std::string created_by = "egowam";
};

/// Writes `table` to `path` atomically (a temporary file renamed into place).
void write(const std::string& path, const Table& table, const WriteOptions& options = {});

}  // namespace egowam::io::parquet
