#include "pipeline/study/plan.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "egowam/core/error.h"
#include "egowam/model/model_config.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/targets/target_kind.h"
#include "egowam/train/loader_options.h"
#include "egowam/train/trainer.h"

namespace egowam::pipeline::study {

const std::vector<StudyArm>& all_arms() {
  // name, label, head, human data, Pixel-PT, train seed, repeats, control, co-trained batch,
  // human action weight.
  static const std::vector<StudyArm> arms = {
      {"bc_robot", "BC (robot only)", "none", "", false, 0, "", false, false, 1.0},
      {"bc_robot_cobatch", "BC (robot only), co-trained batch", "none", "", false, 0, "", true, true, 1.0},
      {"wam_flow3d_robot", "WAM-3D-Flow (robot only)", "flow3d", "", false, 0, "", true, false, 1.0},
      {"wam_pixel_robot", "WAM-Pixel (robot only)", "pixel", "", false, 0, "", true, false, 1.0},
      {"wam_dino_robot", "WAM-DINO (robot only)", "dino", "", false, 0, "", true, false, 1.0},
      // Not the machinery at zero gap: a second, fresh set of robot demos relabelled as another
      // embodiment, i.e. perfectly aligned extra data, the ceiling for what human data can add.
      {"bc_relabel", "BC + more robot demos as a 2nd embodiment (aligned-data ceiling)", "none", "relabel", false, 0,
       "", true, false, 1.0},
      {"bc_wild", "BC + wild human", "none", "wild", false, 0, "", false, false, 1.0},
      {"wam_pixel_wild", "WAM-Pixel + wild human", "pixel", "wild", false, 0, "", false, false, 1.0},
      {"wam_pixelpt_wild", "WAM-Pixel-PT + wild human", "pixel", "wild", true, 0, "", false, false, 1.0},
      {"wam_dino_wild", "WAM-DINO + wild human", "dino", "wild", false, 0, "", false, false, 1.0},
      {"wam_flow3d_wild", "WAM-3D-Flow + wild human", "flow3d", "wild", false, 0, "", false, false, 1.0},
      {"wam_flow2d_wild", "WAM-2D-Flow + wild human (image plane, not stabilised)", "flow2d", "wild", false, 0, "", false, false, 1.0},
      {"wam_flow3d_wild_world", "WAM-3D-Flow + wild human, world channel only", "flow3d", "wild", false, 0, "", true,
       false, 0.0},
      {"bc_unaligned", "BC + unaligned human", "none", "unaligned", false, 0, "", false, false, 1.0},
      {"wam_flow3d_unaligned", "WAM-3D-Flow + unaligned human", "flow3d", "unaligned", false, 0, "", false, false, 1.0},
      {"bc_steady", "BC + steady-head wild human", "none", "steady", false, 0, "", false, false, 1.0},
      {"bc_indomain", "BC + in-domain human", "none", "indomain", false, 0, "", false, false, 1.0},
      {"wam_pixel_indomain", "WAM-Pixel + in-domain human", "pixel", "indomain", false, 0, "", false, false, 1.0},
      {"wam_dino_indomain", "WAM-DINO + in-domain human", "dino", "indomain", false, 0, "", false, false, 1.0},
      {"wam_flow3d_indomain", "WAM-3D-Flow + in-domain human", "flow3d", "indomain", false, 0, "", false, false, 1.0},
  };
  return arms;
}

const std::map<std::string, std::vector<std::string>>& named_arm_sets() {
  static const std::map<std::string, std::vector<std::string>> named = {
      {"core",
       {"bc_robot", "bc_wild", "wam_flow3d_wild", "bc_robot_cobatch", "wam_flow3d_robot", "wam_flow3d_wild_world",
        "bc_relabel"}},
      {"heads",
       {"bc_robot", "bc_wild", "wam_flow3d_wild", "bc_robot_cobatch", "wam_flow3d_robot", "wam_flow3d_wild_world",
        "bc_relabel", "wam_pixel_wild", "wam_dino_wild", "wam_pixel_robot", "wam_dino_robot"}},
      {"ablation", {"bc_robot", "bc_wild", "bc_unaligned", "wam_flow3d_unaligned"}},
  };  return named;
}

const std::vector<StudyComparison>& all_comparisons() {
  // a, b, the one factor they differ in, the paper's predicted sign (0: no claim) and claim.
  static const std::vector<StudyComparison> all = {
      {"wam_flow3d_wild", "bc_wild", "world head (3D flow, with its future tokens)", +1,
       "WAM-3D-Flow co-trained with wild human data beats BC co-trained with it"},
      {"wam_dino_wild", "bc_wild", "world head (DINO, with its future tokens)", +1,
       "WAM-DINO co-trained with wild human data beats BC co-trained with it"},
      {"wam_pixel_wild", "bc_wild", "world head (pixel VAE latents, with its future tokens)", 0, ""},
      {"wam_pixelpt_wild", "wam_pixel_wild", "the pixel head's video-prediction pretraining", 0, ""},
      {"wam_flow3d_wild", "wam_flow3d_robot", "wild human data added to the 3D-flow WAM", +1,
       "wild human data helps a WAM (3D flow) over the same WAM on robot data alone"},
      {"wam_dino_wild", "wam_dino_robot", "wild human data added to the DINO WAM", 0, ""},
      {"wam_pixel_wild", "wam_pixel_robot", "wild human data added to the pixel WAM", 0, ""},
      {"wam_flow3d_wild_world", "wam_flow3d_robot", "wild human data through the world head only (human action weight 0)",
       +1, "the world channel alone carries transfer from wild human data"},
      {"wam_flow3d_wild", "wam_flow3d_wild_world", "the human's action loss (weight 1 vs 0)", 0, ""},
      {"bc_wild", "bc_robot_cobatch", "the human batch's share of each step's samples from wild humans, not the robot",
       0, ""},
      {"bc_wild", "bc_robot", "wild human data added to BC (a human batch beside the robot's)", 0, ""},
      {"bc_robot_cobatch", "bc_robot", "robot batch = the co-trained arms' robot + human batch", 0, ""},
      {"wam_flow3d_robot", "bc_robot", "world head (3D flow) on robot data alone", 0, ""},
      {"wam_dino_robot", "bc_robot", "world head (DINO) on robot data alone", 0, ""},
      {"wam_pixel_robot", "bc_robot", "world head (pixel) on robot data alone", 0, ""},
      {"bc_relabel", "bc_robot", "as many more robot demos, as a 2nd embodiment (aligned-data ceiling)", 0, ""},
      {"bc_unaligned", "bc_robot", "unaligned human data added to BC", -1,
       "unaligned human data drags BC below robot-only BC"},
      {"bc_unaligned", "bc_wild", "unaligned instead of aligned human behaviour", 0, ""},
      {"wam_flow3d_unaligned", "bc_unaligned", "world head (3D flow) with unaligned human data", +1,
       "a WAM (3D flow) withstands unaligned human data better than BC"},
      {"bc_steady", "bc_wild", "the wearer's head kept on the task", 0, ""},
      {"bc_indomain", "bc_robot", "in-domain human data added to BC", 0, ""},
      {"wam_flow3d_indomain", "bc_indomain", "world head (3D flow) with in-domain human data", 0, ""},
      {"wam_dino_indomain", "bc_indomain", "world head (DINO) with in-domain human data", 0, ""},
      {"wam_pixel_indomain", "bc_indomain", "world head (pixel) with in-domain human data", 0, ""},
      {"wam_flow3d_wild", "wam_flow2d_wild", "camera stabilisation of the flow target (3D, stabilised vs image plane)",
       0, ""},
  };  return all;
}

Plan make_plan(const StudyOptions& options) {
  Plan p;
  p.config = Config::load(options.preset);
  p.config.apply_overrides(options.overrides);
  const Config& c = p.config;
  p.task = options.task;
  std::string preset_name = std::filesystem::path(options.preset).stem().string();
  p.dir = options.out.empty() ? fs::join("study", preset_name + "-" + options.task) : options.out;
  p.robot_episodes = c.get<int>("study.robot_episodes", 4);
  p.indomain_episodes = c.get<int>("study.human_indomain_episodes", p.robot_episodes);
  p.wild_episodes = c.get<int>("study.human_wild_episodes", 10 * p.robot_episodes);
  p.unaligned_episodes = c.get<int>("study.human_unaligned_episodes", p.wild_episodes);
  p.eval_episodes = c.get<int>("study.eval_episodes", 20);
  if (c.has("study.splits")) p.splits = c.get<std::vector<std::string>>("study.splits");
  for (const auto& s : p.splits)
    check(s == "id" || s == "wild" || s == "ood" || s == "wide", c.source(), ": study.splits has '", s,
          "' (id | wild | ood | wide)");
  check(!p.splits.empty() && p.splits.front() == "id", c.source(), ": study.splits must start with id");
  p.eval_videos = c.get<int>("study.eval_videos", 1);
  p.eval_max_duration_s = c.get<double>("study.eval_max_duration_s", 0.0);  // <= 0: the task's limit
  p.image_size = c.get<int>("study.image_size", 64);
  p.tracks = c.get<int>("study.tracks", 256);
  p.placement = c.get<double>("study.placement", 1.0);
  check(p.placement >= 0 && p.placement <= 1, c.source(), ": study.placement = ", p.placement, " must be in [0, 1]");
  p.human_placement = c.get<double>("study.human_placement", p.placement);
  check(p.human_placement >= 0 && p.human_placement <= 1, c.source(), ": study.human_placement = ", p.human_placement,
        " must be in [0, 1]");
  p.wide_placement = c.get<double>("study.wide_placement", 1.0);
  check(p.wide_placement >= 0 && p.wide_placement <= 1, c.source(), ": study.wide_placement = ", p.wide_placement,
        " must be in [0, 1]");
  p.seeds = c.get<int>("study.seeds", p.seeds);
  check(p.seeds >= 1, c.source(), ": study.seeds = ", p.seeds, " must be at least 1");
  p.control_seeds = c.get<int>("study.control_seeds", p.seeds);
  check(p.control_seeds >= 1 && p.control_seeds <= p.seeds, c.source(), ": study.control_seeds = ", p.control_seeds,
        " must be in [1, study.seeds = ", p.seeds, "]");
  p.primary_a = c.get<std::string>("study.primary.a", p.primary_a);
  p.primary_b = c.get<std::string>("study.primary.b", p.primary_b);
  p.primary_split = c.get<std::string>("study.primary.split", p.primary_split);
  check(std::find(p.splits.begin(), p.splits.end(), p.primary_split) != p.splits.end(), c.source(),
        ": study.primary.split = '", p.primary_split, "' is not among study.splits");
  for (const auto& name : {p.primary_a, p.primary_b})
    check(std::any_of(all_arms().begin(), all_arms().end(), [&](const StudyArm& a) { return a.name == name; }),
          c.source(), ": study.primary names arm '", name, "', which the study does not have");
  check(p.primary_a != p.primary_b, c.source(), ": study.primary compares arm '", p.primary_a, "' with itself");
  p.paper_effect = c.get<double>("study.paper_effect", p.paper_effect);
  check(p.paper_effect > 0 && p.paper_effect <= 1, c.source(), ": study.paper_effect = ", p.paper_effect,
        " must be in (0, 1] (absolute success)");
  if (c.has("study.blind_arms")) p.blind_arms = c.get<std::vector<std::string>>("study.blind_arms");
  for (const auto& name : p.blind_arms)
    check(std::any_of(all_arms().begin(), all_arms().end(), [&](const StudyArm& a) { return a.name == name; }),
          c.source(), ": study.blind_arms names arm '", name, "', which the study does not have");
  // Each stage's job under --launcher slurm (docs/cluster.md).
  p.slurm.partition = c.get<std::string>("study.slurm.partition", "");
  p.slurm.account = c.get<std::string>("study.slurm.account", "");
  p.slurm.time = c.get<std::string>("study.slurm.time", "");
  p.slurm.mem = c.get<std::string>("study.slurm.mem", "");
  p.slurm.gres = c.get<std::string>("study.slurm.gres", "");
  p.slurm.cpus = c.get<int>("study.slurm.cpus", 1);
  p.slurm.tasks = c.get<int>("study.slurm.tasks", 1);
  check(p.slurm.tasks >= 1 && p.slurm.tasks <= 1024, c.source(), ": study.slurm.tasks = ", p.slurm.tasks,
        " must be 1..1024 (data-parallel ranks of each training stage under srun)");
  check(p.slurm.cpus >= 1 && p.slurm.cpus <= 1024, c.source(), ": study.slurm.cpus = ", p.slurm.cpus,
        " must be 1..1024 (each stage's cores, and its --threads)");
  p.blind_seeds = c.get<int>("study.blind_seeds", p.blind_seeds);
  check(p.blind_seeds >= 0, c.source(), ": study.blind_seeds = ", p.blind_seeds, " must be >= 0");
  p.pilot_seeds = c.get<int>("study.pilot.seeds", p.pilot_seeds);
  p.pilot_episodes = c.get<int>("study.pilot.episodes", p.pilot_episodes);
  check(p.pilot_seeds >= 2, c.source(), ": study.pilot.seeds = ", p.pilot_seeds, " must be at least 2");
  check(p.pilot_episodes >= 2, c.source(), ": study.pilot.episodes = ", p.pilot_episodes, " must be at least 2");
  p.seed = c.get<uint64_t>("seed", 0);
  check(p.robot_episodes > 0, c.source(), ": study.robot_episodes = ", p.robot_episodes, " must be positive");
  check(p.eval_episodes > 0, c.source(), ": study.eval_episodes = ", p.eval_episodes, " must be positive");
  p.heldout_episodes = c.get<int>("study.heldout_episodes", p.heldout_episodes);
  p.heldout_samples = c.get<int>("study.heldout_samples", p.heldout_samples);
  p.embed_points = c.get<int64_t>("study.embed_points", p.embed_points);
  p.embed_k = c.get<int>("study.embed_k", p.embed_k);
  p.world_samples = c.get<int>("study.world_samples", p.world_samples);
  p.train_steps = train::TrainerOptions::from_config(c).steps;
  p.head_pretrain_steps = c.get<int64_t>("study.pixel_pretrain_steps", p.train_steps);
  check(p.heldout_episodes > 0, c.source(), ": study.heldout_episodes = ", p.heldout_episodes, " must be positive");
  const model::ModelConfig model = model::ModelConfig::from_config(c);
  p.loss_weighting = model.loss_weighting == model::LossWeighting::kSample ? "sample" : "embodiment";
  p.world_sampler_steps = model.world.steps;
  const auto loader = train::LoaderOptions::from_config(c, {"robot", "human"});
  p.robot_batch = loader.batch_size.at("robot");
  p.human_batch = loader.batch_size.at("human");
  return p;
}

std::string Plan::target_encoder(const std::string& kind) const { return encoder(targets::target_kind(kind).encoder); }

void set_encoder_weights(Config& config, const Plan& p, const std::string& head) {
  const std::string& kind = model::world_head(head).target;
  if (kind.empty()) return;
  const targets::TargetKind& entry = targets::target_kind(kind);
  if (!entry.encoder.empty()) config.set(entry.weights_key, p.encoder(entry.encoder));
}

std::string cached_kind(const std::string& head) {
  const std::string& kind = model::world_head(head).target;
  return !kind.empty() && !targets::target_kind(kind).cache_array.empty() ? kind : std::string();
}

std::map<std::string, std::set<std::string>> target_needs(const std::vector<StudyArm>& arms) {
  std::map<std::string, std::set<std::string>> needs;
  std::set<std::string> pretrained;  // the cached kinds of heads an arm's pretraining trains
  for (const auto& a : arms)
    if (a.pretrained_head && !cached_kind(a.head).empty()) pretrained.insert(cached_kind(a.head));
  for (const auto& a : arms) {
    const std::string kind = cached_kind(a.head);
    if (!kind.empty()) {
      needs[""].insert(kind);
      if (!a.human.empty()) needs[a.human].insert(kind);
    }
    if (!a.human.empty() && a.human != "relabel") needs[a.human].insert(pretrained.begin(), pretrained.end());
  }
  if (!pretrained.empty()) needs[""].insert(pretrained.begin(), pretrained.end());
  for (auto it = needs.begin(); it != needs.end();) it = it->second.empty() ? needs.erase(it) : std::next(it);
  return needs;
}

}  // namespace egowam::pipeline::study
