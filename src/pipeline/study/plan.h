#pragma once
// The study's plan: every `study.*` key (and the training settings the study and its report
// need) read once, with one default each, and the folder layout of a study. Private to
// src/pipeline/study/.
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/pipeline/study.h"
#include "pipeline/study/slurm.h"

namespace egowam::pipeline::study {

// Study-wide settings.
struct Plan {
  Config config;
  std::string dir, task;
  int robot_episodes = 0, indomain_episodes = 0, wild_episodes = 0, unaligned_episodes = 0;
  int eval_episodes = 0, eval_videos = 0, image_size = 0, tracks = 0;
  double eval_max_duration_s = 0;
  double placement = 1.0;  // study.placement: object placement range scale of the robot data and the splits
  double human_placement = 1.0;  // study.human_placement (default: placement): the human data's
  double wide_placement = 1.0;   // study.wide_placement: the wide split's (spatial generalisation)
  uint64_t seed = 0;
  std::vector<std::string> splits{"id", "wild", "ood"};  // study.splits
  int seeds = 1;          // study.seeds: training seeds of every arm (the unit of analysis)
  int control_seeds = 1;  // study.control_seeds (default: seeds): of the one-factor controls
  // study.primary: the one comparison tested alone at 5 %, named before the run.
  std::string primary_a = "wam_flow3d_wild", primary_b = "bc_wild", primary_split = "id";
  double paper_effect = 0.08;  // study.paper_effect: the paper's smallest effect, absolute success
  std::vector<std::string> blind_arms{"bc_robot", "wam_flow3d_wild"};  // study.blind_arms
  int blind_seeds = 1;    // study.blind_seeds: training seeds of each blind arm evaluated blind
  int pilot_seeds = 6;    // study.pilot.seeds
  int pilot_episodes = 100;  // study.pilot.episodes (split calib)
  int heldout_episodes = 10;     // study.heldout_episodes: frames no arm trains on (world fit)
  int heldout_samples = 64;      // study.heldout_samples
  int64_t embed_points = 200;    // study.embed_points
  int embed_k = 10;              // study.embed_k
  int world_samples = 4;         // study.world_samples
  int64_t train_steps = 0;       // train.steps (the trainer's default)
  int64_t head_pretrain_steps = 0;  // study.pixel_pretrain_steps (default: train.steps)
  // Shown in the report (read through their owners' parsers).
  std::string loss_weighting;
  int64_t robot_batch = 0, human_batch = 0;
  int64_t world_sampler_steps = 0;
  // Execution, not the study's definition.
  int eval_workers = 0;  // rollout threads per evaluation (0: every core)
  SlurmResources slurm;  // study.slurm.*: each stage job's resources under --launcher slurm

  std::string dataset(const std::string& name) const { return fs::join(fs::join(dir, "data"), name); }
  /// The dataset of a second-embodiment regime: human_<regime>, or robot_relabel.
  std::string regime_dataset(const std::string& regime) const {
    return dataset(regime == "relabel" ? "robot_relabel" : "human_" + regime);
  }
  std::string encoder(const std::string& name) const { return fs::join(fs::join(dir, "encoders"), name + ".safetensors"); }
  /// The encoder whose outputs a cached world-target kind is (its registry entry names it).
  std::string target_encoder(const std::string& kind) const;
  /// The run a head's video-prediction pretraining writes (the Pixel-PT arm's start).
  std::string head_pretrain_run(const std::string& head) const { return head + "_pretrain"; }
  std::string run(const std::string& arm) const { return fs::join(fs::join(dir, "runs"), arm); }
  std::string eval(const std::string& arm, const std::string& split, bool blind = false) const {
    return fs::join(fs::join(dir, "eval"), arm + "_" + split + (blind ? "_blind" : ""));
  }
  /// The placement range of a split's episodes: wide_placement for wide, else placement.
  double split_placement(const std::string& split) const { return split == "wide" ? wide_placement : placement; }
};

/// Reads and validates the preset plus overrides; errors name the file, key and value.
Plan make_plan(const StudyOptions& options);

/// Every arm the study knows, in report order.
const std::vector<StudyArm>& all_arms();
/// The named selections of `--arms` (core, heads, ablation), each a list of arm names.
const std::map<std::string, std::vector<std::string>>& named_arm_sets();
/// Every comparison the report may make, each between two arms that differ in one factor.
const std::vector<StudyComparison>& all_comparisons();
/// Sets the weights key of the encoder `head`'s target kind reads to the study's encoder (no-op
/// for heads whose kind has no encoder).
void set_encoder_weights(Config& config, const Plan& p, const std::string& head);

/// The cached world-target kind a head trains on ("" for none, and for kinds the loader
/// computes from point tracks, like flow3d): the head's registry entry names it.
std::string cached_kind(const std::string& head);

/// The cached target kinds each training dataset of `arms` needs, by regime ("" = the robot's
/// data, else a second-embodiment regime; a regime that needs none is absent): every arm's kind
/// on its own regime and on the robot's data, and with a pretrained-head arm (Pixel-PT) its
/// head's kind on every dataset the pretraining reads, the robot's and the human regimes' (never the relabel control's, which
/// trains no encoder targets and has no horizon of its own in the presets).
std::map<std::string, std::set<std::string>> target_needs(const std::vector<StudyArm>& arms);

}  // namespace egowam::pipeline::study
