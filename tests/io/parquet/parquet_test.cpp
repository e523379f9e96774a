// io/parquet against independent implementations (issue 20): files written by arrow-rs's
// Parquet writer (parquet-wasm, tests/io/parquet/js/make_fixtures.mjs, committed under
// fixtures/ with every value in expected.json) are read value for value; files egowam writes
// are read back by hyparquet (js/read_parquet.mjs); malformed files are one-line errors.
#include "egowam/io/parquet.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "error_message.h"
#include "shell.h"

namespace egowam::io::parquet {
namespace {
namespace stdfs = std::filesystem;
using egowam::testing::error_of;
using egowam::testing::run_command;
using egowam::testing::source_path;
using json = nlohmann::json;

const char* kFixtures[] = {"v1_snappy_dictionary", "v2_zstd_plain", "v1_gzip_plain", "v2_uncompressed_dictionary",
                           "v2_snappy_encodings"};

json expected() { return json::parse(fs::read_text(source_path("tests/io/parquet/fixtures/expected.json"))); }
std::string fixture(const std::string& name) { return source_path("tests/io/parquet/fixtures/" + name + ".parquet"); }

std::string scratch(const std::string& name) {
  const auto dir = stdfs::temp_directory_path() / "parquet_test";
  stdfs::create_directories(dir);
  return (dir / name).string();
}

class ArrowRsFiles : public ::testing::TestWithParam<const char*> {};

TEST_P(ArrowRsFiles, EveryValueIsReadAsWritten) {
  const json want = expected();
  const json& c = want["columns"];
  const File f = File::open(fixture(GetParam()));
  ASSERT_EQ(f.rows(), want["rows"].get<int64_t>());
  EXPECT_TRUE(f.metadata().count("ARROW:schema"));

  // Flat scalars.
  const auto timestamp = f.doubles("timestamp");
  ASSERT_EQ(timestamp.size(), 100u);
  for (size_t i = 0; i < 100; ++i) EXPECT_EQ(static_cast<float>(timestamp[i]), c["timestamp"][i].get<float>()) << i;
  for (const char* name : {"frame_index", "episode_index", "index"}) {
    const auto v = f.int64s(name);
    ASSERT_EQ(v.size(), 100u) << name;
    for (size_t i = 0; i < 100; ++i) EXPECT_EQ(v[i], c[name][i].get<int64_t>()) << name << " " << i;
  }
  const auto reward = f.doubles("reward");
  for (size_t i = 0; i < 100; ++i) EXPECT_EQ(reward[i], c["reward"][i].get<double>()) << i;
  const auto done = f.int64s("next.done");
  for (size_t i = 0; i < 100; ++i) EXPECT_EQ(done[i] != 0, c["next.done"][i].get<bool>()) << i;
  const auto task = f.strings("task");
  for (size_t i = 0; i < 100; ++i) EXPECT_EQ(task[i], c["task"][i].get<std::string>()) << i;
  EXPECT_TRUE(f.column("task").utf8);
  EXPECT_FALSE(f.column("index").utf8);

  // Fixed-size vectors (3-level LISTs).
  for (const auto& [name, width] : {std::pair<const char*, int64_t>{"observation.state", 14}, {"action", 6}}) {
    std::vector<float> m;
    ASSERT_EQ(f.float_matrix(name, m), width) << name;
    ASSERT_EQ(m.size(), static_cast<size_t>(100 * width)) << name;
    for (size_t i = 0; i < 100; ++i)
      for (int64_t k = 0; k < width; ++k)
        EXPECT_EQ(m[i * static_cast<size_t>(width) + static_cast<size_t>(k)], c[name][i][k].get<float>()) << name << " " << i;
    EXPECT_TRUE(f.column(name).list);
  }

  // Nulls: a flat column, and a list column with null rows and empty lists.
  const Column maybe = f.read("maybe");
  size_t value = 0;
  for (size_t i = 0; i < 100; ++i) {
    const bool null = c["maybe"][i].is_null();
    EXPECT_EQ(maybe.present[i] == 0, null) << i;
    if (!null) {
      EXPECT_EQ(maybe.ints.at(value++), c["maybe"][i].get<int64_t>()) << i;
    }
  }
  EXPECT_EQ(value, maybe.ints.size());
  EXPECT_NE(error_of([&] { f.int64s("maybe"); }).find("null at row 2"), std::string::npos);
  const Column ragged = f.read("ragged");
  ASSERT_EQ(ragged.offsets.size(), 101u);
  for (size_t i = 0; i < 100; ++i) {
    const json& row = c["ragged"][i];
    EXPECT_EQ(ragged.present[i] == 0, row.is_null()) << i;
    const size_t n = row.is_null() ? 0 : row.size();
    ASSERT_EQ(static_cast<size_t>(ragged.offsets[i + 1] - ragged.offsets[i]), n) << i;
    for (size_t k = 0; k < n; ++k)
      EXPECT_EQ(static_cast<float>(ragged.reals[static_cast<size_t>(ragged.offsets[i]) + k]), row[k].get<float>()) << i;
  }
  std::vector<float> unused;
  EXPECT_NE(error_of([&] { f.float_matrix("ragged", unused); }).find("ragged"), std::string::npos);

  // Struct members: an image's bytes and path.
  const auto image = f.strings("observation.image.bytes");
  for (size_t i = 0; i < 100; ++i) {
    const auto& b = c["observation.image"][i]["bytes"];
    ASSERT_EQ(image[i].size(), b.size()) << i;
    for (size_t k = 0; k < b.size(); ++k) EXPECT_EQ(static_cast<uint8_t>(image[i][k]), b[k].get<int>()) << i;
  }
  const Column paths = f.read("observation.image.path");
  value = 0;
  for (size_t i = 0; i < 100; ++i) {
    const json& p = c["observation.image"][i]["path"];
    EXPECT_EQ(paths.present[i] == 0, p.is_null()) << i;
    if (!p.is_null()) {
      EXPECT_EQ(paths.bytes.at(value++), p.get<std::string>()) << i;
    }
  }
  EXPECT_FALSE(f.contains("observation"));
  EXPECT_NE(error_of([&] { f.read("nope"); }).find("no column 'nope'"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Variants, ArrowRsFiles, ::testing::ValuesIn(kFixtures));

Table sample_table(int64_t rows) {
  Table t(rows);
  std::vector<int64_t> index;
  std::vector<int32_t> small;
  std::vector<uint8_t> flags;
  std::vector<float> ts, state;
  std::vector<double> reward;
  std::vector<std::string> task, blob, image;
  std::vector<int64_t> episode;
  std::vector<uint8_t> every_third_missing;
  for (int64_t i = 0; i < rows; ++i) {
    episode.push_back(i / 10);
    every_third_missing.push_back(i % 3 != 1);
    image.push_back(std::string("\x89PNG") + std::string(static_cast<size_t>(300 + i), static_cast<char>(i * 7)));
    index.push_back(i * 1000003 - 77);
    small.push_back(static_cast<int32_t>(i % 13) - 6);
    flags.push_back(i % 3 == 0);
    ts.push_back(static_cast<float>(i) / 30.0f);
    reward.push_back(std::exp(0.1 * static_cast<double>(i)) - 3);
    task.push_back(i % 2 ? "place the cup" : "pick it up \xF0\x9F\xA4\x96");
    blob.push_back(std::string(static_cast<size_t>(i % 5), static_cast<char>(i)));
    for (int k = 0; k < 14; ++k) state.push_back(std::sin(0.3f * static_cast<float>(i) + static_cast<float>(k)));
  }
  t.add_int64("index", index);
  t.add_int32("small", small);
  t.add_bool("flag", flags);
  t.add_float("timestamp", ts);
  t.add_double("reward", reward);
  t.add_string("task", task);
  t.add_binary("blob", blob);
  t.add_float_list("observation.state", state, 14);
  // Repeating values (dictionary pages where enabled), nullable columns, an image struct.
  t.add_int64("episode", episode);
  t.add_double("maybe_reward", reward);
  t.set_nulls("maybe_reward", every_third_missing);
  t.add_string("maybe_task", task);
  t.set_nulls("maybe_task", every_third_missing);
  t.add_float_list("maybe_state", state, 14);
  t.set_nulls("maybe_state", every_third_missing);
  t.add_image("observation.image", image);
  t.set_metadata("egowam", "{\"note\": \"test\"}");
  return t;
}

struct CodecCase {
  Codec codec;
  const char* name;
  bool dictionary = true;
};
class OwnFiles : public ::testing::TestWithParam<CodecCase> {};

TEST_P(OwnFiles, ReadBackByHyparquetAndByUs) {
  const int64_t rows = 45;
  const Table t = sample_table(rows);
  WriteOptions o;
  o.codec = GetParam().codec;
  o.dictionary = GetParam().dictionary;
  o.row_group_rows = 16;  // 3 row groups
  const std::string path = scratch(std::string("own_") + GetParam().name + ".parquet");
  write(path, t, o);

  // Ours.
  const File f = File::open(path);
  ASSERT_EQ(f.rows(), rows);
  EXPECT_EQ(f.metadata().at("egowam"), "{\"note\": \"test\"}");
  const auto& e = t.entries();
  EXPECT_EQ(f.int64s("index"), e[0].ints);
  EXPECT_EQ(f.int64s("small"), e[1].ints);
  EXPECT_EQ(f.int64s("flag"), e[2].ints);
  EXPECT_EQ(f.doubles("timestamp"), e[3].reals);
  EXPECT_EQ(f.doubles("reward"), e[4].reals);
  EXPECT_EQ(f.strings("task"), e[5].bytes);
  EXPECT_EQ(f.strings("blob"), e[6].bytes);
  std::vector<float> state;
  ASSERT_EQ(f.float_matrix("observation.state", state), 14);
  EXPECT_EQ(std::vector<double>(state.begin(), state.end()), e[7].reals);
  EXPECT_EQ(f.int64s("episode"), e[8].ints);
  EXPECT_EQ(f.strings("observation.image.bytes"), e[12].bytes);
  const Column path_column = f.read("observation.image.path");
  EXPECT_EQ(path_column.present, std::vector<uint8_t>(static_cast<size_t>(rows), 0));
  EXPECT_TRUE(path_column.bytes.empty());
  const std::vector<uint8_t>& present = e[9].present;
  const Column maybe_reward = f.read("maybe_reward"), maybe_task = f.read("maybe_task"), maybe_state = f.read("maybe_state");
  EXPECT_EQ(maybe_reward.present, present);
  EXPECT_EQ(maybe_task.present, present);
  EXPECT_EQ(maybe_state.present, present);
  EXPECT_NE(error_of([&] { f.doubles("maybe_reward"); }), "");  // typed views refuse nulls
  std::vector<double> kept_reward, kept_state;
  std::vector<std::string> kept_task;
  for (size_t r = 0; r < static_cast<size_t>(rows); ++r) {
    if (!present[r]) continue;
    kept_reward.push_back(e[4].reals[r]);
    kept_task.push_back(e[5].bytes[r]);
    for (size_t k = 0; k < 14; ++k) kept_state.push_back(static_cast<float>(e[7].reals[r * 14 + k]));
  }
  EXPECT_EQ(maybe_reward.reals, kept_reward);
  EXPECT_EQ(maybe_task.bytes, kept_task);
  EXPECT_EQ(maybe_state.reals, kept_state);
  ASSERT_EQ(maybe_state.offsets.size(), static_cast<size_t>(rows) + 1);
  for (size_t r = 0; r < static_cast<size_t>(rows); ++r)
    EXPECT_EQ(maybe_state.offsets[r + 1] - maybe_state.offsets[r], present[r] ? 14 : 0) << r;

  // hyparquet's.
  auto [rc, text] = run_command("node " + source_path("tests/io/parquet/js/read_parquet.mjs") + " " + path, false);
  ASSERT_EQ(rc, 0) << text << "\n(hyparquet missing? scripts/setup.sh installs tests/io/parquet/js/node_modules)";
  const json j = json::parse(text);
  EXPECT_EQ(j["rows"].get<int64_t>(), rows);
  EXPECT_EQ(j["row_groups"].get<int>(), 3);
  EXPECT_EQ(j["metadata"]["egowam"].get<std::string>(), "{\"note\": \"test\"}");
  const json& c = j["columns"];
  for (int64_t i = 0; i < rows; ++i) {
    const auto r = static_cast<size_t>(i);
    EXPECT_EQ(c["index"][r].get<int64_t>(), e[0].ints[r]) << i;
    EXPECT_EQ(c["small"][r].get<int64_t>(), e[1].ints[r]) << i;
    EXPECT_EQ(c["flag"][r].get<bool>(), e[2].ints[r] != 0) << i;
    EXPECT_EQ(c["timestamp"][r].get<float>(), static_cast<float>(e[3].reals[r])) << i;
    EXPECT_EQ(c["reward"][r].get<double>(), e[4].reals[r]) << i;
    EXPECT_EQ(c["task"][r].get<std::string>(), e[5].bytes[r]) << i;
    const json& blob = c["blob"][r];
    ASSERT_EQ(blob.size(), e[6].bytes[r].size()) << i;
    for (size_t k = 0; k < blob.size(); ++k) EXPECT_EQ(blob[k].get<int>(), static_cast<uint8_t>(e[6].bytes[r][k])) << i;
    ASSERT_EQ(c["observation.state"][r].size(), 14u) << i;
    for (size_t k = 0; k < 14; ++k)
      EXPECT_EQ(c["observation.state"][r][k].get<float>(), static_cast<float>(e[7].reals[r * 14 + k])) << i;
    EXPECT_EQ(c["episode"][r].get<int64_t>(), e[8].ints[r]) << i;
    if (present[r]) {
      EXPECT_EQ(c["maybe_reward"][r].get<double>(), e[4].reals[r]) << i;
      EXPECT_EQ(c["maybe_task"][r].get<std::string>(), e[5].bytes[r]) << i;
      ASSERT_EQ(c["maybe_state"][r].size(), 14u) << i;
      EXPECT_EQ(c["maybe_state"][r][3].get<float>(), static_cast<float>(e[7].reals[r * 14 + 3])) << i;
    } else {
      EXPECT_TRUE(c["maybe_reward"][r].is_null()) << i;
      EXPECT_TRUE(c["maybe_task"][r].is_null()) << i;
      EXPECT_TRUE(c["maybe_state"][r].is_null()) << i;
    }
    const json& img = c["observation.image"][r];
    EXPECT_TRUE(img["path"].is_null()) << i;
    ASSERT_EQ(img["bytes"].size(), e[12].bytes[r].size()) << i;
    EXPECT_EQ(img["bytes"][0].get<int>(), 0x89) << i;
    EXPECT_EQ(img["bytes"][200].get<int>(), static_cast<uint8_t>(e[12].bytes[r][200])) << i;
  }
  // Dictionary pages where the values repeat (2 tasks, 1-2 episodes per row group), PLAIN where
  // they do not (the index) or where disabled.
  const auto dictionary_encoded = [&](const std::string& column) {
    for (const auto& enc : j["encodings"][column])
      if (enc.get<std::string>() == "RLE_DICTIONARY") return true;
    return false;
  };
  EXPECT_EQ(dictionary_encoded("task"), GetParam().dictionary);
  EXPECT_EQ(dictionary_encoded("episode"), GetParam().dictionary);
  EXPECT_EQ(dictionary_encoded("maybe_task"), GetParam().dictionary);
  EXPECT_FALSE(dictionary_encoded("index"));
  EXPECT_FALSE(dictionary_encoded("timestamp"));
  EXPECT_FALSE(dictionary_encoded("observation.image.bytes"));
}

INSTANTIATE_TEST_SUITE_P(Codecs, OwnFiles,
                         ::testing::Values(CodecCase{Codec::kSnappy, "snappy"}, CodecCase{Codec::kZstd, "zstd"},
                                           CodecCase{Codec::kGzip, "gzip"}, CodecCase{Codec::kUncompressed, "none"},
                                           CodecCase{Codec::kSnappy, "snappy_plain", false}),
                         [](const auto& info) { return std::string(info.param.name); });

std::string bytes_of(const std::string& path) { return fs::read_text(path); }
void put(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// Lists of lists (Hugging Face's Array2D, EgoVerse's prestacked chunks) from arrow-rs: every
// value, and one-line errors for a ragged inner list and a null inner list.
TEST(ArrowRsNested, ListsOfListsAreReadAsWritten) {
  const json want = json::parse(fs::read_text(source_path("tests/io/parquet/fixtures/nested.json")));
  const File f = File::open(fixture("v1_snappy_nested"));
  ASSERT_EQ(f.rows(), want["rows"].get<int64_t>());
  const ColumnInfo& info = f.column("prestacked");
  EXPECT_TRUE(info.list);
  EXPECT_EQ(info.max_rep, 2);
  std::vector<float> values;
  const auto [outer, inner] = f.float_tensor3("prestacked", values);
  ASSERT_EQ(outer, want["chunk"].get<int64_t>());
  ASSERT_EQ(inner, want["dim"].get<int64_t>());
  ASSERT_EQ(static_cast<int64_t>(values.size()), f.rows() * outer * inner);
  size_t i = 0, mismatches = 0;
  for (const auto& row : want["prestacked"])
    for (const auto& list : row)
      for (const auto& v : list) mismatches += values[i++] != v.get<float>();
  EXPECT_EQ(mismatches, 0u);
  std::vector<float> unused;
  EXPECT_THROW(f.float_matrix("prestacked", unused), std::exception);  // a list of lists is not a matrix
  const std::string ragged = error_of([&] { f.float_tensor3("ragged2", unused); });
  EXPECT_NE(ragged.find("column 'ragged2' row 17 list 1 has 2 elements"), std::string::npos) << ragged;
  const std::string holed = error_of([&] { f.float_tensor3("holed", unused); });
  EXPECT_NE(holed.find("column 'holed.list.item.list.item' has 1 null"), std::string::npos) << holed;
  EXPECT_NE(holed.find("null"), std::string::npos) << holed;
  for (const auto& message : {ragged, holed}) {
    EXPECT_NE(message.find(f.path()), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

TEST(ParquetErrors, MalformedFilesAreOneLineErrorsNamingTheFile) {
  const std::string good = scratch("good.parquet");
  WriteOptions o;
  o.codec = Codec::kSnappy;
  write(good, sample_table(20), o);
  const std::string original = bytes_of(good);
  auto expect_error = [&](const std::string& name, const std::string& bytes, const std::string& part,
                          const std::string& column = "") {
    const std::string path = scratch(name + ".parquet");
    put(path, bytes);
    const std::string message = error_of([&] {
      const File f = File::open(path);
      for (const auto& c : f.columns()) f.read(c.path.size() == 1 || c.list ? c.name : c.dotted());
    });
    EXPECT_NE(message.find(path), std::string::npos) << name << ": " << message;
    EXPECT_NE(message.find(part), std::string::npos) << name << ": " << message;
    if (!column.empty()) {
      EXPECT_NE(message.find("column '" + column + "'"), std::string::npos) << name << ": " << message;
    }
    EXPECT_EQ(message.find('\n'), std::string::npos) << name << ": " << message;
  };
  expect_error("empty", "", "too short");
  expect_error("magic", "PAR0" + original.substr(4), "PAR1");
  expect_error("truncated", original.substr(0, original.size() - 9), "PAR1");
  std::string long_footer = original;
  long_footer[long_footer.size() - 6] = '\x7f';  // footer length far past the file
  expect_error("footer_length", long_footer, "footer length");
  // The footer cut short: its length says fewer bytes than the thrift struct needs.
  std::string short_footer = original;
  const uint32_t footer = static_cast<uint8_t>(original[original.size() - 8]) |
                          static_cast<uint32_t>(static_cast<uint8_t>(original[original.size() - 7])) << 8;
  const std::string meta = original.substr(original.size() - 8 - footer, footer);
  short_footer = original.substr(0, original.size() - 8 - footer) + meta.substr(0, footer / 2);
  const uint32_t half = footer / 2;
  short_footer += std::string{static_cast<char>(half & 0xff), static_cast<char>((half >> 8) & 0xff), 0, 0} + "PAR1";
  expect_error("footer_truncated", short_footer, "footer");
  // A data page's compressed bytes corrupted: the first column's page starts after "PAR1" and
  // its page header; overwrite the payload.
  std::string bad_page = original;
  for (size_t i = 30; i < 60; ++i) bad_page[i] = '\xff';
  expect_error("page", bad_page, "snappy", "index");
}

TEST(ParquetErrors, TablesOfUnequalColumnsAreRefused) {
  Table t(3);
  t.add_int64("a", {1, 2, 3});
  EXPECT_NE(error_of([&] { t.add_int64("b", {1, 2}); }).find("'b' has 2 values, expected 3"), std::string::npos);
  EXPECT_NE(error_of([&] { t.add_float_list("c", {1, 2, 3, 4, 5}, 2); }).find("expected 6"), std::string::npos);
  EXPECT_NE(error_of([&] { t.add_int64("a", {1, 2, 3}); }).find("added twice"), std::string::npos);
  EXPECT_NE(error_of([&] { t.add_image("a", {"x", "y", "z"}); }).find("'a' added twice"), std::string::npos);
  EXPECT_NE(error_of([&] { t.set_nulls("a", {1, 0}); }).find("2 null flags, expected 3"), std::string::npos);
  EXPECT_NE(error_of([&] { t.set_nulls("nothing", {1, 0, 1}); }).find("no column 'nothing'"), std::string::npos);
  t.add_image("img", {"x", "y", "z"});
  EXPECT_NE(error_of([&] { t.add_int64("img", {1, 2, 3}); }).find("'img' added twice"), std::string::npos);
  t.set_nulls("img.bytes", {1, 0, 1});  // struct members by their dotted names
  EXPECT_EQ(t.entries()[1].present, (std::vector<uint8_t>{1, 0, 1}));
}

}  // namespace
}  // namespace egowam::io::parquet
