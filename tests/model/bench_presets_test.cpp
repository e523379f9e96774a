// configs/bench/peer-*.yaml are the side-by-side harness's configurations: the `paper` preset
// with the overrides of ../shared/peer/egowam_args.sh (copied to tests/data/peer_egowam_args.sh),
// so that `egowam bench model --compare` and the harness time the same architecture.
#include <gtest/gtest.h>

#include <map>
#include <regex>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/model/bench.h"
#include "egowam/run/provenance.h"

namespace egowam::model {
namespace {

const std::string kArgs = std::string(EGOWAM_SOURCE_DIR) + "/tests/data/peer_egowam_args.sh";

// The bash arrays NAME=( ... ) of the file, "${OTHER[@]}" expanded, comments dropped.
std::map<std::string, std::vector<std::string>> bash_arrays(const std::string& text) {
  std::string code;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    const auto hash = line.find('#');
    code += (hash == std::string::npos ? line : line.substr(0, hash)) + "\n";
  }
  std::map<std::string, std::vector<std::string>> out;
  const std::regex array(R"(([A-Z_]+)=\(([^)]*)\))");
  for (std::sregex_iterator it(code.begin(), code.end(), array), end; it != end; ++it) {
    std::vector<std::string> words;
    std::istringstream in((*it)[2].str());
    for (std::string word; in >> word;) {
      std::smatch ref;
      if (std::regex_match(word, ref, std::regex(R"x("\$\{([A-Z_]+)\[@\]\}")x"))) {
        const auto& other = out.at(ref[1].str());
        words.insert(words.end(), other.begin(), other.end());
      } else {
        words.push_back(word);
      }
    }
    out[(*it)[1].str()] = words;
  }
  return out;
}

TEST(BenchPresets, PeerPresetsAreTheHarnesssConfigurations) {
  const auto arrays = bash_arrays(fs::read_text(kArgs));
  ASSERT_TRUE(arrays.count("EGOWAM_SMALL") && arrays.count("EGOWAM_PAPER")) << kArgs;
  EXPECT_GT(arrays.at("EGOWAM_SMALL").size(), 20u);
  for (const auto& [array, preset] : std::map<std::string, std::string>{{"EGOWAM_SMALL", "bench/peer-small"},
                                                                         {"EGOWAM_PAPER", "bench/peer-paper"}}) {
    Config harness = Config::load("paper");
    harness.apply_overrides(arrays.at(array));
    const Config ours = Config::load(preset);
    EXPECT_EQ(run::config_differences(harness, ours), std::vector<std::string>{}) << preset << " vs " << array;
    // ... and the comparison would see a difference.
    Config other = ours;
    other.apply_override("model.trunk.depth=3");
    EXPECT_EQ(run::config_differences(harness, other).size(), 1u);
  }
  // --compare times exactly these, at the harness's batches (32 and 4 per embodiment).
  const auto rows = compare_configs();
  ASSERT_GE(rows.size(), 2u);
  EXPECT_EQ(rows[0].preset, "bench/peer-small");
  EXPECT_EQ(rows[0].batch, 32);
  EXPECT_TRUE(rows[0].overrides.empty());
  EXPECT_EQ(rows[1].preset, "bench/peer-paper");
  EXPECT_EQ(rows[1].batch, 4);
  EXPECT_TRUE(rows[1].overrides.empty());
}

// The copy is the harness's file where the shared folder is there (a checkout beside it).
TEST(BenchPresets, TheCopyIsTheSharedHarnesssFile) {
  const std::string shared = std::string(EGOWAM_SOURCE_DIR) + "/../shared/peer/egowam_args.sh";
  if (!fs::exists(shared)) GTEST_SKIP() << shared << " is not here (a clone without ../shared)";
  EXPECT_EQ(fs::read_text(shared), fs::read_text(kArgs)) << "update tests/data/peer_egowam_args.sh and the presets";
}

}  // namespace
}  // namespace egowam::model
