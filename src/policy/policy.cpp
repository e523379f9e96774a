#include "egowam/policy/policy.h"

#include <ATen/CPUGeneratorImpl.h>

#include "egowam/core/allocator.h"
#include "egowam/core/device.h"
#include "egowam/core/fs.h"
#include "egowam/core/runtime.h"
#include "egowam/data/action_chunk.h"
#include "egowam/data/normalizer.h"
#include "egowam/geometry/se3.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/wam.h"

namespace egowam::policy {

struct NoiseStream::Impl {
  at::Generator generator;
};

NoiseStream::NoiseStream(uint64_t seed) : impl_(std::make_shared<Impl>()) { reseed(seed); }
void NoiseStream::reseed(uint64_t seed) { impl_->generator = at::make_generator<at::CPUGeneratorImpl>(seed); }

struct Policy::Impl {
  std::string dir;
  model::Wam wam = nullptr;
  data::NormalizerStats stats;
  NoiseStream noise;
  int64_t steps = 10;
  bool ema = false;
  data::RotationRep rotation = data::RotationRep::kYpr;
  torch::Device device{torch::kCPU};

  // [H, W, 3] uint8 -> [1, 3, h, w] float in [0, 1] at the model's image size.
  torch::Tensor image(const ImageU8& img, const std::string& what) const {
    const auto& m = wam->config();
    check(img.data != nullptr && img.height > 0 && img.width > 0, dir, ": observation ", what, " image is empty");
    auto hwc = torch::from_blob(const_cast<uint8_t*>(img.data), {img.height, img.width, 3}, torch::kUInt8);
    auto x = hwc.to(device).permute({2, 0, 1}).unsqueeze(0).to(torch::kFloat) / 255.0;  // [1, 3, H, W]
    if (img.height != m.image_height || img.width != m.image_width)
      x = torch::nn::functional::interpolate(
          x, torch::nn::functional::InterpolateFuncOptions()
                 .size(std::vector<int64_t>{m.image_height, m.image_width})
                 .mode(torch::kBilinear)
                 .align_corners(false));
    return x;
  }
};

Policy::Policy(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Policy::Policy(Policy&&) noexcept = default;
Policy& Policy::operator=(Policy&&) noexcept = default;
Policy::~Policy() = default;

Policy Policy::load(const std::string& dir, const PolicyOptions& options) {
  tune_allocator();  // once per process; the CLI has done it already
  if (options.threads > 0) configure_runtime(options.threads);
  auto impl = std::make_unique<Impl>();
  impl->dir = dir;
  Config config = model::load_checkpoint_config(dir);
  auto m = model::ModelConfig::from_config(config);
  impl->wam = model::Wam(m, /*with_world_head=*/false);
  impl->ema = model::load_inference_weights(
      dir, *impl->wam, model::parse_inference_weights(options.weights, "policy weights"));
  impl->wam->eval();
  impl->device = parse_device(options.device, dir + ": policy device");
  impl->wam->to(impl->device);
  model::pack_convolutions(*impl->wam);  // the weights stay fixed from here on
  impl->stats = data::NormalizerStats::load(fs::join(dir, "stats.json"));
  impl->stats.check_rotation(data::to_string(data::rotation_rep_from_config(config)), config.source() + ": data.rotation");
  for (const auto& e : m.embodiments) {
    const std::string stats_file = fs::join(dir, "stats.json");
    check(impl->stats.at(e.name, "action").dims() == m.action_dim, stats_file, ": embodiments.", e.name,
          ".action has ", impl->stats.at(e.name, "action").dims(), " dims, model.action_dim = ", m.action_dim);
    check(impl->stats.at(e.name, "proprio").dims() == e.proprio_dim, stats_file, ": embodiments.", e.name,
          ".proprio has ", impl->stats.at(e.name, "proprio").dims(), " dims, model.embodiments.", e.name,
          ".proprio_dim = ", e.proprio_dim);
  }
  impl->rotation = data::rotation_rep_from_config(config);
  check(data::step_dims(impl->rotation) == m.action_dim, dir, ": model.action_dim = ", m.action_dim,
        " does not match data.rotation (", data::step_dims(impl->rotation), " values per step)");
  impl->steps = options.steps > 0 ? options.steps : m.action_head.steps;
  impl->noise.reseed(options.seed);
  // The same convolution kernels as a process that trains (core/runtime.h), so a policy acts
  // alike in every process; after the checks, so bad input stays a one-line error.
  guard_convolution_gradients();
  return Policy(std::move(impl));
}

WorldSteps Policy::world_poses(const ActionChunk& chunk, const Eigen::Matrix4d& T_world_cam_matrix) const {
  check(chunk.dims == data::step_dims(impl_->rotation), impl_->dir, ": chunk has ", chunk.dims,
        " values per step, data.rotation expects ", data::step_dims(impl_->rotation));
  const auto T_world_cam = geo::SE3::from_matrix(T_world_cam_matrix, "policy: T_world_cam");
  WorldSteps out;
  for (int64_t i = 0; i < chunk.steps; ++i) {
    auto step = data::decode_step(chunk.values.data() + i * chunk.dims, impl_->rotation, "policy chunk step");
    WorldStep w;
    w.T_world_ee_left = (T_world_cam * step.T_cam_ee_left).matrix();
    w.T_world_ee_right = (T_world_cam * step.T_cam_ee_right).matrix();
    w.gripper_left = step.gripper_left;
    w.gripper_right = step.gripper_right;
    out.push_back(w);
  }
  return out;
}

void Policy::reseed(uint64_t seed) { impl_->noise.reseed(seed); }

ActionChunk Policy::act(const Observation& obs) { return act(obs, impl_->noise); }

ActionChunk Policy::act(const Observation& obs, NoiseStream& noise_stream) {
  return act_batch({&obs}, {&noise_stream}).front();
}

std::vector<ActionChunk> Policy::act_batch(const std::vector<const Observation*>& observations,
                                           const std::vector<NoiseStream*>& noise_streams) {
  auto& p = *impl_;
  const auto& m = p.wam->config();
  check(!observations.empty() && observations.size() == noise_streams.size(), p.dir, ": act_batch needs one noise stream per observation, got ",
        observations.size(), " observations and ", noise_streams.size(), " streams");
  const std::string& embodiment = observations.front()->embodiment;
  const auto& spec = m.embodiment(embodiment);  // throws for an embodiment without stems
  const int64_t B = static_cast<int64_t>(observations.size());
  c10::InferenceMode inference;  // no autograd or version-counter bookkeeping; the chunks are copied out below
  std::vector<torch::Tensor> ego, wrist, noise;
  std::vector<float> proprio;
  proprio.reserve(static_cast<size_t>(B * spec.proprio_dim));
  for (int64_t b = 0; b < B; ++b) {
    const Observation& obs = *observations[static_cast<size_t>(b)];
    check(obs.embodiment == embodiment, p.dir, ": act_batch takes one embodiment, got '", embodiment, "' and '",
          obs.embodiment, "'");
    ego.push_back(p.image(obs.ego, "ego"));
    if (spec.wrist_cameras > 0) {
      check(static_cast<int64_t>(obs.wrist.size()) == spec.wrist_cameras, p.dir, ": embodiment '", obs.embodiment,
            "' needs ", spec.wrist_cameras, " wrist images (left, right), the observation has ", obs.wrist.size());
      wrist.push_back(torch::stack({p.image(obs.wrist[0], "wrist_left"), p.image(obs.wrist[1], "wrist_right")}, 1));
    } else {
      check(obs.wrist.empty(), p.dir, ": embodiment '", obs.embodiment, "' has no wrist cameras, the observation has ",
            obs.wrist.size(), " wrist images");
    }
    check(static_cast<int64_t>(obs.proprio.size()) == spec.proprio_dim, p.dir, ": observation proprio has ",
          obs.proprio.size(), " values, embodiment '", obs.embodiment, "' expects ", spec.proprio_dim);
    proprio.insert(proprio.end(), obs.proprio.begin(), obs.proprio.end());
    // Each observation's noise from its own stream, as a batch of one would draw it.
    noise.push_back(torch::randn({1, m.chunk_k, m.action_dim}, noise_streams[static_cast<size_t>(b)]->impl_->generator,
                                 torch::kFloat));  // [1, k, d_a], drawn on the CPU
  }
  model::EmbodimentBatch batch;
  batch.embodiment = embodiment;
  batch.ego = B == 1 ? ego.front() : torch::cat(ego, 0);  // [B, 3, h, w]
  if (!wrist.empty()) batch.wrist = B == 1 ? wrist.front() : torch::cat(wrist, 0);  // [B, 2, 3, h, w]
  p.stats.at(embodiment, "proprio").normalize(proprio.data(), B);
  batch.proprio = torch::from_blob(proprio.data(), {B, spec.proprio_dim}, torch::kFloat).to(p.device, false, true);  // [B, d_p]
  auto initial = (B == 1 ? noise.front() : torch::cat(noise, 0)).to(p.device);                                    // [B, k, d_a]
  auto chunks = p.wam->sample_actions(batch, initial, p.steps).to(torch::kCPU).contiguous();                     // [B, k, d_a]
  check(torch::isfinite(chunks).all().item<bool>(), p.dir,
        ": the policy produced non-finite actions (NaN or inf in its weights or inputs?)");
  std::vector<ActionChunk> out(static_cast<size_t>(B));
  const float* values = chunks.data_ptr<float>();
  const int64_t per_chunk = m.chunk_k * m.action_dim;
  for (int64_t b = 0; b < B; ++b) {
    ActionChunk& chunk = out[static_cast<size_t>(b)];
    chunk.steps = m.chunk_k;
    chunk.dims = m.action_dim;
    chunk.values.assign(values + b * per_chunk, values + (b + 1) * per_chunk);
    p.stats.at(embodiment, "action").denormalize(chunk.values.data(), chunk.steps);
  }
  return out;
}

bool Policy::uses_ema() const { return impl_->ema; }

int64_t Policy::parameter_count() const { return model::parameter_count(*impl_->wam); }
int64_t Policy::chunk_steps() const { return impl_->wam->config().chunk_k; }
int64_t Policy::action_dims() const { return impl_->wam->config().action_dim; }
const model::ModelConfig& Policy::model_config() const { return impl_->wam->config(); }
std::vector<std::string> Policy::embodiments() const {
  std::vector<std::string> names;
  for (const auto& e : impl_->wam->config().embodiments) names.push_back(e.name);
  return names;
}

}  // namespace egowam::policy
