// The study on a real SLURM (issue 48): a one-node cluster of the project's own
// (scripts/local-slurm.sh), started and stopped by the ctest fixture `slurm` with SLURM_CONF
// pointing at it. Where no cluster can start here (no root, no packages) every test skips,
// saying why.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <thread>

#include <unistd.h>

#include <cstdlib>
#include <set>
#include <sstream>

#include "egowam/core/fs.h"
#include "egowam/io/safetensors.h"
#include "egowam/model/checkpoint.h"
#include "egowam/pipeline/study.h"
#include "shell.h"
#include "train/tiny_dataset.h"

namespace egowam::pipeline {
namespace {

namespace stdfs = std::filesystem;
using egowam::testing::run_command;

class Slurm : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* cluster = std::getenv("EGOWAM_SLURM_DIR");
    if (!cluster) GTEST_SKIP() << "no cluster: run through ctest (its slurm fixture)";
    const std::string unavailable = fs::join(cluster, "unavailable");
    if (fs::exists(unavailable)) GTEST_SKIP() << "no SLURM cluster here: " << fs::read_text(unavailable);
    ::setenv("SLURM_CONF", fs::join(cluster, "slurm.conf").c_str(), 1);  // this process's and its children's
    root_ = (stdfs::temp_directory_path() /
             ("egowam_slurm_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name())))
                .string();
    stdfs::remove_all(root_);
    stdfs::create_directories(root_);
  }
  void TearDown() override {
    if (!root_.empty()) stdfs::remove_all(root_);
  }
  std::string dir(const std::string& name) const { return fs::join(root_, name); }

  // `egowam <args>`: exit status and output.
  static std::pair<int, std::string> egowam(const std::string& args) {
    return run_command(std::string(EGOWAM_BINARY) + " " + args);
  }
  static std::string effects(const std::string& report_path) {
    const std::string md = fs::read_text(report_path);
    const size_t begin = md.find("## Effects");
    return md.substr(begin, md.find("![score]") - begin);
  }
  static nlohmann::json jobs(const std::string& study) {
    return nlohmann::json::parse(fs::read_text(fs::join(study, "slurm/jobs.json")));
  }
  // The job ids SLURM has queued or running.
  static std::set<std::string> queued() {
    std::set<std::string> ids;
    const auto [rc, text] = run_command("squeue -h -o %i", false);
    std::stringstream lines(text);
    for (std::string id; std::getline(lines, id);) ids.insert(id);
    return ids;
  }
  static void drain(const std::set<std::string>& ids) {
    for (int i = 0; i < 600; ++i) {  // at most 2 minutes
      const auto now = queued();
      if (std::none_of(ids.begin(), ids.end(), [&](const std::string& id) { return now.count(id); })) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    ADD_FAILURE() << "SLURM jobs still queued after 2 minutes";
  }

  std::string root_;
};

StudyOptions smoke(const std::string& out, const std::string& launcher) {
  StudyOptions o;
  o.preset = "smoke";
  o.out = out;
  o.launcher = launcher;
  o.program = EGOWAM_BINARY;
  o.jobs = 2;
  o.wait = true;
  return o;
}

// The smoke study (a BC and a WAM arm) through sbatch jobs, each stage after the ones it reads
// and the report last, gives the numbers of the local launcher, and --status says every stage
// is done.
TEST_F(Slurm, TheSmokeStudyGivesTheLocalLaunchersNumbers) {
  StudyOptions local_options = smoke(dir("local"), "local"), slurm_options = smoke(dir("slurm"), "slurm");
  local_options.arms = slurm_options.arms = "bc_robot,wam_flow3d_wild";  // a BC and a WAM arm: minutes, not more
  const StudyResult local = run_study(local_options);
  const StudyResult slurm = run_study(slurm_options);
  ASSERT_FALSE(slurm.report.empty());
  EXPECT_EQ(effects(slurm.report), effects(local.report));
  const auto [rc, status] = egowam("study --status " + dir("slurm"));
  EXPECT_EQ(rc, 0) << status;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(status, m, std::regex("\n([0-9]+) stages: ([0-9]+) done\n"))) << status;
  EXPECT_EQ(m[1], m[2]) << status;
  for (const char* row : {"| collect | done | ", "| train bc_robot | done | ", "| eval wam_flow3d_wild/id | done | ",
                          "| report | done | "})
    EXPECT_NE(status.find(row), std::string::npos) << row << "\n" << status;
}

// A second submission while the first one's jobs wait queues nothing (the same job ids, no new
// jobs); --cancel removes them all and --status reports each cancelled, exiting non-zero.
TEST_F(Slurm, AStageIsNeverQueuedTwice) {
  StudyOptions o = smoke(dir("held"), "slurm");
  o.wait = false;
  o.sbatch_args = {"--hold"};  // nothing starts: every job stays pending
  run_study(o);
  const nlohmann::json first = jobs(dir("held"));
  std::set<std::string> ids;
  for (const auto& [stage, entry] : first.items()) ids.insert(entry["job"].get<std::string>());
  EXPECT_GT(ids.size(), 10u);
  const size_t before = queued().size();
  run_study(o);
  EXPECT_EQ(jobs(dir("held")), first);
  EXPECT_EQ(queued().size(), before);
  const auto [rc, text] = egowam("study --cancel " + dir("held"));
  EXPECT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("cancelled " + std::to_string(ids.size()) + " SLURM jobs"), std::string::npos) << text;
  drain(ids);
  const auto [status_rc, status] = egowam("study --status " + dir("held"));
  EXPECT_EQ(status_rc, 1) << status;
  EXPECT_NE(status.find("| train bc_robot | cancelled | "), std::string::npos) << status;
  EXPECT_NE(status.find("not every stage is done"), std::string::npos) << status;
}

// scancel of a running training: --status reports it cancelled (its dependants too), the rerun
// queues what is not done and ends with the numbers of an uninterrupted local run.
TEST_F(Slurm, ACancelledTrainingIsReportedAndTheRerunFinishesWithTheSameNumbers) {
  const std::vector<std::string> longer = {"train.steps=300"};
  StudyOptions local = smoke(dir("local"), "local");
  local.arms = "bc_robot";
  local.overrides = longer;
  const StudyResult expected = run_study(local);

  StudyOptions o = smoke(dir("cut"), "slurm");
  o.arms = "bc_robot";
  o.overrides = longer;
  o.wait = false;
  run_study(o);
  const nlohmann::json queued_jobs = jobs(dir("cut"));
  ASSERT_TRUE(queued_jobs.contains("train bc_robot")) << queued_jobs.dump(1);
  const std::string job = queued_jobs["train bc_robot"]["job"].get<std::string>();
  const std::string started = fs::join(dir("cut"), "slurm/train_bc_robot.start");
  for (int i = 0; i < 1200 && !fs::exists(started); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(started)) << "the training never started";
  std::this_thread::sleep_for(std::chrono::seconds(2));  // into its steps
  EXPECT_EQ(run_command("scancel " + job).first, 0);
  std::set<std::string> ids;
  for (const auto& [stage, entry] : queued_jobs.items()) ids.insert(entry["job"].get<std::string>());
  drain(ids);
  const auto [rc, status] = egowam("study --status " + dir("cut"));
  EXPECT_EQ(rc, 1) << status;
  EXPECT_NE(status.find("| train bc_robot | cancelled | " + job + " | "), std::string::npos) << status;
  EXPECT_NE(status.find("| report | cancelled | "), std::string::npos) << status;

  o.wait = true;
  const StudyResult rerun = run_study(o);
  ASSERT_FALSE(rerun.report.empty());
  EXPECT_EQ(effects(rerun.report), effects(expected.report));
  EXPECT_EQ(egowam("study --status " + dir("cut")).first, 0);
}

// study.slurm.tasks = 2: each training stage's job asks for 2 tasks and trains data-parallel
// under srun inside it (the ranks meet through SLURM's variables); evaluations and the
// report follow as with one task.
TEST_F(Slurm, ATrainingStageOfTwoTasksTrainsUnderSrun) {
  StudyOptions o = smoke(dir("tasks"), "slurm");
  o.arms = "bc_robot";
  o.overrides = {"study.slurm.tasks=2"};
  const StudyResult result = run_study(o);
  ASSERT_FALSE(result.report.empty());
  EXPECT_TRUE(fs::exists(result.report));
  const std::string log = fs::read_text(fs::join(dir("tasks"), "logs/train_bc_robot.log"));
  EXPECT_NE(log.find("as 2 srun tasks"), std::string::npos) << log;
  EXPECT_NE(log.find("rank 0 of 2 joined"), std::string::npos) << log;  // rank 0 speaks for both
  EXPECT_NE(log.find("(slurm; "), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(fs::join(dir("tasks"), "runs/bc_robot/checkpoints/latest")));
  EXPECT_FALSE(fs::exists(fs::join(dir("tasks"), "runs/bc_robot.config.yaml")));
  EXPECT_EQ(egowam("study --status " + dir("tasks")).first, 0);
}

// `egowam train` of 6 steps on the tiny dataset, 1 thread per rank: its command line after the binary.
std::string train_args(const std::string& data, const std::string& out) {
  std::string args = "--threads 1 train smoke";
  for (const std::string o : {"train.data.robot=" + data, "train.data.human=" + data, std::string("train.steps=6"),
                              std::string("train.warmup_steps=2"), std::string("train.batch.robot=2"),
                              std::string("train.batch.human=2"), std::string("train.checkpoint_every=3"),
                              std::string("train.loader.workers=1"), std::string("train.dist.timeout_s=30"),
                              std::string("model.world.head=flow3d"), std::string("model.world.flow3d.points=16")})
    args += " '" + o + "'";
  return args + " --out " + out;
}

// Issue 48 item 3: two srun tasks of one job find each other through SLURM's variables alone
// (rank, world size, the first node as MASTER_ADDR, a port of the job's own) and end with the
// weights of the local launcher's 2-rank run.
TEST_F(Slurm, TwoSrunTasksTrainAsTheLocalTwoRankLaunch) {
  const std::string data = fs::join(egowam::testing::write_tiny_training_dataset("egowam_slurm_srun"), "data");
  const auto [local_rc, local_log] = run_command(std::string(EGOWAM_BINARY) + " " + train_args(data, dir("local")) +
                                                 " --nproc 2");
  ASSERT_EQ(local_rc, 0) << local_log;
  const auto [srun_rc, srun_log] = run_command("srun --ntasks 2 --cpus-per-task 1 --kill-on-bad-exit=1 " +
                                               std::string(EGOWAM_BINARY) + " " + train_args(data, dir("srun")));
  ASSERT_EQ(srun_rc, 0) << srun_log;
  EXPECT_NE(srun_log.find("of 2 joined"), std::string::npos) << srun_log;
  EXPECT_NE(srun_log.find("(slurm; "), std::string::npos) << srun_log;
  const std::string step = "checkpoints/step_0000006/" + std::string(model::kWeightsFile);
  const auto a = io::load_safetensors(fs::join(dir("local"), step)), b = io::load_safetensors(fs::join(dir("srun"), step));
  ASSERT_EQ(a.size(), b.size());
  double worst = 0;
  for (const auto& [name, t] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    const double scale = std::max(1e-12, t.abs().max().item<double>());
    worst = std::max(worst, (t - b.at(name)).abs().max().item<double>() / scale);
  }
  EXPECT_LE(worst, 1e-5) << "largest relative difference between the runs' weights";
  stdfs::remove_all(stdfs::path(data).parent_path());
}

// A task killed mid-run ends the step: srun names the task, the other rank stops instead of
// waiting forever (the test's own bound: 3 minutes), and the command fails.
TEST_F(Slurm, AKilledSrunTaskEndsTheStepNamingIt) {
  const std::string data = fs::join(egowam::testing::write_tiny_training_dataset("egowam_slurm_kill"), "data");
  const std::string out = dir("killed");
  std::string args = train_args(data, out);
  args = std::regex_replace(args, std::regex("train.steps=6"), "train.steps=100000");
  // Task 1 is killed with SIGKILL 15 s in, while both train (100000 steps would take hours).
  const std::string script = fs::join(root_, "task.sh");
  fs::write_text_atomic(script, "#!/bin/bash\nif [ \"$SLURM_PROCID\" = 1 ]; then (sleep 15; kill -9 $$) & fi\nexec " +
                                    std::string(EGOWAM_BINARY) + " " + args + "\n");
  stdfs::permissions(script, stdfs::perms::owner_all, stdfs::perm_options::add);
  const auto [rc, log] = run_command("timeout 180 srun --ntasks 2 --cpus-per-task 1 --kill-on-bad-exit=1 " + script);
  EXPECT_NE(rc, 0) << log;
  EXPECT_NE(rc, 124) << "the step did not end within 3 minutes of a task's death:\n" << log;
  EXPECT_TRUE(std::regex_search(log, std::regex("task 1: (Killed|Exited)"))) << log;
  stdfs::remove_all(stdfs::path(data).parent_path());
}

}  // namespace
}  // namespace egowam::pipeline
