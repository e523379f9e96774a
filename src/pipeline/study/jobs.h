#pragma once
// The study's stages side by side: each stage a copy of this program (`study ... --stage S`)
// with its share of the cores, started when the stages it reads have finished. A failed stage
// stops the others (their work resumes on the next run) and is a one-line error naming it and
// its log. Private to src/pipeline/study/.
#include <string>
#include <vector>

namespace egowam::pipeline::study {

struct Job {
  std::string name;                ///< the stage: "prepare", "train <arm>", "eval <arm>/<split>"
  std::vector<std::string> after;  ///< stages it reads (ones not in the list count as done)
  int priority = 0;                ///< lower starts first among the ready ones
};

struct JobRunner {
  std::string program;              ///< empty: this program
  std::vector<std::string> args;    ///< argv before "--stage S" (global options, the verb, its options)
  std::vector<std::string> overrides;
  int slots = 2;                    ///< stages at once
  int threads = 1;                  ///< intra-op threads (and rollout workers) per stage
  std::string log_dir;              ///< <log_dir>/<stage>.log: each stage's output
  std::string schedule;             ///< when each stage ran, rewritten as they finish (JSON)
  std::string figure;               ///< the same as a picture (PNG); empty: none
  double progress_s = 300;          ///< a line naming the running stages this often

  void run(const std::vector<Job>& jobs) const;
};

/// When a stage ran: its slot (-1: never started) and seconds since the first stage started.
struct StageRecord {
  std::string stage, status = "pending";
  int slot = -1;
  double start_s = 0, end_s = 0;
};

/// The schedule as a picture: one row per slot, a bar per stage coloured by its kind (the
/// stage's first word), edged in white so that stages back to back show apart. Running and
/// never-started stages are left out.
void plot_schedule(const std::string& figure, int slots, int threads, const std::vector<StageRecord>& records);

/// The log file name of a stage: "train bc_robot" -> "train_bc_robot.log".
std::string stage_log_name(const std::string& stage);

}  // namespace egowam::pipeline::study
