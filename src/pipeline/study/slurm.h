#pragma once
// The study's stages as SLURM jobs (`egowam study --launcher slurm`, docs/cluster.md): each
// stage one `sbatch` job running this program's `study ... --stage S`, with
// `--dependency=afterok:` on the jobs of the stages it reads, a last job that writes the report
// after all of them, and `--kill-on-invalid-dep=yes` so that the dependants of a failed stage
// are cancelled rather than left pending. The study folder is the only state:
//   slurm/jobs.json          stage -> job id of the latest submission
//   slurm/<stage>.sh         the job's script (the stage's command line)
//   slurm/<stage>.start      "<job id> <unix time>" when the job began
//   slurm/<stage>.exit       "<exit status> <unix time>" when the stage ended
//   slurm/<stage>.term       "<unix time>" when the job got SIGTERM (scancel, its time limit)
//   logs/<stage>.log         the stage's output
// Without accounting (no slurmdbd, no sacct) and after a finished job leaves scontrol
// (MinJobAge), the markers are what `--status` rests on; the scheduler's view is added where
// it answers. Private to src/pipeline/study/.
#include <iosfwd>
#include <string>
#include <vector>

#include "pipeline/study/jobs.h"

namespace egowam {
class Config;
}

namespace egowam::pipeline::study {

/// A stage job's resources (study.slurm.*; `--sbatch-arg` adds anything else).
struct SlurmResources {
  std::string partition, account, time, mem, gres;
  int cpus = 1;  ///< --cpus-per-task, and the stage's --threads (results do not depend on the node)
  /// Tasks of each training stage (--ntasks): > 1 trains data-parallel, one rank per task,
  /// through `srun ... egowam train` inside the stage's job (train.batch is per rank).
  int tasks = 1;
  std::vector<std::string> extra;  ///< more sbatch arguments, as given
};

struct SlurmLauncher {
  std::string study_dir;           ///< absolute
  std::string program;             ///< absolute path of the egowam binary (on a shared filesystem)
  std::vector<std::string> args;   ///< argv before "--stage S" (global options, the verb, its options)
  std::vector<std::string> overrides;
  SlurmResources resources;

  /// Queues every job that is not queued already (a stage whose recorded job is still pending
  /// or running keeps it: nothing is queued twice) and the report job after them; returns the
  /// job ids of this study's queued jobs, report last. `report_args` is the report job's argv
  /// after the program (empty: no report job).
  std::vector<std::string> submit(const std::vector<Job>& jobs, const std::vector<std::string>& report_args) const;
};

/// Every recorded stage's state (done, pending, running, failed, cancelled, timeout), job id,
/// elapsed time and log, as a table on `out`; true when all of them are done.
bool slurm_status(const std::string& study_dir, std::ostream& out);

/// Waits (polling every `poll_s`) until none of `job_ids` is queued or running; then throws a
/// one-line error naming the first stage that did not finish (its job id, state and the last
/// line of its log), if any did not.
void slurm_wait(const std::string& study_dir, const std::vector<std::string>& job_ids, double poll_s);

/// scancel of every recorded job of the study that is still queued or running; returns how many.
int slurm_cancel(const std::string& study_dir);

/// Inside a stage's SLURM job whose plan asks for more than one task per training: runs the
/// training as `srun --ntasks T egowam --threads C train CONFIG --out DIR` (or `train --resume
/// DIR` when `config` is null) and throws one line naming the run and srun's exit when it fails.
void train_under_srun(const std::string& run_dir, const SlurmResources& resources, const Config* config);

}  // namespace egowam::pipeline::study
