// libFuzzer harness over the normaliser stats reader (stats.json, versions 1 and 2;
// data/normalizer.h, data/stats.h); see run_fuzz.sh.
//
// Each execution reads the input the way NormalizerStats::load does (JSON parse, a parse error
// as an egowam::Error, then from_json), from memory; one input in 16 (by size) also goes
// through load() itself on a file under $FUZZ_TMPDIR (default /dev/shm), as the trainer and
// the policy read it. Stats that load are used: at(), normalize/denormalize of a row per range, the terminal table
// (format_stats_table), and a round trip to_json -> from_json that must succeed and give the
// same ranges (a stats.json the library writes must read back).
//
// Expected outcomes: success, or an egowam::Error naming the file. A finding: a crash, a
// sanitizer report, a leak, a timeout, a failed round trip, or any other exception escaping
// the reader (a raw nlohmann::json or std:: exception), on which the harness aborts.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <typeinfo>
#include <vector>

#include "egowam/core/error.h"
#include "fuzz_common.h"
#include "egowam/core/log.h"
#include "egowam/data/normalizer.h"
#include "egowam/data/stats.h"

namespace {
using fuzz::finding;
using fuzz::guarded;
using fuzz::scratch_dir;
std::string g_path;

void use(const egowam::data::NormalizerStats& stats) {
  using egowam::data::NormalizerStats;
  for (const auto& [embodiment, quantities] : stats.ranges) {
    for (const auto& [quantity, range] : quantities) {
      const std::string& e = embodiment;
      const std::string& q = quantity;
      guarded("at", [&] { (void)stats.at(e, q); });
      std::vector<float> row(static_cast<size_t>(range.dims()), 0.25f);
      range.normalize(row.data(), 1);
      range.denormalize(row.data(), 1);
      (void)range.degenerate_dims();
    }
  }
  guarded("at(missing)", [&] { (void)stats.at("no-such-embodiment", "action"); });
  guarded("format_stats_table", [&] { (void)egowam::data::format_stats_table(stats); });
  // A round trip through what save() writes must read back the same ranges.
  NormalizerStats back;
  try {
    back = NormalizerStats::from_json(nlohmann::json::parse(stats.to_json().dump(2)), "again.json");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_stats: loaded stats do not read back after to_json: %s\n", e.what());
    std::abort();
  }
  bool same = back.attributes == stats.attributes && back.ranges.size() == stats.ranges.size();
  for (const auto& [embodiment, quantities] : stats.ranges) {
    for (const auto& [quantity, range] : quantities) {
      if (!same) break;
      auto e = back.ranges.find(embodiment);
      if (e == back.ranges.end() || !e->second.count(quantity)) {
        same = false;
        break;
      }
      const auto& r = e->second.at(quantity);
      same = r.q01 == range.q01 && r.q99 == range.q99 && r.count == range.count && r.clip == range.clip;
      for (int64_t d = 0; same && d < range.dims(); ++d) same = r.is_degenerate(d) == range.is_degenerate(d);
    }
  }
  if (!same) {
    std::fprintf(stderr, "fuzz_stats: the round trip to_json -> from_json changed the stats\n");
    std::abort();
  }
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  egowam::set_log_level(egowam::LogLevel::kError);
  g_path = scratch_dir() + "/fuzz_stats." + std::to_string(getpid()) + ".json";
  std::atexit([] { std::remove(g_path.c_str()); });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using egowam::data::NormalizerStats;
  NormalizerStats stats;
  const bool parsed = guarded("parse+from_json", [&] {
    nlohmann::json json;
    try {
      json = nlohmann::json::parse(data, data + size);
    } catch (const nlohmann::json::exception& e) {
      egowam::fail("fuzz.json: not valid JSON: ", e.what());  // as load() does
    }
    stats = NormalizerStats::from_json(json, "fuzz.json");
  });
  if (parsed) use(stats);
  if (size % 16 == 0) {
    {
      std::ofstream out(g_path, std::ios::binary | std::ios::trunc);
      out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    }
    NormalizerStats from_file;
    const bool loaded = guarded("load", [&] { from_file = NormalizerStats::load(g_path); });
    if (loaded != parsed) {
      std::fprintf(stderr, "fuzz_stats: load() and parse+from_json disagree on the same bytes\n");
      std::abort();
    }
  }
  return 0;
}
