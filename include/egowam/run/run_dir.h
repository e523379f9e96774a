#pragma once
// A run folder's checkpoints (the layout train/trainer.h documents): step naming, the
// `latest` marker and retention, in one place for the trainer, evaluation and the study.
//   <run>/checkpoints/step_<N>/  N zero-padded to 7 digits; written atomically (fs::AtomicPath)
//   <run>/checkpoints/latest     the name of the newest complete checkpoint
// Torch-free.
#include <cstdint>
#include <string>

namespace egowam::run {

/// An advisory lock (flock) on <run>/.lock, held while one process writes the run: a
/// second writer (train, --resume) is refused with a message naming the run. Released on
/// destruction or when the process dies.
class RunLock {
 public:
  explicit RunLock(const std::string& run_dir);
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  int fd_ = -1;
};

/// Removes what killed writers left in a run folder: temporaries of checkpoints, config,
/// stats and `latest` whose writer is gone. Call with the RunLock held. Returns the count.
int clean_run_temporaries(const std::string& run_dir);

/// "step_0000042".
std::string step_name(int64_t step);
/// <run>/checkpoints.
std::string checkpoints_dir(const std::string& run_dir);
/// The newest complete checkpoint folder; throws naming the run when there is none or
/// `latest` names a folder that is not there.
std::string latest_checkpoint(const std::string& run_dir);
/// What a user may pass as a checkpoint: a checkpoint folder (returned as it is), a run folder,
/// its checkpoints/ folder or its checkpoints/latest file (each: the run's latest checkpoint).
/// Anything else is returned unchanged, for the loader's error to name.
std::string resolve_checkpoint(const std::string& path);
/// The step of the newest complete checkpoint; -1 when the run has none.
int64_t latest_step(const std::string& run_dir);
/// Points `latest` at step_<step> (atomically).
void mark_latest(const std::string& run_dir, int64_t step);
/// Removes all complete checkpoint folders but the newest `keep` (keep >= 1: the one
/// `latest` names is never removed).
void prune_checkpoints(const std::string& run_dir, int64_t keep);

}  // namespace egowam::run
