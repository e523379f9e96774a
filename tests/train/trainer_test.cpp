#include "egowam/train/trainer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include "egowam/core/fs.h"
#include "egowam/core/runtime.h"
#include "egowam/io/dataset.h"
#include "egowam/data/stats.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/safetensors.h"
#include "egowam/model/checkpoint.h"
#include "egowam/policy/policy.h"
#include "egowam/targets/cache.h"
#include "egowam/targets/flow3d.h"

#include <nlohmann/json.hpp>
#include "egowam/train/loader.h"
#include "error_message.h"
#include "io/full_disk.h"
#include "train/tiny_dataset.h"
#include "egowam/train/metrics_log.h"
#include "egowam/run/provenance.h"
#include "egowam/run/run_dir.h"
#include "egowam/train/validate.h"
#include "train/validation.h"

namespace egowam::train {
namespace {

namespace stdfs = std::filesystem;

// A tiny robot + human synthetic dataset with 3D tracks, shared by the tests of this file.
class TrainerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    configure_runtime(2);
    root_ = testing::write_tiny_training_dataset("egowam_trainer_test");
  }
  static void TearDownTestSuite() { stdfs::remove_all(root_); }

  static Config config(const std::string& head) {
    Config c = Config::load("smoke");
    c.apply_overrides({"train.data.robot=" + fs::join(root_, "data"), "train.data.human=" + fs::join(root_, "data"),
                       "train.steps=6", "train.warmup_steps=2", "train.batch.robot=3", "train.batch.human=3",
                       "train.log_every=1", "train.checkpoint_every=3", "train.loader.workers=2",
                       "model.world.head=" + head, "model.world.flow3d.points=16"});
    return c;
  }
  static std::string run_dir(const std::string& name) { return fs::join(root_, name); }
  // The human episodes of the flow3d config, with their chunk specs and normaliser.
  struct HumanSource {
    Config config;
    std::vector<io::EpisodeEntry> entries;
    std::map<std::string, data::ChunkSpec> specs;
    data::NormalizerStats stats;
  };
  static HumanSource human_source() {
    HumanSource h{config("flow3d"), {}, {}, {}};
    h.entries = io::Dataset::open(fs::join(root_, "data")).episodes_of("human", "train");
    h.specs = data::chunk_specs_for(h.config, {"human"});
    std::vector<data::EpisodeSource> sources;
    for (const auto& e : h.entries) {
      sources.push_back({e.path, "human", [p = e.path] { return io::read_episode(p, {false, false}); }});
    }
    h.stats = data::compute_stats(sources, h.specs, data::StatsOptions{}, "test");
    return h;
  }
  static std::string root_;
};
std::string TrainerTest::root_;

TEST_F(TrainerTest, ResumeAfterAKillGivesTheLossesOfAnUninterruptedRun) {
  TrainResult whole = train(config("flow3d"), run_dir("whole"));
  ASSERT_EQ(whole.total_loss.size(), 6u);

  Config interrupted = config("flow3d");
  interrupted.apply_override("train.stop_after=4");  // as if killed after step 4 (checkpoint at 3)
  TrainResult first = train(interrupted, run_dir("interrupted"));
  EXPECT_EQ(first.last_step, 4);
  // Drop the checkpoint written at 4 so the resume starts from 3, as after a crash.
  stdfs::remove_all(run_dir("interrupted") + "/checkpoints/step_0000004");
  fs::write_text_atomic(run_dir("interrupted") + "/checkpoints/latest", "step_0000003\n");

  TrainResult rest = resume(run_dir("interrupted"), {"train.stop_after=0"});
  EXPECT_EQ(rest.first_step, 3);
  ASSERT_EQ(rest.total_loss.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(rest.total_loss[i], whole.total_loss[3 + i]) << "step " << 3 + i;

  // The metrics CSV has each step once, and the run folder its figure and TensorBoard file.
  auto table = read_metrics_csv(run_dir("interrupted") + "/metrics.csv");
  EXPECT_EQ(table["step"], (std::vector<double>{0, 1, 2, 3, 4, 5}));
  EXPECT_TRUE(fs::exists(run_dir("interrupted") + "/loss.png"));
  EXPECT_TRUE(fs::exists(run_dir("interrupted") + "/config.yaml"));
  EXPECT_EQ(run::latest_checkpoint(run_dir("interrupted")), run_dir("interrupted") + "/checkpoints/step_0000006");
}

// Issue 15, finding 6: a start that fails leaves a folder the same command can use again
// (none where the failed start made it; the user's own folder and files stay); a resume with
// a bad override fails before it changes the run's config.yaml.
TEST_F(TrainerTest, AFailedStartLeavesTheRunFolderReusable) {
  const std::string dir = run_dir("failed_start");
  Config bad = config("none");
  bad.apply_override("train.data.robot=" + fs::join(root_, "no_such_dataset"));
  EXPECT_THROW(train(bad, dir), Error);
  EXPECT_FALSE(fs::exists(dir));
  fs::ensure_dir(dir);
  fs::write_text_atomic(fs::join(dir, "notes.txt"), "mine");
  EXPECT_THROW(train(bad, dir), Error);
  EXPECT_FALSE(fs::exists(fs::join(dir, "config.yaml")));
  EXPECT_EQ(fs::read_text(fs::join(dir, "notes.txt")), "mine");
  // Through a ".." from a folder that is not there (the path does not exist until the lock makes
  // its first part), and through a link: the folder reached is not this call's to remove.
  EXPECT_THROW(train(bad, fs::join(root_, "absent/../" + stdfs::path(dir).filename().string())), Error);
  EXPECT_EQ(fs::read_text(fs::join(dir, "notes.txt")), "mine");
  const std::string link = run_dir("link_to_failed_start");
  stdfs::create_directory_symlink(dir, link);
  EXPECT_THROW(train(bad, link), Error);
  EXPECT_EQ(fs::read_text(fs::join(dir, "notes.txt")), "mine");
  stdfs::remove(link);
  stdfs::create_directory_symlink(fs::join(root_, "nowhere"), link);  // dangling
  EXPECT_THROW(train(bad, link), Error);
  EXPECT_TRUE(stdfs::is_symlink(link));
  stdfs::remove(link);
  Config short_run = config("none");
  short_run.apply_override("train.steps=3");
  TrainResult ok = train(short_run, dir);
  EXPECT_EQ(ok.last_step, 3);

  const std::string saved = fs::read_text(fs::join(dir, "config.yaml"));
  try {
    resume(dir, {"train.lr=abc"});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("train.lr"), std::string::npos) << e.what();
  }
  EXPECT_EQ(fs::read_text(fs::join(dir, "config.yaml")), saved);
  EXPECT_THROW(resume(dir, {"train.warmup_steps=-1"}), Error);  // finding 11: negative warmup
  EXPECT_EQ(fs::read_text(fs::join(dir, "config.yaml")), saved);
  TrainResult more = resume(dir, {"train.steps=4"});
  EXPECT_EQ(more.first_step, 3);
  EXPECT_EQ(more.last_step, 4);
}

// Issue 15, finding 10: a trainer_state.pt from another step is refused, naming the file,
// instead of resuming at the wrong step. Finding 4/provenance: a run records what it
// trained from, and a resume refuses data that changed since.
TEST_F(TrainerTest, ResumeRefusesAStateOfAnotherStepAndChangedData) {
  const std::string dir = run_dir("mixed_state");
  TrainResult run = train(config("none"), dir);  // checkpoints at 3 and 6
  auto record = run::read_run_provenance(dir);
  ASSERT_TRUE(record.is_object());
  EXPECT_EQ(record["datasets"]["robot"][0]["fingerprint"], run::dataset_fingerprint(fs::join(root_, "data")));
  const std::string ckpts = run::checkpoints_dir(dir);
  stdfs::copy_file(fs::join(fs::join(ckpts, run::step_name(3)), "trainer_state.pt"),
                   fs::join(fs::join(ckpts, run::step_name(6)), "trainer_state.pt"), stdfs::copy_options::overwrite_existing);
  try {
    resume(dir, {"train.steps=8"});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("trainer_state.pt"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("step 3"), std::string::npos) << e.what();
  }
  // A dataset whose fingerprint is not the recorded one: the resume names it.
  record["datasets"]["robot"][0]["fingerprint"] = "0000000000000000";
  run::write_run_provenance(dir, record);
  try {
    resume(dir, {"train.steps=8"});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("datasets.robot"), std::string::npos) << e.what();
  }
}

// Issue 15, finding 3: a disk that fills while a checkpoint is written is an error naming
// the file (LibTorch's own writer used to throw from a destructor: std::terminate, exit 134),
// and no temporary is left behind.
TEST_F(TrainerTest, AFullDiskIsAnErrorNamingTheFileAndLeavesNoTemporaries) {
  for (size_t megabytes : {1, 2}) {  // 1 MB fills at the weights, 2 MB at the optimiser state
    const auto result = testing::on_full_disk(megabytes << 20, [](const std::string& dir) {
      configure_runtime(1);
      Config c = config("none");
      c.apply_overrides({"train.steps=2", "train.loader.workers=1"});
      train(c, fs::join(dir, "run"));
    });
    if (!result.skip_reason.empty()) GTEST_SKIP() << "no tmpfs for a full disk: " << result.skip_reason;
    EXPECT_EQ(result.error.find("NOT AN EGOWAM ERROR"), std::string::npos) << result.error;
    EXPECT_NE(result.error.find("No space left on device"), std::string::npos) << megabytes << " MB: " << result.error;
    EXPECT_NE(result.error.find("run/checkpoints/step_0000002"), std::string::npos) << result.error;
    for (const std::string& left : result.leftovers) EXPECT_EQ(left.find(".tmp"), std::string::npos) << left;
  }
}

// Issue 15, finding 11: a garbage metrics.csv row is an error naming the file, line and
// column (was a bare "stoll").
TEST(MetricsCsv, AGarbageRowNamesFileLineAndColumn) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_metrics_garbage_" + std::to_string(getpid()))).string();
  fs::ensure_dir(dir);
  const std::string path = fs::join(dir, "metrics.csv");
  fs::write_text_atomic(path, "step,total\n0,1.5\nabc,2\n");
  for (int attempt = 0; attempt < 2; ++attempt) {
    try {
      if (attempt == 0) read_metrics_csv(path);
      else MetricsLog log(dir, {"total"}, /*append=*/true, /*first_step=*/1);
      FAIL() << "expected an error";
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path), std::string::npos) << message;
      EXPECT_NE(message.find("line 3"), std::string::npos) << message;
      EXPECT_NE(message.find("'abc'"), std::string::npos) << message;
    }
  }
  stdfs::remove_all(dir);
}

// With EMA weights on, a resumed run restores the average too: its final EMA weights are
// those of the uninterrupted run, bit for bit.
TEST_F(TrainerTest, ResumeWithEmaRestoresTheAverageExactly) {
  Config c = config("none");
  c.apply_override("train.ema_decay=0.9");
  TrainResult whole = train(c, run_dir("ema_whole"));
  Config interrupted = c;
  interrupted.apply_override("train.stop_after=4");
  train(interrupted, run_dir("ema_interrupted"));
  stdfs::remove_all(run_dir("ema_interrupted") + "/checkpoints/step_0000004");
  run::mark_latest(run_dir("ema_interrupted"), 3);
  TrainResult rest = resume(run_dir("ema_interrupted"), {"train.stop_after=0"});
  EXPECT_EQ(rest.first_step, 3);
  ASSERT_EQ(rest.total_loss.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(rest.total_loss[i], whole.total_loss[3 + i]) << "step " << 3 + i;
  const auto a = io::load_safetensors(run::latest_checkpoint(run_dir("ema_whole")) + "/" + model::kEmaFile);
  const auto b = io::load_safetensors(run::latest_checkpoint(run_dir("ema_interrupted")) + "/" + model::kEmaFile);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (const auto& [name, tensor] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(torch::equal(tensor, b.at(name))) << name;
  }
  // The average is not the raw weights (the EMA really is a second set).
  const auto raw = io::load_safetensors(run::latest_checkpoint(run_dir("ema_whole")) + "/" + model::kWeightsFile);
  bool differs = false;
  for (const auto& [name, tensor] : a)
    if (raw.count(name) && tensor.is_floating_point() && !torch::equal(tensor, raw.at(name))) differs = true;
  EXPECT_TRUE(differs);
}

TEST_F(TrainerTest, TransferDiagnosticsLogPerEmbodimentGradientsWithoutChangingTraining) {
  Config with = config("flow3d");
  with.apply_override("train.diagnostics_every=2");
  Config without = config("flow3d");
  without.apply_override("train.diagnostics_every=0");
  TrainResult a = train(with, run_dir("diagnosed"));
  TrainResult b = train(without, run_dir("undiagnosed"));
  ASSERT_EQ(a.total_loss.size(), b.total_loss.size());
  for (size_t i = 0; i < a.total_loss.size(); ++i) EXPECT_DOUBLE_EQ(a.total_loss[i], b.total_loss[i]) << i;

  auto table = read_metrics_csv(run_dir("diagnosed") + "/metrics.csv");
  ASSERT_TRUE(table.count("grad/robot/trunk"));
  ASSERT_TRUE(table.count("grad_cos/shared"));
  EXPECT_FALSE(read_metrics_csv(run_dir("undiagnosed") + "/metrics.csv").count("grad/robot/trunk"));
  const auto& steps = table.at("step");
  for (size_t i = 0; i < steps.size(); ++i) {
    const bool diagnosed = static_cast<int64_t>(steps[i]) % 2 == 0;
    EXPECT_EQ(std::isfinite(table.at("grad/robot/trunk")[i]), diagnosed) << steps[i];
    if (!diagnosed) continue;
    for (const char* g : {"ego_stem", "trunk", "action_head", "world_head", "proprio_stems"}) {
      EXPECT_GT(table.at(std::string("grad/robot/") + g)[i], 0) << g;
      EXPECT_GT(table.at(std::string("grad/human/") + g)[i], 0) << g;
    }
    // The robot's wrist stem gets only the robot's gradient.
    EXPECT_GT(table.at("grad/robot/wrist_stems")[i], 0);
    EXPECT_EQ(table.at("grad/human/wrist_stems")[i], 0);
    for (const char* g : {"shared", "trunk", "ego_stem", "action_head", "world_head"}) {
      const double c = table.at(std::string("grad_cos/") + g)[i];
      EXPECT_TRUE(c >= -1 - 1e-9 && c <= 1 + 1e-9) << g << " " << c;
    }
    // Action term vs world term over the encoder: both reach the trunk and the ego stem, and
    // the union (encoder) holds at least each part.
    for (const char* g : {"ego_stem", "trunk", "encoder"}) {
      EXPECT_GT(table.at(std::string("grad_term/action/") + g)[i], 0) << g;
      EXPECT_GT(table.at(std::string("grad_term/world/") + g)[i], 0) << g;
      const double c = table.at(std::string("grad_cos_term/") + g)[i];
      EXPECT_TRUE(c >= -1 - 1e-9 && c <= 1 + 1e-9) << g << " " << c;
    }
    EXPECT_GE(table.at("grad_term/world/encoder")[i] + 1e-12, table.at("grad_term/world/trunk")[i]);
  }
}

// Held-out validation (train.val.*): logged every N steps and at the last, the same in two
// runs, and training is bitwise the same with it as without it.
TEST_F(TrainerTest, ValidationLossesAreLoggedAndChangeNothingInTraining) {
  Config with = config("flow3d");
  with.apply_overrides({"train.val.data.robot=" + fs::join(root_, "data"), "train.val.data.human=" + fs::join(root_, "data"),
                        "train.val.every=4", "train.val.samples=5"});
  TrainResult a = train(with, run_dir("validated"));
  TrainResult again = train(with, run_dir("validated_again"));
  TrainResult b = train(config("flow3d"), run_dir("unvalidated"));
  ASSERT_EQ(a.total_loss.size(), b.total_loss.size());
  for (size_t i = 0; i < a.total_loss.size(); ++i) EXPECT_EQ(a.total_loss[i], b.total_loss[i]) << i;
  EXPECT_EQ(fs::read_text(fs::join(a.checkpoint, "weights.safetensors")),
            fs::read_text(fs::join(b.checkpoint, "weights.safetensors")));
  auto table = read_metrics_csv(run_dir("validated") + "/metrics.csv");
  auto repeat = read_metrics_csv(run_dir("validated_again") + "/metrics.csv");
  ASSERT_TRUE(table.count("val/action/robot") && table.count("val/world/human")) << "columns missing";
  EXPECT_FALSE(read_metrics_csv(run_dir("unvalidated") + "/metrics.csv").count("val/action/robot"));
  const auto& steps = table.at("step");
  int validated = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    const int64_t step = static_cast<int64_t>(steps[i]);
    const bool due = (step + 1) % 4 == 0 || step + 1 == 6;
    for (const char* column : {"val/action/robot", "val/action/human", "val/world/robot", "val/world/human",
                               "val/pos_mm/robot", "val/rot_deg/human", "val/grip/robot"}) {
      EXPECT_EQ(std::isfinite(table.at(column)[i]), due) << column << " at step " << step;
      if (!due) continue;
      EXPECT_GT(table.at(column)[i], 0) << column;
      EXPECT_EQ(table.at(column)[i], repeat.at(column)[i]) << column << " at step " << step;
    }
    validated += due;
  }
  EXPECT_EQ(validated, 2);  // steps 3 and 5
  // validate_checkpoint on the last checkpoint: the run's own numbers at its last step.
  ValidateOptions v;
  v.checkpoint = a.checkpoint;
  v.samples = 5;
  const auto again_now = validate_checkpoint(v);
  for (const char* column : {"val/action/robot", "val/action/human", "val/world/robot", "val/world/human",
                             "val/pos_mm/robot", "val/rot_deg/human"})
    EXPECT_NEAR(again_now.at(column), table.at(column).back(), 2e-6 * std::abs(table.at(column).back()))
        << column;  // metrics.csv holds 7 significant digits
  v.samples = 7;  // other frames, other numbers
  EXPECT_NE(validate_checkpoint(v).at("val/action/robot"), table.at("val/action/robot").back());

  Config wrong = config("none");
  wrong.apply_override("train.val.data.relabel=" + fs::join(root_, "data"));
  const std::string message = testing::error_of([&] { train(wrong, run_dir("validated_wrong")); });
  EXPECT_NE(message.find("train.val.data.relabel"), std::string::npos) << message;
}

// train.precision=bf16 on the CPU: autocast around the forward, fp32 weights; the first step's
// loss (same weights, same batch) agrees with fp32 to bf16's precision, and training stays finite.
TEST_F(TrainerTest, Bf16AutocastTrainsWithFp32WeightsAndAgreesWithFp32) {
  Config fp32 = config("flow3d");
  fp32.apply_override("train.steps=3");
  Config bf16 = fp32;
  bf16.apply_override("train.precision=bf16");
  TrainResult a = train(fp32, run_dir("fp32"));
  TrainResult b = train(bf16, run_dir("bf16"));
  ASSERT_EQ(a.total_loss.size(), 3u);
  ASSERT_EQ(b.total_loss.size(), 3u);
  EXPECT_NEAR(b.total_loss[0], a.total_loss[0], 0.03 * std::abs(a.total_loss[0]));
  EXPECT_NE(b.total_loss[0], a.total_loss[0]);  // it did run in bf16
  for (double loss : b.total_loss) EXPECT_TRUE(std::isfinite(loss));
  const auto weights = io::load_safetensors(fs::join(b.checkpoint, "weights.safetensors"));
  for (const auto& [name, tensor] : weights) EXPECT_EQ(tensor.scalar_type(), torch::kFloat32) << name;

  Config wrong = config("none");
  wrong.apply_override("train.precision=fp16");
  const std::string message = testing::error_of([&] { train(wrong, run_dir("fp16")); });
  EXPECT_NE(message.find("config key 'train.precision' = fp16 must be fp32 | bf16 | auto"), std::string::npos) << message;
}

// Issue 46: `train ... --out DATASET` exited 0 and replaced the dataset's stats.json. A run
// folder that is a dataset, lies inside one it trains on or holds one is refused, the data kept.
TEST_F(TrainerTest, ARunFolderIsNeverADatasetOrInsideOne) {
  const std::string data = fs::join(root_, "data");
  const bool had_stats = fs::exists(fs::join(data, "stats.json"));
  const std::string stats = had_stats ? fs::read_text(fs::join(data, "stats.json")) : "";
  EXPECT_NE(testing::error_of([&] { train(config("none"), data); }).find("holds a dataset"), std::string::npos);
  EXPECT_NE(testing::error_of([&] { train(config("none"), fs::join(data, "runs/a")); }).find("lies inside the input"),
            std::string::npos);
  EXPECT_EQ(fs::exists(fs::join(data, "stats.json")), had_stats);
  if (had_stats) EXPECT_EQ(fs::read_text(fs::join(data, "stats.json")), stats);
}

// train.shards: the step in two slices side by side trains as the whole batch does (to the
// kernels' rounding), the same bits in every run; a count that does not divide the batch is an
// error naming the key's reason.
TEST_F(TrainerTest, ShardedStepsTrainAsTheWholeBatchAndRepeatExactly) {
  Config whole = config("flow3d");
  whole.apply_overrides({"train.batch.robot=4", "train.batch.human=2", "train.steps=4", "train.diagnostics_every=0",
                         "train.shards=1"});
  Config sharded = whole;
  sharded.apply_override("train.shards=2");
  TrainResult a = train(whole, run_dir("unsharded"));
  TrainResult b = train(sharded, run_dir("sharded"));
  TrainResult c = train(sharded, run_dir("sharded_again"));
  ASSERT_EQ(a.total_loss.size(), 4u);
  ASSERT_EQ(b.total_loss.size(), 4u);
  for (size_t i = 0; i < a.total_loss.size(); ++i) {
    EXPECT_NEAR(b.total_loss[i], a.total_loss[i], 1e-4 * std::abs(a.total_loss[i])) << i;
    EXPECT_EQ(c.total_loss[i], b.total_loss[i]) << i;
  }
  const auto wb = io::load_safetensors(fs::join(b.checkpoint, "weights.safetensors"));
  const auto wc = io::load_safetensors(fs::join(c.checkpoint, "weights.safetensors"));
  for (const auto& [name, tensor] : wb) EXPECT_TRUE(torch::equal(tensor, wc.at(name))) << name;

  Config odd = whole;
  odd.apply_override("train.shards=3");
  const std::string message = testing::error_of([&] { train(odd, run_dir("sharded_3")); });
  EXPECT_NE(message.find("does not split into 3 shards"), std::string::npos) << message;
}

// The world term's share of the encoder gradient scales with model.world.lambda (lambda 0: none).
TEST_F(TrainerTest, TermDiagnosticsScaleWithLambda) {
  std::map<double, double> world_trunk, action_trunk;
  for (const double lambda : {0.0, 1.0, 2.0}) {
    Config c = config("flow3d");
    c.apply_override("train.diagnostics_every=1");
    c.apply_override("train.steps=1");
    c.apply_override("model.world.lambda=" + std::to_string(lambda));
    const std::string dir = run_dir("lambda_" + std::to_string(static_cast<int>(lambda)));
    train(c, dir);
    auto table = read_metrics_csv(dir + "/metrics.csv");
    world_trunk[lambda] = table.at("grad_term/world/trunk")[0];
    action_trunk[lambda] = table.at("grad_term/action/trunk")[0];
  }
  EXPECT_EQ(world_trunk[0.0], 0.0);
  EXPECT_GT(world_trunk[1.0], 0.0);
  EXPECT_NEAR(world_trunk[2.0], 2 * world_trunk[1.0], 1e-6 * world_trunk[1.0]);
  EXPECT_NEAR(action_trunk[2.0], action_trunk[1.0], 1e-6 * action_trunk[1.0]);  // same first step
}

TEST_F(TrainerTest, EveryWorldTargetComesFromItsOwnEpisodeAtTPlusTheHorizon) {
  HumanSource h = human_source();
  const auto& entries = h.entries;
  const auto& specs = h.specs;
  LoaderOptions options = LoaderOptions::from_config(h.config, {"human"});
  options.augment = false;
  EmbodimentSource source("human", entries, specs.at("human"), h.stats, options);

  for (int64_t i : {int64_t(0), source.num_samples() / 2, source.num_samples() - 1}) {
    SampleRef ref = source.locate(i);
    const uint64_t seed = 1234 + i;
    model::EmbodimentBatch batch = source.make_batch({ref}, seed);
    // Direct computation from the sample's own episode.
    Episode episode = io::read_episode(entries[ref.episode].path);
    int64_t t_future = ref.t;
    while (episode.t_ns[t_future] < episode.t_ns[ref.t] + specs.at("human").horizon_ns()) ++t_future;
    EXPECT_EQ(source.future_frame(ref.episode, ref.t), t_future);
    targets::Flow3dOptions fo;
    fo.num_queries = options.world_queries;
    fo.seed = std::mt19937_64(sample_seed(seed, 0))();
    auto expected = targets::compute_flow3d(io::import::tracks_from_episode(episode, "direct"), ref.t, t_future, fo);
    auto flow = batch.world.target.contiguous();  // [1, M, 3]
    for (int64_t m = 0; m < options.world_queries; ++m) {
      for (int c3 = 0; c3 < 3; ++c3) EXPECT_FLOAT_EQ(flow[0][m][c3].item<float>(), expected.flow[3 * m + c3]);
      EXPECT_EQ(batch.world.point_mask[0][m].item<float>() > 0.5f, expected.mask[m] != 0);
    }
    // The ego image is that episode's frame t.
    auto rgb = io::EpisodeReader(entries[ref.episode].path).rgb("ego", ref.t);
    EXPECT_NEAR(batch.ego[0][1][10][20].item<float>(), rgb[(10 * episode.cameras.at("ego").width + 20) * 3 + 1] / 255.0,
                1e-6);
  }
}

// An arm untracked at any frame of a sample's chunk is masked out of the action loss and its
// proprio is 0; everything else is supervised as before.
TEST_F(TrainerTest, UntrackedArmsAreMaskedNotNoise) {
  HumanSource h = human_source();
  const std::string dir = run_dir("tracked_data");
  io::DatasetWriter writer(dir, {"test", true});
  for (const auto& entry : h.entries) {
    Episode episode = io::read_episode(entry.path);
    const int64_t T = episode.length();
    episode.tracked.assign(2 * T, 1);
    for (int64_t t = 0; t < T; ++t) episode.tracked[2 * t] = 0;  // left hand never tracked
    episode.tracked[2 * 2 + 1] = 0;                            // right hand lost at frame 2
    writer.add(episode);
  }
  writer.finish();
  const auto entries = io::Dataset::open(dir).episodes_of("human", "train");
  LoaderOptions options = LoaderOptions::from_config(h.config, {"human"});
  options.augment = false;
  options.world_target.clear();
  EmbodimentSource masked("human", entries, h.specs.at("human"), h.stats, options);
  EmbodimentSource plain("human", h.entries, h.specs.at("human"), h.stats, options);
  const int64_t D = h.specs.at("human").dims(), half = D / 2;
  int right_masked = 0, right_kept = 0;
  for (int64_t t = 0; t < masked.num_samples(); ++t) {
    const SampleRef ref = masked.locate(t);
    auto a = masked.make_batch({ref}, 1), b = plain.make_batch({ref}, 1);
    ASSERT_TRUE(a.action_mask.defined());
    EXPECT_FALSE(b.action_mask.defined());
    EXPECT_EQ(a.action_mask[0].narrow(0, 0, half).sum().item<double>(), 0);
    EXPECT_EQ(a.proprio[0].narrow(0, 0, half).abs().sum().item<double>(), 0);
    const bool spans_lost = ref.t <= 2 && masked.future_frame(ref.episode, ref.t) >= 2;
    EXPECT_EQ(a.action_mask[0].narrow(0, half, half).sum().item<double>(), spans_lost ? 0 : half) << ref.t;
    (spans_lost ? right_masked : right_kept)++;
    if (!spans_lost) {
      EXPECT_TRUE(torch::equal(a.proprio[0].narrow(0, half, half), b.proprio[0].narrow(0, half, half)));
    }
    EXPECT_TRUE(torch::equal(a.actions, b.actions));
  }
  EXPECT_GT(right_masked, 0);
  EXPECT_GT(right_kept, 0);
}

// Augmentation crops the edge-padded image at a random offset (a shift by (shift - dx, shift - dy))
// and moves the flow query pixels by the same offset; with zero jitter the pixel values are the
// frame's own. The expected draws replay the loader's: dx, dy, brightness, contrast, then the
// flow query seed.
TEST_F(TrainerTest, AugmentationShiftsTheImageAndTheFlowQueriesTogether) {
  HumanSource h = human_source();
  const auto& entries = h.entries;
  const auto& specs = h.specs;
  LoaderOptions options = LoaderOptions::from_config(h.config, {"human"});
  options.augment = true;
  options.shift_px = 4;
  options.jitter = 0.0;
  EmbodimentSource source("human", entries, specs.at("human"), h.stats, options);
  int shifted = 0;
  for (int64_t i = 0; i < 6; ++i) {
    SampleRef ref = source.locate(i * (source.num_samples() - 1) / 5);
    const uint64_t seed = 77 + i;
    model::EmbodimentBatch batch = source.make_batch({ref}, seed);
    std::mt19937_64 rng(sample_seed(seed, 0));
    std::uniform_int_distribution<int64_t> shift_draw(0, 2 * options.shift_px);
    std::uniform_real_distribution<double> jitter_draw(1.0, 1.0);
    const int64_t dx = shift_draw(rng), dy = shift_draw(rng);
    jitter_draw(rng);
    jitter_draw(rng);
    const int64_t du = options.shift_px - dx, dv = options.shift_px - dy;
    shifted += du != 0 || dv != 0;

    Episode episode = io::read_episode(entries[ref.episode].path);
    targets::Flow3dOptions fo;
    fo.num_queries = options.world_queries;
    fo.seed = rng();
    auto expected = targets::compute_flow3d(io::import::tracks_from_episode(episode, "direct"), ref.t,
                                            source.future_frame(ref.episode, ref.t), fo);
    auto uv = batch.world.query_uv.contiguous();  // [1, M, 2]
    for (int64_t m = 0; m < options.world_queries; ++m) {
      EXPECT_FLOAT_EQ(uv[0][m][0].item<float>(), expected.query_uv[2 * m] + du) << "sample " << i << " point " << m;
      EXPECT_FLOAT_EQ(uv[0][m][1].item<float>(), expected.query_uv[2 * m + 1] + dv) << "sample " << i << " point " << m;
    }
    const auto& ego = episode.cameras.at("ego");
    const int64_t H = ego.height, W = ego.width;
    const std::vector<uint8_t> frame = io::EpisodeReader(entries[ref.episode].path).rgb("ego", ref.t);  // [H, W, 3]
    auto image = batch.ego.contiguous();  // [1, 3, H, W]
    for (int64_t y : {int64_t(0), int64_t(3), H / 2, H - 1}) {
      for (int64_t x : {int64_t(0), int64_t(2), W / 2, W - 1}) {
        const int64_t sy = std::clamp<int64_t>(y - dv, 0, H - 1), sx = std::clamp<int64_t>(x - du, 0, W - 1);
        for (int64_t ch = 0; ch < 3; ++ch) {
          EXPECT_NEAR(image[0][ch][y][x].item<float>(), frame[(sy * W + sx) * 3 + ch] / 255.0, 1e-6)
              << "sample " << i << " pixel " << y << "," << x << " shift " << du << "," << dv;
        }
      }
    }
  }
  EXPECT_GE(shifted, 3);
}

TEST_F(TrainerTest, CheckpointRoundTripGivesIdenticalActionsAndBadCheckpointsFailClearly) {
  TrainResult run = train(config("none"), run_dir("policy"));
  auto episode = io::read_episode(io::Dataset::open(fs::join(root_, "data")).episodes_of("robot")[0].path);
  const auto& ego = episode.cameras.at("ego");
  policy::Observation obs;
  obs.embodiment = "robot";
  obs.ego = {ego.rgb.data(), ego.height, ego.width};
  const auto& wl = episode.cameras.at("wrist_left");
  const auto& wr = episode.cameras.at("wrist_right");
  obs.wrist = {{wl.rgb.data(), wl.height, wl.width}, {wr.rgb.data(), wr.height, wr.width}};
  obs.proprio.assign(14, 0.1f);
  policy::PolicyOptions po;
  po.seed = 5;
  auto a = policy::Policy::load(run.checkpoint, po).act(obs);
  auto b = policy::Policy::load(run.checkpoint, po).act(obs);
  ASSERT_EQ(a.values.size(), b.values.size());
  EXPECT_EQ(a.values, b.values);

  // A truncated weights file names the file.
  std::string broken = run_dir("broken");
  stdfs::copy(run_dir("policy"), broken, stdfs::copy_options::recursive);
  std::string latest = run::latest_checkpoint(broken);
  stdfs::resize_file(latest + "/weights.safetensors", 100);
  try {
    resume(broken);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("weights.safetensors"), std::string::npos) << e.what();
  }
  // A checkpoint of another model size is refused with the tensor named.
  Config other = Config::load(run::latest_checkpoint(run_dir("policy")) + "/config.yaml");
  other.apply_override("model.trunk.width=48");
  other.save(run::latest_checkpoint(run_dir("policy")) + "/config.yaml");
  try {
    policy::Policy::load(run::latest_checkpoint(run_dir("policy")));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("shape"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace egowam::train

namespace egowam::train {
namespace {

// The sampled-chunk errors of validation (val/pos_mm, val/rot_deg, val/grip): the demonstrated
// chunk itself, normalised, scores ~0; moving the right arm's x, yaw and gripper by 0.1 in
// normalised units scores 0.1 of half their quantile ranges, in mm, degrees and closure.
TEST_F(TrainerTest, ChunkErrorsMeasureSampledChunksInPhysicalUnits) {
  Config c = config("none");
  auto dataset = io::Dataset::open(fs::join(root_, "data"));
  auto entries = dataset.episodes_of("robot", "train");
  auto specs = data::chunk_specs_for(c, {"robot"});
  std::vector<data::EpisodeSource> sources;
  for (const auto& e : entries) sources.push_back({e.path, "robot", [p = e.path] { return io::read_episode(p, {false, false}); }});
  const auto stats = data::compute_stats(sources, specs, data::StatsOptions{}, "test");
  EmbodimentSource source("robot", entries, specs.at("robot"), stats, LoaderOptions::from_config(c, {"robot"}));
  std::vector<SampleRef> refs;
  for (int64_t i = 0; i < source.num_samples(); i += 5) refs.push_back(source.locate(i));
  const auto batch = source.make_batch(refs, 3);
  const int64_t B = static_cast<int64_t>(refs.size()), k = source.spec().k, D = source.spec().dims();
  const ChunkErrors exact = chunk_errors(source, refs, batch.actions, batch.action_mask);
  ASSERT_EQ(exact.count, B * k * 2);
  EXPECT_LT(exact.pos_mm(), 0.05);
  EXPECT_LT(exact.rot_deg(), 0.05);
  EXPECT_LT(exact.grip_mean(), 1e-4);

  const auto& range = stats.at("robot", "action");
  const int64_t x = D / 2, yaw = D / 2 + 3, grip = D - 1;  // the right arm's (ypr layout)
  for (int64_t d : {x, yaw, grip}) ASSERT_FALSE(range.is_degenerate(d)) << d;
  auto moved = batch.actions.clone();
  for (int64_t d : {x, yaw, grip}) moved.select(2, d) += 0.1;
  auto right_only = torch::ones({B, D});
  right_only.slice(1, 0, D / 2).zero_();
  const ChunkErrors e = chunk_errors(source, refs, moved, right_only);
  ASSERT_EQ(e.count, B * k);
  auto half_range = [&](int64_t d) { return 0.1 * (range.q99[d] - range.q01[d]) / 2; };
  EXPECT_NEAR(e.pos_mm(), 1000 * half_range(x), 0.02 * 1000 * half_range(x));
  EXPECT_GT(e.holding_count, 0);  // the tiny demos close the gripper part of the time
  EXPECT_LT(e.holding_count, e.count);
  EXPECT_EQ(e.holding_count % k, 0);  // whole chunks
  EXPECT_NEAR(e.holding_pos_mm(), 1000 * half_range(x), 0.02 * 1000 * half_range(x));
  EXPECT_NEAR(e.rot_deg(), half_range(yaw) * 180 / M_PI, 0.02 * half_range(yaw) * 180 / M_PI);
  EXPECT_NEAR(e.grip_mean(), half_range(grip), 0.02 * half_range(grip));
  EXPECT_TRUE(std::isnan(chunk_errors(source, refs, moved, torch::zeros({B, D})).pos_mm()));
  EXPECT_THROW(chunk_errors(source, refs, moved.slice(1, 0, k - 1), right_only), Error);

  // rot6d: an arm the mask leaves out is not decoded, whatever the model put there.
  c.apply_override("data.rotation=rot6d");
  const auto specs6 = data::chunk_specs_for(c, {"robot"});
  const auto stats6 = data::compute_stats(sources, specs6, data::StatsOptions{}, "test");
  EmbodimentSource source6("robot", entries, specs6.at("robot"), stats6, LoaderOptions::from_config(c, {"robot"}));
  const auto batch6 = source6.make_batch(refs, 3);
  const int64_t D6 = source6.spec().dims();
  auto garbage_left = batch6.actions.clone();
  garbage_left.slice(2, 0, D6 / 2).fill_(std::nan(""));
  auto right6 = torch::ones({B, D6});
  right6.slice(1, 0, D6 / 2).zero_();
  const ChunkErrors e6 = chunk_errors(source6, refs, garbage_left, right6);
  EXPECT_EQ(e6.count, B * k);
  EXPECT_LT(e6.pos_mm(), 0.05);
  EXPECT_THROW(chunk_errors(source6, refs, garbage_left, torch::ones({B, D6})), Error);
}

// Cached (pixel/dino) targets: each sample gets the row of its own episode and frame.
TEST_F(TrainerTest, CachedTargetsAreTheRowsOfEachSamplesEpisodeAndFrame) {
  Config c = config("dino");
  auto dataset = io::Dataset::open(fs::join(root_, "data"));
  auto entries = dataset.episodes_of("robot", "train");
  auto specs = data::chunk_specs_for(c, {"robot"});
  // A cache whose features encode (episode, t) so rows can be recognised.
  for (size_t e = 0; e < entries.size(); ++e) {
    Episode episode = io::read_episode(entries[e].path, {false, false});
    targets::EpisodeTargets cache;
    cache.kind = "dino";
    targets::target_timesteps(episode.t_ns, specs.at("robot").horizon_s, &cache.t, &cache.t_future);
    const int64_t V = static_cast<int64_t>(cache.t.size()), P = 4, D = 3;
    targets::TargetArray features{{V, P, D}, std::vector<float>(V * P * D)};
    for (int64_t v = 0; v < V; ++v) {
      for (int64_t i = 0; i < P * D; ++i) features.values[v * P * D + i] = float(100 * e + cache.t[v]);
    }
    cache.arrays["features"] = features;
    nlohmann::json version = {{"kind", "dino"}, {"horizon_s", specs.at("robot").horizon_s}};
    targets::write_target_cache(targets::cache_path(entries[e].dataset_dir, "dino", entries[e].file), cache,
                                version.dump());
  }
  std::vector<data::EpisodeSource> sources;
  for (const auto& e : entries) sources.push_back({e.path, "robot", [p = e.path] { return io::read_episode(p, {false, false}); }});
  auto stats = data::compute_stats(sources, specs, data::StatsOptions{}, "test");
  LoaderOptions options = LoaderOptions::from_config(c, {"robot"});
  EmbodimentSource source("robot", entries, specs.at("robot"), stats, options);
  std::vector<SampleRef> refs;
  for (int64_t i = 0; i < source.num_samples(); i += 7) refs.push_back(source.locate(i));
  auto batch = source.make_batch(refs, 3);
  ASSERT_EQ(batch.world.target.sizes(), (std::vector<int64_t>{int64_t(refs.size()), 4, 3}));
  for (size_t b = 0; b < refs.size(); ++b) {
    EXPECT_FLOAT_EQ(batch.world.target[b][2][1].item<float>(), float(100 * refs[b].episode + refs[b].t));
    EXPECT_EQ(batch.world.valid[b].item<float>(), 1.0f);
  }
  // The cached target is the unshifted frame's: the augmentation's shift leaves the ego image
  // alone (train.augment.shift_cached_targets: false), unless asked to shift it.
  LoaderOptions shifting = options;
  EXPECT_FALSE(shifting.shift_cached_targets);  // the presets' setting
  shifting.augment = true;
  shifting.shift_px = 4;
  shifting.jitter = 0.0;
  auto unshifted = EmbodimentSource("robot", entries, specs.at("robot"), stats, shifting).make_batch(refs, 3);
  shifting.shift_cached_targets = true;
  auto shifted = EmbodimentSource("robot", entries, specs.at("robot"), stats, shifting).make_batch(refs, 3);
  int moved = 0;
  for (size_t b = 0; b < refs.size(); ++b) {
    const std::vector<uint8_t> frame = io::EpisodeReader(entries[refs[b].episode].path).rgb("ego", refs[b].t);
    const auto own = torch::from_blob(const_cast<uint8_t*>(frame.data()), {unshifted.ego.size(2), unshifted.ego.size(3), 3},
                                      torch::kUInt8)
                         .permute({2, 0, 1})
                         .to(torch::kFloat) / 255.0;
    EXPECT_LT((unshifted.ego[b] - own).abs().max().item<float>(), 1e-6) << "sample " << b;
    moved += (shifted.ego[b] - own).abs().max().item<float>() > 1e-6;
  }
  EXPECT_GE(moved, 1);
  // A cache made for another horizon is refused.
  Config other = c;
  other.apply_override("data.horizon_s.robot=1.2");
  auto other_specs = data::chunk_specs_for(other, {"robot"});
  EXPECT_THROW(EmbodimentSource("robot", entries, other_specs.at("robot"), stats, options), Error);
  // Issue 15, finding 5: a cache made with other encoder weights than the config names now
  // is refused, naming the file and the field that changed.
  LoaderOptions current = options;
  current.cache_versions["robot"] =
      nlohmann::json{{"kind", "dino"}, {"horizon_s", specs.at("robot").horizon_s}, {"encoder_hash", "feedbeef"}}.dump();
  try {
    EmbodimentSource("robot", entries, specs.at("robot"), stats, current);
    FAIL() << "expected a stale-cache error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("stale dino target cache"), std::string::npos) << message;
    EXPECT_NE(message.find("encoder_hash (none) -> \"feedbeef\""), std::string::npos) << message;
    EXPECT_NE(message.find(".h5"), std::string::npos) << message;
  }
  std::filesystem::remove_all(fs::join(fs::join(root_, "data"), "targets"));
}

}  // namespace
}  // namespace egowam::train
