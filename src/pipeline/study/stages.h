#pragma once
// The study's stages: each does its work unless its completion marker is there (a dataset
// manifest, a finished checkpoint, an analysis file) and records the time it took in
// <study>/timings.json. Private to src/pipeline/study/.
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>

#include "egowam/pipeline/study_findings.h"
#include "pipeline/study/plan.h"

namespace egowam::pipeline::study {

double seconds_since(std::chrono::steady_clock::time_point start);

/// Appends one stage that did work to <study>/timings.json: the study's compute time summed over
/// invocations (a resumed stage adds its second part; skipped stages add nothing).
void record_stage(const Plan& p, const std::string& stage, double seconds);

/// Runs one stage that does work and records its time (not when it throws).
template <typename F>
auto timed(const Plan& p, const std::string& stage, F&& run) {
  const auto start = std::chrono::steady_clock::now();
  auto result = run();
  record_stage(p, stage, seconds_since(start));
  return result;
}

/// Collects data/<name> unless its manifest (written last) lists `episodes` at the plan's placement.
void ensure_dataset(const Plan& p, const std::string& name, const std::string& embodiment, const std::string& style,
                    const std::string& scenes, int episodes, uint64_t seed);
/// The relabel control's data: as many robot lab episodes as the robot's dataset, from other
/// seeds, relabelled as embodiment 'relabel' (collected into robot_other, then copied).
void ensure_relabel(const Plan& p);
/// Whether encoders/<name>.safetensors exists and was pretrained under the plan's
/// `section` (the encoder's pretraining keys), seed and on these datasets as they are now
/// (encoders/<name>.provenance.json); logs what changed when not.
bool encoder_current(const Plan& p, const std::string& name, const std::string& section,
                     const std::vector<std::string>& datasets);
/// Writes encoders/<name>.provenance.json after a pretraining.
void record_encoder(const Plan& p, const std::string& name, const std::string& section,
                    const std::vector<std::string>& datasets);
/// The config of one arm: the preset plus the arm's head and data.
Config arm_config(const Plan& p, const StudyArm& arm);
/// Trains runs/<run> to `steps` unless it is there: resumes one with a checkpoint, restarts
/// one without (from the config `make_config` builds).
void ensure_run(const Plan& p, const std::string& run, int64_t steps, const std::function<Config()>& make_config,
                const std::string& what);
/// Whether runs/<run> holds `steps` steps trained under `want` (ensure_run would skip it).
bool run_current(const Plan& p, const std::string& run, int64_t steps, const Config& want);
/// A pretrained-head arm's start (Pixel-PT): `head` (with the trunk and stems) trained on the
/// world loss alone over the robot data and every human regime of the study, into
/// runs/<head>_pretrain.
void ensure_head_pretrain(const Plan& p, const std::string& head, const std::set<std::string>& humans);
/// Evaluates one arm on one split (blind: with black images, into eval/<arm>_<split>_blind)
/// unless eval/<arm>_<split>/summary.json holds as many episodes as the plan asks for under the
/// options it would use now; returns the summary.
nlohmann::json ensure_eval(const Plan& p, const StudyArm& arm, const std::string& split, bool blind = false);
/// Whether the arm has a checkpoint and ensure_eval would skip this split.
bool eval_current(const Plan& p, const StudyArm& arm, const std::string& split, bool blind = false);

/// An arm x seed's summaries (split -> summary.json; blind: its blind evaluations) and
/// analysis/<arm>.json (embedding, world samples; first seeds only).
struct ArmResult : ArmSummaries {
  std::map<std::string, nlohmann::json> blind;
  nlohmann::json analysis;
};

/// Trunk-embedding projection (co-trained arms) and world-head samples (WAM arms) of one arm,
/// computed once into analysis/<arm>.json and figures/{embed,world}_<arm>.png.
nlohmann::json analyse_arm(const Plan& p, const StudyArm& arm);

}  // namespace egowam::pipeline::study
