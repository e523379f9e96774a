#include "pipeline/study/jobs.h"

#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/plot.h"
#include "egowam/core/subprocess.h"

namespace egowam::pipeline::study {
namespace {

using Clock = std::chrono::steady_clock;

struct Running {
  size_t job;
  int slot;
  pid_t pid;
  Clock::time_point started;
};

using Record = StageRecord;

double since(Clock::time_point t0, Clock::time_point t) { return std::chrono::duration<double>(t - t0).count(); }

void write_schedule(const JobRunner& r, const std::vector<Record>& records) {
  if (r.schedule.empty()) return;
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& rec : records) {
    if (rec.slot < 0) continue;
    stages.push_back({{"stage", rec.stage}, {"slot", rec.slot}, {"start_s", rec.start_s}, {"end_s", rec.end_s},
                      {"status", rec.status}});
  }
  const nlohmann::json j = {{"slots", r.slots}, {"threads_per_stage", r.threads}, {"stages", stages}};
  fs::write_text_atomic(r.schedule, j.dump(2) + "\n");
}

}  // namespace

// Stages as bars on their slot's row, one colour per kind of stage.
void plot_schedule(const std::string& figure, int slots, int threads, const std::vector<StageRecord>& records) {
  std::map<std::string, TimelineSeries> kinds;  // by the stage's first word
  for (const auto& rec : records) {
    if (rec.slot < 0 || rec.status == "running") continue;
    const std::string kind = rec.stage.substr(0, rec.stage.find(' '));
    TimelineSeries& s = kinds[kind];
    s.name = kind;
    s.start.push_back(rec.start_s / 60);
    s.end.push_back(rec.end_s / 60);
    s.row.push_back(rec.slot + 1);
  }
  if (kinds.empty()) return;
  std::vector<TimelineSeries> series;
  for (auto& [kind, s] : kinds) series.push_back(std::move(s));
  TimelinePlot plot;
  plot.title = "study stages side by side (" + std::to_string(slots) + " slots, " + std::to_string(threads) +
               " thread(s) each)";
  plot.xlabel = "minutes since the stages started";
  plot.ylabel = "slot";
  plot.rows = slots;
  plot.height = 120 + 40 * slots;
  plot_timeline(figure, plot, series);
}

std::string stage_log_name(const std::string& stage) {
  std::string name = stage;
  for (char& ch : name)
    if (ch == ' ' || ch == '/') ch = '_';
  return name + ".log";
}

void JobRunner::run(const std::vector<Job>& jobs) const {
  check(slots >= 1 && threads >= 1, "study: --jobs needs at least one slot and thread");
  std::vector<Record> records(jobs.size());
  if (jobs.empty()) {
    write_schedule(*this, records);  // this invocation ran none
    return;
  }
  fs::ensure_dir(log_dir);
  for (size_t i = 0; i < jobs.size(); ++i) records[i].stage = jobs[i].name;
  auto status_of = [&](const std::string& stage) -> const std::string* {
    for (const auto& rec : records)
      if (rec.stage == stage) return &rec.status;
    return nullptr;  // not a job: done before
  };
  auto ready = [&](size_t i) {
    return std::all_of(jobs[i].after.begin(), jobs[i].after.end(), [&](const std::string& a) {
      const std::string* s = status_of(a);
      return !s || *s == "done";
    });
  };
  const Clock::time_point t0 = Clock::now();
  std::vector<Running> running;
  std::vector<bool> slot_busy(static_cast<size_t>(slots), false);
  // A stage process outlives nothing: stop the running ones when this leaves early.
  struct StopOnExit {
    std::vector<Running>& running;
    ~StopOnExit() {
      for (const auto& r : running) ::kill(r.pid, SIGTERM);
      for (const auto& r : running) ::waitpid(r.pid, nullptr, 0);
    }
  } stop{running};
  size_t finished = 0, started = 0;
  Clock::time_point last_progress = t0;
  log_info("study: ", jobs.size(), " stages, ", slots, " at a time with ", threads, " thread(s) each; logs in ", log_dir);
  while (finished < jobs.size()) {
    // Start what is ready, lowest priority value first, in list order among equals.
    std::vector<size_t> order;
    for (size_t i = 0; i < jobs.size(); ++i)
      if (records[i].status == "pending" && ready(i)) order.push_back(i);
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return jobs[a].priority < jobs[b].priority; });
    for (size_t i : order) {
      auto free_slot = std::find(slot_busy.begin(), slot_busy.end(), false);
      if (free_slot == slot_busy.end()) break;
      SpawnOptions o;
      o.program = program;
      o.args = {"--threads", std::to_string(threads)};
      o.args.insert(o.args.end(), args.begin(), args.end());
      o.args.insert(o.args.end(), {"--stage", jobs[i].name});
      o.args.insert(o.args.end(), overrides.begin(), overrides.end());
      o.log = fs::join(log_dir, stage_log_name(jobs[i].name));
      const int slot = static_cast<int>(free_slot - slot_busy.begin());
      const pid_t pid = spawn(o);
      *free_slot = true;
      running.push_back({i, slot, pid, Clock::now()});
      records[i].status = "running";
      records[i].slot = slot;
      records[i].start_s = since(t0, Clock::now());
      ++started;
      log_info("study: started ", jobs[i].name, " (", started, " of ", jobs.size(), "; log ", o.log, ")");
    }
    check(!running.empty(), "study: stages wait for each other and none can start (", jobs.size() - finished,
          " left): a dependency cycle");
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid == 0 || (pid < 0 && errno == EINTR)) {
      if (since(last_progress, Clock::now()) >= progress_s) {
        last_progress = Clock::now();
        std::string line;
        for (const auto& r : running)
          line += (line.empty() ? "" : ", ") + jobs[r.job].name + " (" + format_duration(since(r.started, Clock::now())) + ")";
        log_info("study: running ", line, "; ", jobs.size() - finished - running.size(), " waiting");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      continue;
    }
    check(pid > 0, "study: waiting for the stage processes failed: ", std::strerror(errno));
    auto it = std::find_if(running.begin(), running.end(), [&](const Running& r) { return r.pid == pid; });
    if (it == running.end()) continue;  // not one of ours
    const Running done = *it;
    running.erase(it);
    slot_busy[static_cast<size_t>(done.slot)] = false;
    Record& rec = records[done.job];
    rec.end_s = since(t0, Clock::now());
    ++finished;
    const std::string log = fs::join(log_dir, stage_log_name(jobs[done.job].name));
    if (!exited_cleanly(status)) {
      rec.status = "failed";
      write_schedule(*this, records);
      const std::string why = last_line(log);
      fail("study: stage '", jobs[done.job].name, "' ", describe_exit(status), why.empty() ? "" : ": " + why,
           " (log: ", log, "; the other stages were stopped, a rerun resumes them)");
    }
    rec.status = "done";
    log_info("study: ", jobs[done.job].name, " done in ", format_duration(rec.end_s - rec.start_s), " (", finished, " of ",
             jobs.size(), " done)");
    write_schedule(*this, records);
  }
  if (!figure.empty()) plot_schedule(figure, slots, threads, records);
  log_info("study: the ", jobs.size(), " stages took ", format_duration(since(t0, Clock::now())), " side by side");
}

}  // namespace egowam::pipeline::study
