// The trainer's random state in a checkpoint (src/train/rng_state.h).
#include "train/rng_state.h"

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

namespace egowam::train {
namespace {

// A resumed run draws what the run would have drawn next: the generator, the step and the
// world size come back as saved; a file that is no state is an error naming it.
TEST(RngState, RestoresTheGeneratorStepAndWorldSize) {
  const std::string dir = (std::filesystem::temp_directory_path() / ("egowam_rng_test_" + std::to_string(getpid()))).string();
  fs::ensure_dir(dir);
  const std::string path = fs::join(dir, "trainer_state.pt");
  torch::manual_seed(11);
  torch::rand({5});
  save_generator_state(path, 42, 2);
  const torch::Tensor next = torch::rand({5});
  torch::manual_seed(999);
  int world = 0;
  EXPECT_EQ(load_generator_state(path, &world), 42);
  EXPECT_EQ(world, 2);
  EXPECT_TRUE(torch::equal(torch::rand({5}), next));

  fs::write_text_atomic(fs::join(dir, "bad.pt"), "not an archive");
  try {
    load_generator_state(fs::join(dir, "bad.pt"), &world);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pt"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace egowam::train
