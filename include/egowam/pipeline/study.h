#pragma once
// The controlled study on the simulator (paper Sec. 5, Q1-Q3): collect robot and human data,
// pretrain the encoders, prepare world targets, train every arm (same backbone, action head,
// mixture, steps and seed; only the world head and the human data differ), evaluate each on
// the id and ood splits, and write study/<name>/report.md with figures. Every stage leaves a
// completion marker (a dataset manifest, a weights file, a finished checkpoint, an eval
// summary), so a rerun skips what is complete and redoes only what is not. Torch-free header.
#include <iosfwd>
#include <string>
#include <vector>

namespace egowam::pipeline {

/// One arm of the study.
struct StudyArm {
  std::string name;    ///< e.g. "wam_flow3d_wild"
  std::string label;   ///< e.g. "WAM-3D-Flow + wild human"
  std::string head;    ///< none | pixel | dino | flow3d
  /// The second embodiment's data: "" (robot only) | indomain | wild | unaligned | steady
  /// (human regimes; steady: the wild episodes with the head kept on the task) | relabel (the control: other robot lab episodes relabelled as embodiment
  /// 'relabel', with its own stems and stats: co-training with zero embodiment gap).
  std::string human;
  /// Pixel-PT: the world head starts from runs/pixel_pretrain, a world-loss-only
  /// (model.action_weight = 0) pixel run on every frame of the study's data.
  bool pretrained_head = false;
  /// Added to the config's seed for training: the arm's training seed k of study.seeds (its
  /// instance "<name>_s<k>"; k = 0 is the arm's own name). Same data for every k.
  int train_seed = 0;
  /// The arm this instance repeats with another training seed ("" for seed 0).
  std::string repeats;
  /// A one-factor control (study.control_seeds seeds instead of study.seeds).
  bool control = false;
  /// Robot-only at the co-trained arms' batch: train.batch.robot = robot + human batch.
  bool cotrain_batch = false;
  /// The human's action loss weight (model.embodiments.human.action_loss_weight): 0 lets the
  /// human data train the world head only (the world channel alone).
  double human_action_weight = 1.0;
};

/// The arms of `selection` (seed 0 of each): "core", "heads", "ablation", "all", or a comma
/// list of arm names. core: robot-only BC, BC + wild, WAM-3D-Flow + wild and the one-factor
/// controls; heads: core with the pixel and DINO heads (wild and robot-only); ablation: the
/// unaligned-human ablation (robot-only, BC + aligned wild, BC + unaligned, WAM-3D-Flow +
/// unaligned).
std::vector<StudyArm> study_arms(const std::string& selection);

/// Each arm's training seeds as instances: seeds 0 .. n-1 with n = `seeds` (controls:
/// `control_seeds`), named "<arm>" for seed 0 and "<arm>_s<k>" after.
std::vector<StudyArm> seed_instances(const std::vector<StudyArm>& arms, int seeds, int control_seeds);

/// One comparison the report makes: arm a against arm b, which differ in `factor` only.
struct StudyComparison {
  std::string a, b, factor;
  /// The paper's claim, when this comparison tests one: the sign it predicts (+1: a above b,
  /// -1: below) and its claim text; 0 for a comparison no claim is about.
  int claim_sign = 0;
  std::string claim;
};

/// The comparisons among `arms` (by base name) the report tests, in report order; both arms of
/// each are present.
std::vector<StudyComparison> study_comparisons(const std::vector<StudyArm>& arms);

struct StudyOptions {
  std::string preset = "smoke";  ///< smoke | sim-small | paper (or a YAML path)
  std::string task = "cup-on-saucer";
  std::string arms = "core";
  std::string out;               ///< default: study/<preset>-<task>
  std::vector<std::string> overrides;
  /// Stages at once after data collection (0: one per core), each a copy of this program with
  /// its share of the cores: two single-threaded trainings here do ~1.7x the work of one on
  /// both cores. 1 runs every stage in this process. Results do not depend on it beyond
  /// floating-point rounding of the thread count.
  int jobs = 1;
  /// Run only this stage ("prepare", "train <arm>", "eval <arm>/<split>") and return: how a
  /// study with jobs > 1 runs its stages (an empty result).
  std::string stage;
  /// The program the stage processes run (empty: this one, /proc/self/exe) and the global
  /// options it gets before the verb (e.g. --allow-unknown).
  std::string program;
  std::vector<std::string> program_args;
  /// The pilot that sizes a study: the primary comparison's two arms on study.pilot.seeds
  /// training seeds, evaluated on study.pilot.episodes calibration episodes (split calib, seeds
  /// no split uses); writes pilot.md and pilot.json (variance components and the seeds x
  /// episodes a given effect needs) instead of the report. Its runs are the study's own.
  bool pilot = false;
  /// Where the stages run: "local" (processes on this machine, --jobs at once) or "slurm" (each
  /// stage one sbatch job with afterok dependencies, a last job writing the report;
  /// docs/cluster.md). With slurm the command returns once everything is queued, unless `wait`.
  std::string launcher = "local";
  bool wait = false;
  /// More sbatch arguments for every job (after the study.slurm.* ones).
  std::vector<std::string> sbatch_args;
};

struct StudyResult {
  std::string dir, report;  ///< report: report.md, or pilot.md for a pilot
  double seconds = 0;
};

/// Runs (or resumes) the study and writes its report.
StudyResult run_study(const StudyOptions& options);

/// `egowam study --status DIR`: every stage the study queued on SLURM with its state (done,
/// pending, running, failed, cancelled, timeout), job id, elapsed time and log, as a table on
/// `out`; true when all are done.
bool study_status(const std::string& dir, std::ostream& out);
/// `egowam study --cancel DIR`: scancel of every queued or running job of the study; returns
/// how many.
int study_cancel(const std::string& dir);

}  // namespace egowam::pipeline
