#include <gtest/gtest.h>

#include <cstdlib>

#include "egowam/sim/recorder.h"
#include "egowam/sim/scene.h"

namespace egowam::sim {
namespace {

RecordOptions fast_options() {
  RecordOptions o;
  o.images = false;  // success needs state only
  o.tracks.num_points = 0;
  return o;
}

int successes(const std::string& embodiment, const std::string& style, const std::string& scenes, int n,
              const std::string& task = "cup-on-saucer") {
  int ok = 0;
  for (int s = 0; s < n; ++s) {
    EpisodeSpec spec;
    spec.task = task;
    spec.embodiment = embodiment;
    spec.style = style;
    spec.scenes = scenes;
    spec.seed = 500 + s;
    spec.image_max = 16;
    DemoResult r = record_demonstration(spec, fast_options());
    ok += r.success;
    // The scenes' constraint and stack reserves (sim/scene.h) hold every demonstration with room
    // to spare: a full buffer would end the episode as unstable.
    EXPECT_LT(r.max_constraints, kSceneConstraints / 4) << task << " " << embodiment << " seed " << spec.seed;
    EXPECT_LT(r.max_stack, kSceneStack / 20) << task << " " << embodiment << " seed " << spec.seed;
    if (!r.success) std::cerr << task << " " << embodiment << "/" << style << " seed " << spec.seed << " stage " << r.stage << "\n";
  }
  return ok;
}

TEST(Demonstrator, RobotSucceeds) { EXPECT_GE(successes("robot", "default", "lab", 20), 18); }
TEST(Demonstrator, HumanSucceeds) { EXPECT_GE(successes("human", "default", "wild", 20), 18); }
TEST(Demonstrator, HumanUnalignedSucceeds) { EXPECT_GE(successes("human", "unaligned", "wild", 20), 18); }
TEST(Demonstrator, RobotLoadsTheBag) { EXPECT_GE(successes("robot", "default", "lab", 20, "bag-grocery"), 18); }
TEST(Demonstrator, HumanLoadsTheBag) { EXPECT_GE(successes("human", "default", "wild", 20, "bag-grocery"), 18); }
TEST(Demonstrator, HumanUnalignedLoadsTheBag) {
  EXPECT_GE(successes("human", "unaligned", "wild", 20, "bag-grocery"), 18);
}

}  // namespace
}  // namespace egowam::sim
