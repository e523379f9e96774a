#include "egowam/pipeline/study.h"

#include <gtest/gtest.h>

#include "egowam/core/config.h"
#include "egowam/run/run_dir.h"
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

std::string escaped(const std::string& label) { return std::regex_replace(label, std::regex("[+().]"), "\\$&"); }

// The smoke study end to end: collect, train every core arm on its training seeds, evaluate
// each arm x seed (and the blind arms), report the paired effects; then a rerun that finds every
// stage complete.
TEST(Study, SmokePresetRunsThePipelineAndResumesWithoutRedoingStages) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_study_test_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  StudyOptions options;
  options.preset = "smoke";
  options.out = dir;
  StudyResult first = run_study(options);

  std::string report = fs::read_text(first.report);
  for (const auto& arm : study_arms("core")) {
    const int seeds = arm.control ? 1 : 2;  // configs/study/smoke.yaml: seeds 2, control_seeds 1
    for (const char* split : {"id", "wide"}) {
      // A row per arm and split: each seed's successes, the mean and its interval over seeds.
      std::regex row("\\| " + escaped(arm.label) + " \\| " + split + " \\| " + std::to_string(seeds) +
                     " x 1 \\| [0-9]/1" + (seeds == 2 ? ", [0-9]/1" : "") + " \\| [0-9.]+ \\| \\[[0-9.]+, [0-9.]+\\] \\|");
      EXPECT_TRUE(std::regex_search(report, row)) << arm.label << " " << split << "\n" << report;
    }
  }
  for (const char* figure : {"score.png", "success.png", "effects.png", "action_loss.png"}) {
    cv::Mat image = cv::imread(fs::join(fs::join(dir, "figures"), figure));
    EXPECT_FALSE(image.empty()) << figure;
  }
  // The paired effects over seeds: the primary, the controls' factors, Holm, the claims, the MDE.
  EXPECT_NE(report.find("**Primary:** WAM-3D-Flow + wild human minus BC + wild human on id, success "), std::string::npos)
      << report;
  EXPECT_NE(report.find("Minimum detectable effect of this run (80 % power, 5 % two-sided, paired t over 2 seeds)"),
            std::string::npos) << report;
  EXPECT_TRUE(std::regex_search(
      report, std::regex("\\| WAM-3D-Flow \\+ wild human, world channel only \\| WAM-3D-Flow \\(robot only\\) \\| wild "
                         "human data through the world head only \\(human action weight 0\\) \\| id \\| 1 x 1 "
                         "\\(episodes\\)")))
      << report;
  EXPECT_NE(report.find("| robot batch = the co-trained arms' robot + human batch | wide | "), std::string::npos) << report;
  EXPECT_NE(report.find("## The paper's claims"), std::string::npos) << report;
  EXPECT_NE(report.find("| WAM-3D-Flow co-trained with wild human data beats BC co-trained with it | id | "),
            std::string::npos) << report;
  EXPECT_NE(report.find("aligned-data ceiling"), std::string::npos) << report;
  EXPECT_EQ(report.find("non-overlapping"), std::string::npos) << report;  // the old rule is gone
  // Blind: the same checkpoints with black images, seed 0 of the blind arms.
  EXPECT_NE(report.find("## Blind baseline"), std::string::npos) << report;
  EXPECT_TRUE(std::regex_search(report, std::regex("\\| BC \\(robot only\\) \\| wide \\| 1 x 1 \\| [0-9.]+ \\| [0-9.]+ \\| ")))
      << report;
  const auto blind = nlohmann::json::parse(fs::read_text(fs::join(dir, "eval/wam_flow3d_wild_id_blind/summary.json")));
  EXPECT_TRUE(blind["options"]["blind"].get<bool>());
  EXPECT_FALSE(fs::exists(fs::join(dir, "eval/wam_flow3d_wild_s1_id_blind")));  // study.blind_seeds: 1
  EXPECT_NE(report.find("Object placement ranges (of the task's): robot data 1.00"), std::string::npos) << report;
  // The transfer diagnostics.
  EXPECT_NE(report.find("## Transfer diagnostics"), std::string::npos) << report;
  EXPECT_TRUE(std::regex_search(report, std::regex("\\| BC \\+ more robot demos as a 2nd embodiment \\(aligned-data "
                                                   "ceiling\\) \\| trunk \\| [0-9.]+ \\| -?[0-9.]+ \\| [0-9]+ \\|")))
      << report;
  // How far the episodes got: every seed's episodes of every split, counted once by stage.
  EXPECT_NE(report.find("## How far the episodes got"), std::string::npos) << report;
  for (const auto& arm : study_arms("core")) {
    std::smatch m;
    const std::regex row("\\| " + escaped(arm.label) + " \\| all splits \\| ([0-9]+) \\| ([0-9]+) \\| ([0-9]+) \\| ([0-9]+) \\| ");
    ASSERT_TRUE(std::regex_search(report, m, row)) << arm.label << "\n" << report;
    EXPECT_EQ(std::stoi(m[1]) + std::stoi(m[2]) + std::stoi(m[3]) + std::stoi(m[4]), arm.control ? 2 : 4) << arm.label;
  }
  for (const char* figure : {"grad_cos.png", "grad_ratio.png"})
    EXPECT_FALSE(cv::imread(fs::join(fs::join(dir, "figures"), figure)).empty()) << figure;
  // Compute: a timed row for every stage that ran, in the order it ran.
  for (const char* stage : {"| collect robot | ", "| collect human_wild | ", "| train bc_robot | ", "| eval bc_robot/id | ",
                            "| train wam_flow3d_wild_s1 | ", "| eval bc_robot/wide/blind | ", "| analyse wam_flow3d_wild | "})
    EXPECT_NE(report.find(stage), std::string::npos) << stage << "\n" << report;
  EXPECT_LT(report.find("| collect robot | "), report.find("| train bc_robot | "));
  const std::string timings = fs::read_text(fs::join(dir, "timings.json"));
  // Inside the models: embeddings of every co-trained arm, world samples of every WAM arm.
  for (const auto& arm : study_arms("core")) {
    if (!arm.human.empty()) {
      cv::Mat image = cv::imread(fs::join(dir, "figures/embed_" + arm.name + ".png"));
      EXPECT_FALSE(image.empty()) << arm.name;
      std::regex row("\\| " + escaped(arm.label) + " \\| [0-9]+ \\| [01]\\.[0-9]{3} \\| [0-9]\\.[0-9]{3} \\|");
      EXPECT_TRUE(std::regex_search(report, row)) << arm.label << "\n" << report;
    }
    if (arm.head != "none") {
      cv::Mat image = cv::imread(fs::join(dir, "figures/world_" + arm.name + ".png"));
      EXPECT_FALSE(image.empty()) << arm.name;
      EXPECT_GE(image.cols, 64 * 3) << arm.name;
      // Each head's shuffled-token gap on held-out frames, with its interval.
      std::regex gap("- " + escaped(arm.label) + ": MSE [-0-9.e]+; held-out variance explained (human|robot) -?[0-9.]+ \\([0-9]+ "
                     "frames; shuffled-token gap [-+][0-9.]+ \\[[-+][0-9.]+, [-+][0-9.]+\\](; by part:[^)]*)?\\)");
      EXPECT_TRUE(std::regex_search(report, gap)) << arm.label << "\n" << report;
      // 3D flow on tracks that record parts: explained variance by part, the static scene's at least.
      if (arm.head == "flow3d") {
        std::regex parts("- " + escaped(arm.label) + ": [^\\n]*; by part: [^\\n]*static (-?[0-9.]+|no motion, MSE [-0-9.e]+) "
                         "\\([0-9]+ points\\)");
        EXPECT_TRUE(std::regex_search(report, parts)) << arm.label << "\n" << report;
      }
    }
  }

  // The rerun reuses every stage: no checkpoint, cache or summary is rewritten.
  auto stamp = [&](const std::string& path) { return stdfs::last_write_time(fs::join(dir, path)); };
  const auto summary_time = stamp("eval/wam_flow3d_wild_s1_id/summary.json");
  const auto manifest_time = stamp("data/robot/manifest.json");
  const auto latest_time = stamp("runs/bc_robot/checkpoints/latest");
  StudyResult second = run_study(options);
  EXPECT_EQ(stamp("eval/wam_flow3d_wild_s1_id/summary.json"), summary_time);
  EXPECT_EQ(stamp("data/robot/manifest.json"), manifest_time);
  EXPECT_EQ(stamp("runs/bc_robot/checkpoints/latest"), latest_time);
  // The same numbers: the rerun's effects and tables are the first run's, row for row.
  auto table = [](const std::string& md) {
    const size_t begin = md.find("## Effects");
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
  EXPECT_EQ(episodes_of("eval/wam_flow3d_wild_world_wide/summary.json"), 2);
  EXPECT_EQ(episodes_of("eval/bc_robot_wide_blind/summary.json"), 2);
  EXPECT_EQ(stamp("runs/bc_robot/checkpoints/latest"), latest_time);

  // Issue 15, finding 4: other training settings retrain every arm (never resume a run made
  // under other settings), re-evaluate it, and the report states the steps the runs hold.
  const int64_t steps = Config::load(fs::join(dir, "runs/bc_robot/config.yaml")).get<int64_t>("train.steps") + 2;
  options.overrides = {"study.eval_episodes=2", "train.steps=" + std::to_string(steps)};
  const auto eval_time = stamp("eval/bc_robot_id/summary.json");
  StudyResult third = run_study(options);
  for (const auto& arm : seed_instances(study_arms("core"), 2, 1))
    EXPECT_EQ(run::latest_step(fs::join(dir, "runs/" + arm.name)), steps) << arm.name;
  EXPECT_NE(stamp("eval/bc_robot_id/summary.json"), eval_time);
  EXPECT_NE(fs::read_text(third.report).find(std::to_string(steps) + " steps per arm;"), std::string::npos);
  stdfs::remove_all(dir);
}

// The pilot: the primary's two arms on the pilot's seeds, calibration episodes only, its sizing
// table; the study after it trains none of those runs again.
TEST(Study, PilotSizesTheStudyOnCalibrationSeedsAndItsRunsAreTheStudys) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_study_pilot_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  StudyOptions options;
  options.preset = "smoke";
  options.out = dir;
  options.pilot = true;
  const StudyResult pilot = run_study(options);
  EXPECT_EQ(stdfs::path(pilot.report).filename(), "pilot.md");
  const std::string md = fs::read_text(pilot.report);
  EXPECT_TRUE(std::regex_search(md, std::regex("\\| WAM-3D-Flow \\+ wild human \\| 2 x 2 \\| [0-9.]+ \\| [0-9.]+ \\| ")))
      << md;
  EXPECT_NE(md.find("| 0.10 |"), std::string::npos) << md;
  const auto j = nlohmann::json::parse(fs::read_text(fs::join(dir, "pilot.json")));
  EXPECT_EQ(j["split"], "calib");
  EXPECT_EQ(j["arms"]["bc_wild"]["seeds"].get<int>(), 2);
  EXPECT_EQ(j["arms"]["bc_wild"]["episodes"].get<int>(), 2);
  EXPECT_EQ(j["sizing"].size(), 24u);
  // Calibration seeds only: the evaluations are eval/<arm>_calib, from seed 8000000, each training
  // seed on its own block (2 episodes each here), the same block for both arms.
  EXPECT_NE(fs::read_text(fs::join(dir, "eval/bc_wild_calib/episodes.csv")).find("\n8000000,"), std::string::npos);
  for (const char* arm : {"bc_wild_s1", "wam_flow3d_wild_s1"}) {
    const std::string csv = fs::read_text(fs::join(dir, std::string("eval/") + arm + "_calib/episodes.csv"));
    EXPECT_NE(csv.find("\n8000002,"), std::string::npos) << arm << "\n" << csv;
    EXPECT_EQ(csv.find("\n8000000,"), std::string::npos) << arm << "\n" << csv;
  }
  EXPECT_FALSE(fs::exists(fs::join(dir, "eval/bc_wild_id")));
  EXPECT_FALSE(fs::exists(fs::join(dir, "runs/bc_robot")));
  // The study that follows trains none of the pilot's runs again.
  const auto latest = stdfs::last_write_time(fs::join(dir, "runs/wam_flow3d_wild_s1/checkpoints/latest"));
  options.pilot = false;
  options.arms = "bc_wild,wam_flow3d_wild";
  const StudyResult study = run_study(options);
  EXPECT_EQ(stdfs::last_write_time(fs::join(dir, "runs/wam_flow3d_wild_s1/checkpoints/latest")), latest);
  EXPECT_NE(fs::read_text(study.report).find("**Primary:**"), std::string::npos);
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
  const auto heads = study::target_needs(study_arms("heads"));
  EXPECT_EQ(heads.at("wild"), (Kinds{"dino", "pixel"}));
  EXPECT_EQ(heads.at(""), (Kinds{"dino", "pixel"}));  // the robot-only WAM controls
  EXPECT_EQ(heads.count("relabel"), 0u);
  EXPECT_TRUE(study::target_needs(study_arms("core")).empty());  // 3D flow comes from the tracks, cached by no one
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
  for (const char* row : {"| BC (robot only) | id | 2 x 1 | ", "| WAM-Pixel + wild human | wide | 2 x 1 | "})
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
