#include "egowam/pipeline/study.h"

#include <gtest/gtest.h>

#include "egowam/core/config.h"
#include "egowam/train/run_dir.h"
#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <set>

#include <unistd.h>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "pipeline/study/jobs.h"
#include "pipeline/study/plan.h"

namespace egowam::pipeline {
namespace {

namespace stdfs = std::filesystem;

// The smoke study end to end: collect, pretrain, prepare, train every core arm, evaluate,
// report; then a rerun that finds every stage complete.
TEST(Study, SmokePresetRunsThePipelineAndResumesWithoutRedoingStages) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_study_test_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  StudyOptions options;
  options.preset = "smoke";
  options.out = dir;
  StudyResult first = run_study(options);

  std::string report = fs::read_text(first.report);
  for (const auto& arm : study_arms("core")) {
    for (const char* split : {"id", "ood"}) {
      // A table row per arm and split, with numbers in every column.
      std::regex row("\\| " + std::regex_replace(arm.label, std::regex("[+()]"), "\\$&") + " \\| " + split +
                     " \\| [0-9]+/[0-9]+ = [0-9.]+ \\| [0-9.]+ \\| \\[[0-9.]+, [0-9.]+\\] \\| [0-9.]+ \\| \\[[0-9.]+, [0-9.]+\\] \\|");
      EXPECT_TRUE(std::regex_search(report, row)) << arm.label << " " << split << "\n" << report;
    }
  }
  for (const char* figure : {"score.png", "success.png", "action_loss.png"}) {
    cv::Mat image = cv::imread(fs::join(fs::join(dir, "figures"), figure));
    EXPECT_FALSE(image.empty()) << figure;
  }
  EXPECT_NE(report.find("## Findings"), std::string::npos);
  EXPECT_NE(report.find("Object placement ranges: 1.00 of the task's"), std::string::npos) << report;
  EXPECT_NE(report.find("3D flow strongest ID (among the wild co-trained arms): "), std::string::npos) << report;
  // The machinery control, the second training seeds and the transfer diagnostics.
  EXPECT_NE(report.find("id (control, not a paper finding): co-training with relabelled robot data"), std::string::npos)
      << report;
  EXPECT_NE(report.find("## Training seeds"), std::string::npos) << report;
  EXPECT_TRUE(std::regex_search(report, std::regex("\\| BC \\(robot only\\) \\| id \\| [0-9]+/[0-9]+, [0-9]+/[0-9]+ \\| ")))
      << report;
  EXPECT_NE(report.find("## Transfer diagnostics"), std::string::npos) << report;
  EXPECT_TRUE(std::regex_search(report, std::regex("\\| BC \\+ relabelled robot \\(control\\) \\| trunk \\| [0-9.]+ \\| -?[0-9.]+ \\| [0-9]+ \\|")))
      << report;
  // How far the episodes got: every arm's episodes of every split, counted once by stage.
  EXPECT_NE(report.find("## How far the episodes got"), std::string::npos) << report;
  for (const auto& arm : study_arms("core")) {
    std::smatch m;
    const std::regex row("\\| " + std::regex_replace(arm.label, std::regex("[+()]"), "\\$&") +
                         " \\| all splits \\| ([0-9]+) \\| ([0-9]+) \\| ([0-9]+) \\| ([0-9]+) \\| ");
    ASSERT_TRUE(std::regex_search(report, m, row)) << arm.label << "\n" << report;
    EXPECT_EQ(std::stoi(m[1]) + std::stoi(m[2]) + std::stoi(m[3]) + std::stoi(m[4]), 3) << arm.label;  // 1 per split
  }
  for (const char* figure : {"grad_cos.png", "grad_ratio.png"})
    EXPECT_FALSE(cv::imread(fs::join(fs::join(dir, "figures"), figure)).empty()) << figure;
  // Compute: a timed row for every stage that ran, in the order it ran.
  for (const char* stage : {"| collect robot | ", "| collect human_wild | ", "| pretrain vae | ", "| pretrain dino | ",
                            "| prepare robot | ", "| train bc_robot | ", "| eval bc_robot/id | ", "| train wam_flow3d_unaligned | ",
                            "| analyse wam_flow3d_unaligned | "})
    EXPECT_NE(report.find(stage), std::string::npos) << stage << "\n" << report;
  EXPECT_LT(report.find("| collect robot | "), report.find("| train bc_robot | "));
  const std::string timings = fs::read_text(fs::join(dir, "timings.json"));
  // Inside the models: embeddings of every co-trained arm, world samples of every WAM arm.
  for (const auto& arm : study_arms("core")) {
    if (!arm.human.empty()) {
      cv::Mat image = cv::imread(fs::join(dir, "figures/embed_" + arm.name + ".png"));
      EXPECT_FALSE(image.empty()) << arm.name;
      std::regex row("\\| " + std::regex_replace(arm.label, std::regex("[+()]"), "\\$&") +
                     " \\| [0-9]+ \\| [01]\\.[0-9]{3} \\| [0-9]\\.[0-9]{3} \\|");
      EXPECT_TRUE(std::regex_search(report, row)) << arm.label << "\n" << report;
    }
    if (arm.head != "none") {
      cv::Mat image = cv::imread(fs::join(dir, "figures/world_" + arm.name + ".png"));
      EXPECT_FALSE(image.empty()) << arm.name;
      EXPECT_GE(image.cols, 64 * 3) << arm.name;
    }
  }

  // The rerun reuses every stage: no checkpoint, cache or summary is rewritten.
  auto stamp = [&](const std::string& path) { return stdfs::last_write_time(fs::join(dir, path)); };
  const auto summary_time = stamp("eval/wam_flow3d_wild_id/summary.json");
  const auto manifest_time = stamp("data/robot/manifest.json");
  const auto vae_time = stamp("encoders/vae.safetensors");
  const auto latest_time = stamp("runs/bc_robot/checkpoints/latest");
  StudyResult second = run_study(options);
  EXPECT_EQ(stamp("eval/wam_flow3d_wild_id/summary.json"), summary_time);
  EXPECT_EQ(stamp("data/robot/manifest.json"), manifest_time);
  EXPECT_EQ(stamp("encoders/vae.safetensors"), vae_time);
  EXPECT_EQ(stamp("runs/bc_robot/checkpoints/latest"), latest_time);
  // The same numbers: the rerun's results table is the first run's, row for row.
  auto table = [](const std::string& md) {
    const size_t begin = md.find("| arm | split |");
    return md.substr(begin, md.find("![score]") - begin);
  };
  EXPECT_EQ(table(fs::read_text(second.report)), table(report));
  EXPECT_EQ(fs::read_text(fs::join(dir, "timings.json")), timings);  // nothing ran, nothing added

  // More evaluation episodes: every split is evaluated anew, nothing is retrained.
  options.overrides = {"study.eval_episodes=2"};
  run_study(options);
  auto episodes_of = [&](const std::string& path) {
    return nlohmann::json::parse(fs::read_text(fs::join(dir, path)))["episodes"].get<int>();
  };
  EXPECT_EQ(episodes_of("eval/bc_robot_id/summary.json"), 2);
  EXPECT_EQ(episodes_of("eval/wam_flow3d_unaligned_ood/summary.json"), 2);
  EXPECT_EQ(stamp("runs/bc_robot/checkpoints/latest"), latest_time);

  // Issue 15, finding 4: other training settings retrain every arm (never resume a run made
  // under other settings), re-evaluate it, and the report states the steps the runs hold.
  const int64_t steps = Config::load(fs::join(dir, "runs/bc_robot/config.yaml")).get<int64_t>("train.steps") + 2;
  options.overrides = {"study.eval_episodes=2", "train.steps=" + std::to_string(steps)};
  const auto eval_time = stamp("eval/bc_robot_id/summary.json");
  StudyResult third = run_study(options);
  for (const auto& arm : study_arms("core")) EXPECT_EQ(train::latest_step(fs::join(dir, "runs/" + arm.name)), steps) << arm.name;
  EXPECT_NE(stamp("eval/bc_robot_id/summary.json"), eval_time);
  EXPECT_NE(fs::read_text(third.report).find("Training: " + std::to_string(steps) + " steps per arm,"), std::string::npos);
  stdfs::remove_all(dir);
}

// Which datasets get which cached targets: an arm's kind on its own data and the robot's; the
// Pixel-PT pretraining's pixel on the robot's and every human regime's, never on the relabel
// control's (its embodiment has no horizon in the presets: preparing it failed `--arms all`).
TEST(Study, TargetsArePreparedOnlyWhereSomethingTrainsOnThem) {
  using Kinds = std::set<std::string>;
  const auto pt = study::target_needs(study_arms("bc_relabel,wam_pixelpt_wild"));
  EXPECT_EQ(pt.size(), 2u);
  EXPECT_EQ(pt.at(""), Kinds{"pixel"});
  EXPECT_EQ(pt.at("wild"), Kinds{"pixel"});
  const auto all = study::target_needs(study_arms("all"));
  EXPECT_EQ(all.count("relabel"), 0u);
  EXPECT_EQ(all.at(""), (Kinds{"dino", "pixel"}));
  EXPECT_EQ(all.at("indomain"), (Kinds{"dino", "pixel"}));
  EXPECT_EQ(all.at("steady"), Kinds{"pixel"});  // Pixel-PT's pretraining reads it
  const auto core = study::target_needs(study_arms("core"));
  EXPECT_EQ(core.at("wild"), (Kinds{"dino", "pixel"}));
  EXPECT_EQ(core.count("unaligned"), 0u);  // 3D flow comes from the tracks, cached by no one
  EXPECT_EQ(core.count("relabel"), 0u);
  EXPECT_TRUE(study::target_needs(study_arms("bc_robot,bc_wild")).empty());
}

// --jobs 2: the stages after collection as processes of the egowam binary, side by side; a
// world-target arm's training waits for the prepare stage, and a rerun starts none.
TEST(Study, JobsRunStagesSideBySideAfterWhatTheyRead) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_study_jobs_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  StudyOptions options;
  options.preset = "smoke";
  options.out = dir;
  options.arms = "bc_robot,wam_pixel_wild";
  options.jobs = 2;
  options.program = EGOWAM_BINARY;
  StudyResult first = run_study(options);
  const std::string report = fs::read_text(first.report);
  for (const char* row : {"| BC (robot only) | id | ", "| WAM-Pixel + wild human | ood | "})
    EXPECT_NE(report.find(row), std::string::npos) << row << "\n" << report;
  EXPECT_NE(report.find("side by side, 2 at a time with"), std::string::npos) << report;
  EXPECT_NE(report.find("## Held-out losses"), std::string::npos) << report;
  EXPECT_FALSE(cv::imread(fs::join(dir, "figures/schedule.png")).empty());
  const auto schedule = nlohmann::json::parse(fs::read_text(fs::join(dir, "schedule.json")));
  std::map<std::string, std::pair<double, double>> span;
  for (const auto& s : schedule["stages"]) {
    EXPECT_EQ(s["status"], "done") << s.dump();
    span[s["stage"]] = {s["start_s"].get<double>(), s["end_s"].get<double>()};
    EXPECT_TRUE(fs::exists(fs::join(dir, "logs/" + study::stage_log_name(s["stage"])))) << s.dump();
  }
  for (const char* stage : {"prepare", "train bc_robot", "train wam_pixel_wild", "eval wam_pixel_wild/id"})
    ASSERT_TRUE(span.count(stage)) << stage << " " << schedule.dump();
  EXPECT_GE(span["train wam_pixel_wild"].first, span["prepare"].second);
  EXPECT_GE(span["eval wam_pixel_wild/id"].first, span["train wam_pixel_wild"].second);
  // Every stage ran once: the stage processes recorded their own times.
  const std::string timings = fs::read_text(fs::join(dir, "timings.json"));
  for (const char* stage : {"\"train bc_robot\"", "\"eval bc_robot/id\"", "\"pretrain vae\""}) {
    const size_t at = timings.find(stage);
    EXPECT_NE(at, std::string::npos) << stage;
    EXPECT_EQ(timings.find(stage, at + 1), std::string::npos) << stage << " twice";
  }
  const std::string schedule_text = fs::read_text(fs::join(dir, "schedule.json"));
  run_study(options);
  EXPECT_EQ(fs::read_text(fs::join(dir, "timings.json")), timings);
  // Nothing to do: no stage process, and the schedule stays the one of the run that did the work.
  EXPECT_EQ(fs::read_text(fs::join(dir, "schedule.json")), schedule_text);
  stdfs::remove_all(dir);
}

}  // namespace
}  // namespace egowam::pipeline
