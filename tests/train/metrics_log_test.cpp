#include "egowam/train/metrics_log.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "egowam/core/fs.h"

namespace egowam::train {
namespace {

// Reads TFRecord frames, verifying both masked CRCs; returns the payloads.
std::vector<std::string> read_records(const std::string& path) {
  std::string bytes = fs::read_text(path);
  auto masked = [](const void* data, size_t n) {
    uint32_t crc = fs::crc32c(data, n);
    return ((crc >> 15) | (crc << 17)) + 0xa282ead8u;
  };
  std::vector<std::string> records;
  size_t pos = 0;
  while (pos < bytes.size()) {
    uint64_t length;
    uint32_t length_crc, data_crc;
    std::memcpy(&length, bytes.data() + pos, 8);
    std::memcpy(&length_crc, bytes.data() + pos + 8, 4);
    EXPECT_EQ(length_crc, masked(bytes.data() + pos, 8));
    std::string payload = bytes.substr(pos + 12, length);
    std::memcpy(&data_crc, bytes.data() + pos + 12 + length, 4);
    EXPECT_EQ(data_crc, masked(payload.data(), payload.size()));
    records.push_back(payload);
    pos += 12 + length + 4;
  }
  EXPECT_EQ(pos, bytes.size());
  return records;
}

TEST(MetricsLog, CsvAndTensorBoardRecordsRoundTrip) {
  auto dir = (std::filesystem::temp_directory_path() / "egowam_metrics_test").string();
  std::filesystem::remove_all(dir);
  {
    MetricsLog log(dir, {"action/robot", "lr"});
    log.log(0, {{"action/robot", 1.5}, {"lr", 1e-4}});
    log.log(10, {{"action/robot", 0.75}});
    auto records = read_records(log.events_path());
    ASSERT_EQ(records.size(), 3u);  // file_version + 2 scalar events
    EXPECT_NE(records[0].find("brain.Event:2"), std::string::npos);
    EXPECT_NE(records[1].find("action/robot"), std::string::npos);
    float value = 0.75f;
    EXPECT_NE(records[2].find(std::string(reinterpret_cast<const char*>(&value), 4)), std::string::npos);
  }
  auto table = read_metrics_csv(dir + "/metrics.csv");
  EXPECT_EQ(table["step"], (std::vector<double>{0, 10}));
  EXPECT_DOUBLE_EQ(table["action/robot"][1], 0.75);
  EXPECT_TRUE(std::isnan(table["lr"][1]));

  // Resuming from step 10 drops the old row at 10 before appending.
  {
    MetricsLog log(dir, {"action/robot", "lr"}, /*append=*/true, /*first_step=*/10);
    log.log(10, {{"action/robot", 0.5}, {"lr", 2e-4}});
  }
  table = read_metrics_csv(dir + "/metrics.csv");
  EXPECT_EQ(table["step"], (std::vector<double>{0, 10}));
  EXPECT_DOUBLE_EQ(table["action/robot"][1], 0.5);

  // A resume that logs other columns (a newer egowam) keeps the old rows by column name.
  {
    MetricsLog log(dir, {"allreduce_s", "action/robot"}, /*append=*/true, /*first_step=*/10);
    log.log(10, {{"action/robot", 0.25}, {"allreduce_s", 0.01}});
  }
  table = read_metrics_csv(dir + "/metrics.csv");
  EXPECT_EQ(table["step"], (std::vector<double>{0, 10}));
  EXPECT_DOUBLE_EQ(table["action/robot"][0], 1.5);
  EXPECT_DOUBLE_EQ(table["action/robot"][1], 0.25);
  EXPECT_TRUE(std::isnan(table["allreduce_s"][0]));
  EXPECT_DOUBLE_EQ(table["allreduce_s"][1], 0.01);
  EXPECT_EQ(table.count("lr"), 0u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace egowam::train
