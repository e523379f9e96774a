#include "pipeline/study/jobs.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <csignal>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "error_message.h"

namespace egowam::pipeline::study {
namespace {

namespace stdfs = std::filesystem;

// A stand-in stage program (the runner only needs a program that takes "--stage NAME"): it
// appends "start NAME" and "end NAME" to events.txt around a short sleep; "slow" sleeps long,
// "bad" prints an error line and exits 3.
struct Fixture {
  std::string dir, events;
  JobRunner runner;
  Fixture() {
    dir = (stdfs::temp_directory_path() / ("egowam_jobs_test_" + std::to_string(getpid()))).string();
    stdfs::remove_all(dir);
    fs::ensure_dir(dir);
    events = fs::join(dir, "events.txt");
    const std::string script = fs::join(dir, "stage.sh");
    fs::write_text_atomic(script, "#!/bin/sh\n"
                                  "while [ $# -gt 0 ]; do [ \"$1\" = --stage ] && stage=$2; shift; done\n"
                                  "echo \"start $stage\" >> " + events + "\n"
                                  "echo \"working on $stage\"\n"
                                  "if [ \"$stage\" = slow ]; then echo $$ > " + fs::join(dir, "slow.pid") + "; exec sleep 30; fi\n"
                                  "if [ \"$stage\" = bad ]; then echo 'error: bad input in stage bad'; exit 3; fi\n"
                                  "sleep 0.3\n"
                                  "echo \"end $stage\" >> " + events + "\n");
    ::chmod(script.c_str(), 0755);
    runner.program = script;
    runner.args = {"study", "--out", dir};
    runner.slots = 2;
    runner.log_dir = fs::join(dir, "logs");
    runner.schedule = fs::join(dir, "schedule.json");
  }
  ~Fixture() { stdfs::remove_all(dir); }
  std::vector<std::string> lines() const {
    std::vector<std::string> out;
    std::istringstream in(fs::read_text(events));
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
  }
};

size_t index_of(const std::vector<std::string>& lines, const std::string& line) {
  return static_cast<size_t>(std::find(lines.begin(), lines.end(), line) - lines.begin());
}

TEST(StudyJobs, StagesRunAtMostSlotsAtATimeAndAfterWhatTheyRead) {
  Fixture f;
  f.runner.run({{"a", {}, 0}, {"b", {"a"}, 0}, {"c", {}, 1}, {"d", {}, 1}, {"e", {"b", "c"}, 0}});
  const auto lines = f.lines();
  ASSERT_EQ(lines.size(), 10u) << fs::read_text(f.events);
  int running = 0, most = 0;
  for (const auto& line : lines) {
    running += line.rfind("start ", 0) == 0 ? 1 : -1;
    most = std::max(most, running);
  }
  EXPECT_EQ(most, 2);
  EXPECT_LT(index_of(lines, "end a"), index_of(lines, "start b"));
  EXPECT_LT(index_of(lines, "end b"), index_of(lines, "start e"));
  EXPECT_LT(index_of(lines, "end c"), index_of(lines, "start e"));
  // Priority: a (0) and then c (1) start first; d waits for a free slot.
  EXPECT_EQ(lines[0].substr(0, 6), "start ");
  EXPECT_GT(index_of(lines, "start d"), index_of(lines, "start c"));
  // Every stage's output is in its own log; the schedule lists each with its slot.
  EXPECT_EQ(fs::read_text(fs::join(f.runner.log_dir, stage_log_name("e"))), "working on e\n");
  const auto schedule = nlohmann::json::parse(fs::read_text(f.runner.schedule));
  ASSERT_EQ(schedule["stages"].size(), 5u);
  for (const auto& s : schedule["stages"]) {
    EXPECT_EQ(s["status"], "done");
    EXPECT_LE(s["start_s"].get<double>(), s["end_s"].get<double>());
    EXPECT_LT(s["slot"].get<int>(), 2);
  }
}

TEST(StudyJobs, AFailedStageStopsTheOthersAndIsOneLineNamingItAndItsLog) {
  Fixture f;
  const std::string message =
      testing::error_of([&] { f.runner.run({{"slow", {}, 0}, {"bad", {}, 1}, {"after_bad", {"bad"}, 0}}); });
  EXPECT_NE(message.find("stage 'bad' exited with status 3: error: bad input in stage bad"), std::string::npos)
      << message;
  EXPECT_NE(message.find(fs::join(f.runner.log_dir, "bad.log")), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  // The slow stage was stopped (its process is gone, reaped), not waited for, and what
  // depended on the failure never started.
  const pid_t slow = static_cast<pid_t>(std::stol(fs::read_text(fs::join(f.dir, "slow.pid"))));
  errno = 0;
  EXPECT_EQ(::kill(slow, 0), -1) << "the slow stage (pid " << slow << ") still runs";
  EXPECT_EQ(errno, ESRCH);
  const auto lines = f.lines();
  EXPECT_EQ(index_of(lines, "start after_bad"), lines.size());
  const auto schedule = nlohmann::json::parse(fs::read_text(f.runner.schedule));
  bool failed = false;
  for (const auto& s : schedule["stages"]) failed |= s["stage"] == "bad" && s["status"] == "failed";
  EXPECT_TRUE(failed) << schedule.dump();
}

// Stages of one kind back to back in a slot are separate bars in the schedule's picture, not
// one: in slot 1 two "train" stages meet at 10 minutes, in slot 2 an "eval" runs throughout.
// Left of the key, the bar rows hold two runs of coloured pixels and one.
TEST(StudyJobs, TheScheduleFigureShowsBackToBackStagesApart) {
  Fixture f;
  const std::string figure = fs::join(f.dir, "schedule.png");
  std::vector<StageRecord> records(3);
  records[0] = {"train a", "done", 0, 0, 600};
  records[1] = {"train b", "done", 0, 600, 1200};
  records[2] = {"eval a", "done", 1, 0, 1200};
  plot_schedule(figure, 2, 1, records);
  cv::Mat image = cv::imread(figure);
  ASSERT_FALSE(image.empty()) << figure;
  std::vector<int> runs_per_bar_row;  // the rows that are mostly bar
  const int key_x = image.cols * 85 / 100;  // the key (legend) is right of this
  for (int y = 0; y < image.rows; ++y) {
    int coloured = 0, runs = 0;
    bool in_run = false;
    for (int x = 0; x < key_x; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      const bool colour = std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 60;
      coloured += colour;
      if (colour && !in_run) ++runs;
      in_run = colour;
    }
    if (coloured > image.cols / 3) runs_per_bar_row.push_back(runs);
  }
  ASSERT_FALSE(runs_per_bar_row.empty());
  EXPECT_NE(std::find(runs_per_bar_row.begin(), runs_per_bar_row.end(), 2), runs_per_bar_row.end());  // slot 1
  EXPECT_NE(std::find(runs_per_bar_row.begin(), runs_per_bar_row.end(), 1), runs_per_bar_row.end());  // slot 2
}

TEST(StudyJobs, ACycleIsAnError) {
  Fixture f;
  const std::string message = testing::error_of([&] { f.runner.run({{"x", {"y"}, 0}, {"y", {"x"}, 0}}); });
  EXPECT_NE(message.find("dependency cycle"), std::string::npos) << message;
}

}  // namespace
}  // namespace egowam::pipeline::study
