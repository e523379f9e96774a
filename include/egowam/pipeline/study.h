#pragma once
// The controlled study on the simulator (paper Sec. 5, Q1-Q3): collect robot and human data,
// pretrain the encoders, prepare world targets, train every arm (same backbone, action head,
// mixture, steps and seed; only the world head and the human data differ), evaluate each on
// the id and ood splits, and write study/<name>/report.md with figures. Every stage leaves a
// completion marker (a dataset manifest, a weights file, a finished checkpoint, an eval
// summary), so a rerun skips what is complete and redoes only what is not. Torch-free header.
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
  /// Added to the config's seed for training (a second training seed of an arm; same data).
  int train_seed = 0;
  /// The arm this one repeats with another training seed ("" for a first seed).
  std::string repeats;
};

/// The arms of `selection`: "core", "all", or a comma list of arm names.
std::vector<StudyArm> study_arms(const std::string& selection);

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
};

struct StudyResult {
  std::string dir, report;
  double seconds = 0;
};

/// Runs (or resumes) the study and writes its report.
StudyResult run_study(const StudyOptions& options);

}  // namespace egowam::pipeline
