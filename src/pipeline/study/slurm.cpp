#include "pipeline/study/slurm.h"

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/subprocess.h"

namespace egowam::pipeline::study {
namespace {

using json = nlohmann::ordered_json;

std::string slurm_dir(const std::string& study_dir) { return fs::join(study_dir, "slurm"); }
std::string jobs_path(const std::string& study_dir) { return fs::join(slurm_dir(study_dir), "jobs.json"); }
// The marker and script name of a stage: "train bc_robot" -> "train_bc_robot".
std::string stage_base(const std::string& stage) {
  std::string name = stage_log_name(stage);
  return name.substr(0, name.size() - 4);
}
std::string marker(const std::string& study_dir, const std::string& stage, const char* ext) {
  return fs::join(slurm_dir(study_dir), stage_base(stage) + ext);
}

// The full path of a SLURM tool from PATH; a one-line error when it is not installed.
std::string tool(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const std::string candidate = fs::join(dir.empty() ? "." : dir, name);
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  fail("study --launcher slurm: no '", name, "' on PATH (is this a SLURM login node? Debian: slurm-client)");
}

// Waits for a child; its waitpid status.
int wait_child(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

struct Output {
  int status = 0;
  std::string text;
};

// Runs a SLURM tool and returns its exit status and output (stdout and stderr).
Output run_tool(const std::string& study_dir, const std::string& name, const std::vector<std::string>& args) {
  const std::string log = fs::join(slurm_dir(study_dir), "." + name + "." + std::to_string(::getpid()) + ".out");
  SpawnOptions o;
  o.program = tool(name);
  o.args = args;
  o.log = log;
  const int status = wait_child(spawn(o));
  Output out;
  out.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  out.text = fs::exists(log) ? fs::read_text(log) : "";
  std::filesystem::remove(log);
  return out;
}

std::string first_line(const std::string& text) { return text.substr(0, text.find('\n')); }

// A shell word: single-quoted, with embedded quotes closed and reopened.
std::string quoted(const std::string& word) {
  std::string out = "'";
  for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

json read_jobs(const std::string& study_dir) {
  const std::string path = jobs_path(study_dir);
  if (!fs::exists(path)) return json::object();
  json j = json::parse(fs::read_text(path), nullptr, false);
  check(j.is_object(), path, ": not a JSON object (the study's SLURM job record)");
  return j;
}

// The queued or running jobs the scheduler knows: job id -> state (PENDING, RUNNING, ...).
std::map<std::string, std::string> queue(const std::string& study_dir) {
  const Output out = run_tool(study_dir, "squeue", {"-h", "-o", "%i|%T"});
  check(out.status == 0, "study: squeue failed: ", first_line(out.text));
  std::map<std::string, std::string> states;
  std::stringstream lines(out.text);
  for (std::string line; std::getline(lines, line);) {
    const size_t bar = line.find('|');
    if (bar != std::string::npos) states[line.substr(0, bar)] = line.substr(bar + 1);
  }
  return states;
}

// The first word of a marker file, and its time (the second word), or {"", 0} when absent.
std::pair<std::string, double> read_marker(const std::string& path) {
  if (!fs::exists(path)) return {"", 0};
  std::stringstream in(fs::read_text(path));
  std::string first;
  double time = 0;
  in >> first >> time;
  return {first, time};
}

// The scheduler's state of a finished job while scontrol still has it ("" when it no longer does).
std::string scontrol_state(const std::string& study_dir, const std::string& job) {
  const Output out = run_tool(study_dir, "scontrol", {"show", "job", job});
  if (out.status != 0) return "";
  const size_t at = out.text.find("JobState=");
  if (at == std::string::npos) return "";
  const size_t end = out.text.find_first_of(" \n", at);
  return out.text.substr(at + 9, end - at - 9);
}

struct StageState {
  std::string state, job;
  double elapsed_s = -1;
  int exit = -1;
};

StageState stage_state(const std::string& study_dir, const std::string& stage, const std::string& job,
                       const std::map<std::string, std::string>& queued) {
  StageState s;
  s.job = job;
  const auto [start_job, start] = read_marker(marker(study_dir, stage, ".start"));
  const auto [exit_text, end] = read_marker(marker(study_dir, stage, ".exit"));
  const std::string term = read_marker(marker(study_dir, stage, ".term")).first;  // its first word is the time
  const bool terminated = !term.empty();
  const bool started_here = start_job == job;  // markers of an earlier submission do not count
  auto it = queued.find(job);
  if (it != queued.end()) {
    s.state = it->second == "PENDING" ? "pending" : it->second == "RUNNING" || it->second == "COMPLETING" ? "running"
                                                                                                     : "queued (" + it->second + ")";
    if (started_here && s.state == "running") s.elapsed_s = static_cast<double>(std::time(nullptr)) - start;
    return s;
  }
  if (started_here && !exit_text.empty()) {
    s.exit = std::atoi(exit_text.c_str());
    s.elapsed_s = end - start;
    if (s.exit == 0) {
      s.state = "done";
      return s;
    }
  }
  const std::string scheduler = scontrol_state(study_dir, job);
  if (scheduler == "TIMEOUT") s.state = "timeout";
  else if (scheduler == "CANCELLED" || (started_here && terminated) || (!started_here && scheduler.empty()))
    s.state = "cancelled";
  else s.state = "failed";
  if (started_here && s.elapsed_s < 0 && terminated) s.elapsed_s = std::atof(term.c_str()) - start;
  return s;
}

std::string format_elapsed(double s) {
  if (s < 0) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  return buf;
}

}  // namespace

std::vector<std::string> SlurmLauncher::submit(const std::vector<Job>& jobs,
                                               const std::vector<std::string>& report_args) const {
  fs::ensure_dir(slurm_dir(study_dir));
  fs::ensure_dir(fs::join(study_dir, "logs"));
  json record = read_jobs(study_dir);
  const auto queued = queue(study_dir);
  std::map<std::string, std::string> ids;  // stage -> job id, of this submission or still queued
  std::vector<std::string> mine;
  const std::string study_name = std::filesystem::path(study_dir).filename().string();
  // A job's argv after the program: its threads pinned to its CPUs, then `rest`.
  auto with_threads = [&](const std::vector<std::string>& rest) {
    std::vector<std::string> argv{"--threads", std::to_string(resources.cpus)};
    argv.insert(argv.end(), rest.begin(), rest.end());
    return argv;
  };

  auto write_script = [&](const std::string& stage, const std::vector<std::string>& argv) {
    const std::string m = fs::join(slurm_dir(study_dir), stage_base(stage));
    std::string command = quoted(program);
    for (const auto& a : argv) command += " " + quoted(a);
    std::string script = "#!/bin/bash\n";
    script += "# Stage '" + stage + "' of the study in " + study_dir + ", queued by `egowam study --launcher slurm`.\n";
    script += "m=" + quoted(m) + "\n";
    script += "rm -f \"$m.exit\" \"$m.term\"\n";
    script += "echo \"$SLURM_JOB_ID $(date +%s)\" > \"$m.start\"\n";
    script += command + " &\n";
    script += "child=$!\n";
    script += "trap 'date +%s > \"$m.term\"; kill -TERM $child 2>/dev/null' TERM\n";
    script += "wait $child; rc=$?\n";
    script += "while kill -0 $child 2>/dev/null; do wait $child; rc=$?; done\n";
    script += "echo \"$rc $(date +%s)\" > \"$m.exit\"\n";
    script += "exit $rc\n";
    const std::string path = m + ".sh";
    fs::write_text_atomic(path, script);
    std::filesystem::permissions(path, std::filesystem::perms::owner_all, std::filesystem::perm_options::add);
    return path;
  };

  auto sbatch = [&](const std::string& stage, const std::vector<std::string>& after, const std::string& script) {
    std::vector<std::string> args{"--parsable", "--job-name", "egowam:" + study_name + ":" + stage,
                                  "--output",   fs::join(fs::join(study_dir, "logs"), stage_log_name(stage)),
                                  "--open-mode=append", "--cpus-per-task", std::to_string(resources.cpus),
                                  "--kill-on-invalid-dep=yes"};
    if (!resources.partition.empty()) args.insert(args.end(), {"--partition", resources.partition});
    if (!resources.account.empty()) args.insert(args.end(), {"--account", resources.account});
    if (!resources.time.empty()) args.insert(args.end(), {"--time", resources.time});
    if (!resources.mem.empty()) args.insert(args.end(), {"--mem", resources.mem});
    if (!resources.gres.empty()) args.insert(args.end(), {"--gres", resources.gres});
    if (resources.tasks > 1 && stage.rfind("train ", 0) == 0) args.insert(args.end(), {"--ntasks", std::to_string(resources.tasks)});
    std::string dependency;
    for (const auto& a : after)
      if (ids.count(a)) dependency += (dependency.empty() ? "afterok:" : ":") + ids.at(a);
    if (!dependency.empty()) args.insert(args.end(), {"--dependency", dependency});
    args.insert(args.end(), resources.extra.begin(), resources.extra.end());
    args.push_back(script);
    const Output out = run_tool(study_dir, "sbatch", args);
    check(out.status == 0, "study: sbatch of stage '", stage, "' failed: ", first_line(out.text));
    std::string id = first_line(out.text);
    id = id.substr(0, id.find(';'));  // "id;cluster" on multi-cluster setups
    check(!id.empty() && id.find_first_not_of("0123456789_") == std::string::npos, "study: sbatch of stage '", stage,
          "' printed '", id, "', not a job id");
    ids[stage] = id;
    mine.push_back(id);
    record[stage] = {{"job", id}, {"submitted", static_cast<int64_t>(std::time(nullptr))}};
    fs::write_text_atomic(jobs_path(study_dir), record.dump(2) + "\n");  // after every job: nothing lost on a crash
    log_info("study: queued ", stage, " as job ", id, dependency.empty() ? "" : " (after " + dependency.substr(8) + ")");
  };

  // The jobs in an order where every stage comes after those it reads.
  std::vector<const Job*> order;
  std::set<std::string> placed, listed;
  for (const auto& j : jobs) listed.insert(j.name);
  while (order.size() < jobs.size()) {
    const size_t before = order.size();
    for (const auto& j : jobs) {
      if (placed.count(j.name)) continue;
      bool ready = true;
      for (const auto& a : j.after) ready = ready && (!listed.count(a) || placed.count(a));
      if (!ready) continue;
      order.push_back(&j);
      placed.insert(j.name);
    }
    check(order.size() > before, "study: the stages' dependencies form a cycle");
  }
  int kept = 0;
  for (const Job* j : order) {
    // Never twice: a stage whose job of an earlier submission still waits or runs keeps it.
    if (record.contains(j->name)) {
      const std::string old = record[j->name].value("job", "");
      if (queued.count(old)) {
        ids[j->name] = old;
        mine.push_back(old);
        ++kept;
        log_info("study: ", j->name, " is queued already as job ", old, " (", queued.at(old), "): not queued again");
        continue;
      }
    }
    std::vector<std::string> argv = with_threads(args);
    argv.insert(argv.end(), {"--stage", j->name});
    argv.insert(argv.end(), overrides.begin(), overrides.end());
    sbatch(j->name, j->after, write_script(j->name, argv));
  }
  if (!report_args.empty()) {
    const std::string report = "report";
    const std::string old = record.contains(report) ? record[report].value("job", "") : "";
    if (queued.count(old) && kept == static_cast<int>(order.size())) {
      mine.push_back(old);
      log_info("study: the report is queued already as job ", old, ": not queued again");
    } else {
      if (queued.count(old)) run_tool(study_dir, "scancel", {old});  // it waits on jobs that are replaced
      std::vector<std::string> after;
      for (const Job* j : order) after.push_back(j->name);
      sbatch(report, after, write_script(report, with_threads(report_args)));
    }
  }
  return mine;
}

bool slurm_status(const std::string& study_dir, std::ostream& out) {
  const json record = read_jobs(study_dir);
  check(!record.empty(), study_dir, ": no SLURM jobs recorded (slurm/jobs.json); queue them with `egowam study "
        "--launcher slurm --out ", study_dir, "`");
  const auto queued = queue(study_dir);
  std::map<std::string, int> counts;
  out << "| stage | state | job | elapsed | log |\n|---|---|---|---|---|\n";
  for (const auto& [stage, entry] : record.items()) {
    const StageState s = stage_state(study_dir, stage, entry.value("job", ""), queued);
    ++counts[s.state];
    out << "| " << stage << " | " << s.state
        << (s.state == "failed" && s.exit > 0 ? " (exit " + std::to_string(s.exit) + ")" : "") << " | "
        << s.job << " | " << format_elapsed(s.elapsed_s) << " | "
        << fs::join(fs::join(study_dir, "logs"), stage_log_name(stage)) << " |\n";
  }
  std::string summary;
  for (const auto& [state, n] : counts) summary += (summary.empty() ? "" : ", ") + std::to_string(n) + " " + state;
  out << "\n" << record.size() << " stages: " << summary << "\n";
  return counts.size() == 1 && counts.count("done");
}

void slurm_wait(const std::string& study_dir, const std::vector<std::string>& job_ids, double poll_s) {
  const std::set<std::string> mine(job_ids.begin(), job_ids.end());
  auto last_note = std::chrono::steady_clock::now();
  while (true) {
    const auto queued = queue(study_dir);
    int waiting = 0;
    for (const auto& id : mine) waiting += queued.count(id) ? 1 : 0;
    if (waiting == 0) break;
    if (std::chrono::steady_clock::now() - last_note > std::chrono::seconds(60)) {
      log_info("study: ", waiting, " of ", mine.size(), " SLURM jobs still queued or running");
      last_note = std::chrono::steady_clock::now();
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_s));
  }
  const json record = read_jobs(study_dir);
  const std::map<std::string, std::string> none;
  for (const auto& [stage, entry] : record.items()) {
    const std::string job = entry.value("job", "");
    if (!mine.count(job)) continue;
    const StageState s = stage_state(study_dir, stage, job, none);
    if (s.state == "done") continue;
    const std::string log = fs::join(fs::join(study_dir, "logs"), stage_log_name(stage));
    fail("study: stage '", stage, "' (SLURM job ", job, ") ", s.state,
         s.exit > 0 ? " with exit status " + std::to_string(s.exit) : std::string(), "; its log ", log, " ends: ",
         last_line(log));
  }
}

void train_under_srun(const std::string& run_dir, const SlurmResources& resources, const Config* config) {
  SpawnOptions o;
  o.program = tool("srun");
  const std::string threads = std::to_string(resources.cpus);
  o.args = {"--ntasks", std::to_string(resources.tasks), "--cpus-per-task", threads, "--kill-on-bad-exit=1",
            std::filesystem::read_symlink("/proc/self/exe").string(), "--threads", threads, "train"};
  if (config) {
    const std::string yaml = run_dir + ".config.yaml";  // beside the run: the trainer makes the folder
    config->save(yaml);
    o.args.insert(o.args.end(), {yaml, "--out", run_dir});
  } else {
    o.args.insert(o.args.end(), {"--resume", run_dir, "train.stop_after=0"});
  }
  log_info("study: training ", run_dir, " as ", resources.tasks, " srun tasks");
  const int status = wait_child(spawn(o));  // its output goes to this stage's log
  if (config) std::filesystem::remove(run_dir + ".config.yaml");
  check(exited_cleanly(status), "study: training ", run_dir, " under srun (", resources.tasks, " tasks) ",
        describe_exit(status), "; srun names the task above, in this stage's log");
}

int slurm_cancel(const std::string& study_dir) {
  const json record = read_jobs(study_dir);
  const auto queued = queue(study_dir);
  std::vector<std::string> ids;
  for (const auto& [stage, entry] : record.items()) {
    const std::string job = entry.value("job", "");
    if (queued.count(job)) ids.push_back(job);
  }
  if (ids.empty()) return 0;
  const Output out = run_tool(study_dir, "scancel", ids);
  check(out.status == 0, "study: scancel failed: ", first_line(out.text));
  return static_cast<int>(ids.size());
}

}  // namespace egowam::pipeline::study
