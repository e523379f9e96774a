// The `dino` encoder: DINO self-distillation of a small ViT (targets/vit.h) on a dataset's ego
// frames, student and EMA teacher, centring and sharpening, multi-crop; the `dino` target kind
// reads its patch features.
#include <torch/torch.h>

#include <cmath>
#include <random>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/core/schedule.h"
#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"
#include "egowam/pipeline/pretrain.h"
#include "egowam/targets/frames.h"
#include "egowam/targets/pixel_vae.h"  // load_state_strict
#include "egowam/targets/vit.h"
#include "pipeline/encoders/encoder_base.h"

namespace egowam::pipeline {
namespace {

// Projection head: MLP -> L2-normalised bottleneck -> weight-normalised prototypes.
class DinoHeadImpl : public torch::nn::Module {
 public:
  DinoHeadImpl(int64_t dim, int64_t hidden, int64_t bottleneck, int64_t out_dim) {
    fc1 = register_module("fc1", torch::nn::Linear(dim, hidden));
    fc2 = register_module("fc2", torch::nn::Linear(hidden, hidden));
    fc3 = register_module("fc3", torch::nn::Linear(hidden, bottleneck));
    prototypes = register_parameter("prototypes", torch::randn({out_dim, bottleneck}) * 0.02);
  }
  torch::Tensor forward(const torch::Tensor& x) {  // [B, D] -> [B, K] logits
    auto h = fc3(torch::gelu(fc2(torch::gelu(fc1(x)))));
    h = torch::nn::functional::normalize(h, torch::nn::functional::NormalizeFuncOptions().dim(-1));
    auto w = torch::nn::functional::normalize(prototypes, torch::nn::functional::NormalizeFuncOptions().dim(-1));
    return torch::matmul(h, w.t());
  }
  torch::nn::Linear fc1 = nullptr, fc2 = nullptr, fc3 = nullptr;
  torch::Tensor prototypes;
};
TORCH_MODULE(DinoHead);

struct Augment {
  std::mt19937_64 rng;
  std::uniform_real_distribution<double> unit{0.0, 1.0};

  // Random resized crop of image [3, S, S] with area fraction in [lo, hi], aspect in [3/4, 4/3],
  // then flip and brightness/contrast jitter; returns [3, size, size].
  torch::Tensor crop(const torch::Tensor& image, double lo, double hi, int64_t size) {
    const int64_t H = image.size(1), W = image.size(2);
    const double area = (lo + (hi - lo) * unit(rng)) * static_cast<double>(H * W);
    const double aspect = std::exp(std::log(0.75) + (std::log(4.0 / 3.0) - std::log(0.75)) * unit(rng));
    int64_t h = std::clamp<int64_t>(static_cast<int64_t>(std::lround(std::sqrt(area / aspect))), 2, H);
    int64_t w = std::clamp<int64_t>(static_cast<int64_t>(std::lround(std::sqrt(area * aspect))), 2, W);
    const int64_t y0 = static_cast<int64_t>(unit(rng) * static_cast<double>(H - h + 1));
    const int64_t x0 = static_cast<int64_t>(unit(rng) * static_cast<double>(W - w + 1));
    auto patch = image.slice(1, y0, y0 + h).slice(2, x0, x0 + w).unsqueeze(0);  // [1, 3, h, w]
    patch = torch::nn::functional::interpolate(patch, torch::nn::functional::InterpolateFuncOptions()
                                                          .size(std::vector<int64_t>{size, size})
                                                          .mode(torch::kBilinear)
                                                          .align_corners(false));
    if (unit(rng) < 0.5) patch = patch.flip({3});
    const double brightness = 0.8 + 0.4 * unit(rng), contrast = 0.8 + 0.4 * unit(rng);
    auto mean = patch.mean();
    patch = ((patch - mean) * contrast + mean) * brightness;
    return patch.clamp(0.0, 1.0).squeeze(0);
  }
};

torch::Tensor imagenet(const torch::Tensor& x) {  // [B, 3, H, W] in [0, 1]
  auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1});
  auto std = torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1});
  return (x - mean) / std;
}

}  // namespace

PretrainReport pretrain_dino(const Config& config, const std::vector<std::string>& dataset_dirs,
                             const std::string& out_path) {
  const Config c = config.sub("targets.pretrain_dino");
  const std::string src = config.source() + ": targets.pretrain_dino";
  targets::VitOptions opt;
  opt.dim(c.get<int64_t>("dim", 96)).depth(c.get<int64_t>("depth", 4)).heads(c.get<int64_t>("heads", 4));
  opt.mlp_dim(c.get<int64_t>("mlp_dim", 2 * opt.dim())).patch(c.get<int64_t>("patch", 8));
  opt.registers(c.get<int64_t>("registers", 0));
  const int64_t global_size = c.get<int64_t>("global_size", 64), local_size = c.get<int64_t>("local_size", 32);
  const int64_t local_crops = c.get<int64_t>("local_crops", 4);
  check(global_size % opt.patch() == 0 && local_size % opt.patch() == 0, src, ": global_size ", global_size,
        " and local_size ", local_size, " must be multiples of patch ", opt.patch());
  check(opt.dim() % opt.heads() == 0, src, ".dim = ", opt.dim(), " is not divisible by heads = ", opt.heads());
  opt.pos_grid(global_size / opt.patch());
  const auto gscale = c.get<std::vector<double>>("global_scale", {0.4, 1.0});
  const auto lscale = c.get<std::vector<double>>("local_scale", {0.1, 0.4});
  check(gscale.size() == 2 && lscale.size() == 2, src, ": global_scale and local_scale must be [lo, hi]");
  const double student_temp = c.get<double>("student_temp", 0.1), teacher_temp = c.get<double>("teacher_temp", 0.04);
  const double center_momentum = c.get<double>("center_momentum", 0.9), ema = c.get<double>("ema", 0.99);
  const int64_t steps = c.get<int64_t>("steps", 300), batch = c.get<int64_t>("batch", 16);
  const int64_t out_dim = c.get<int64_t>("out_dim", 512);
  check(steps > 0 && batch > 0, src, ": steps = ", steps, " and batch = ", batch, " must be positive");
  // DINO's schedules: linear lr warm-up then cosine decay; the teacher's EMA rate rises from
  // `ema` to 1 on a cosine; gradients clipped by norm.
  ScheduleOptions lr_schedule;
  lr_schedule.lr = c.get<double>("lr", 5e-4);
  lr_schedule.warmup_steps = c.get<int64_t>("warmup_steps", steps / 10);
  lr_schedule.total_steps = steps;
  lr_schedule.min_lr_ratio = c.get<double>("min_lr_ratio", 0.01);
  const double clip = c.get<double>("grad_clip", 3.0);
  const uint64_t seed = c.get<uint64_t>("seed", 0);
  seed_torch(derive_seed(seed, "pretrain-dino"));

  // Frames are loaded a little larger than the global crops so crops have room.
  const int load_size = static_cast<int>(global_size + global_size / 4);
  torch::Tensor frames = targets::load_ego_frames(dataset_dirs, load_size, c.get<int64_t>("max_frames", 2000),
                                         c.get<int>("frame_stride", 1));  // [F, 3, S, S]
  log_info("pretrain-dino: ", frames.size(0), " ego frames; ViT dim ", opt.dim(), " depth ", opt.depth(), " patch ",
           opt.patch(), "; 2 global ", global_size, " px + ", local_crops, " local ", local_size, " px crops");

  const int64_t hidden = c.get<int64_t>("head_hidden", 256), bottleneck = c.get<int64_t>("head_bottleneck", 64);
  targets::Vit student(opt), teacher(opt);
  DinoHead student_head(opt.dim(), hidden, bottleneck, out_dim), teacher_head(opt.dim(), hidden, bottleneck, out_dim);
  {
    torch::NoGradGuard no_grad;
    targets::load_state_strict(*teacher, io::module_state(*student), "teacher");
    targets::load_state_strict(*teacher_head, io::module_state(*student_head), "teacher head");
  }
  for (auto& p : teacher->parameters()) p.set_requires_grad(false);
  for (auto& p : teacher_head->parameters()) p.set_requires_grad(false);
  std::vector<torch::Tensor> params = student->parameters();
  for (auto& p : student_head->parameters()) params.push_back(p);
  guard_convolution_gradients();
  torch::optim::AdamW optimizer(params, torch::optim::AdamWOptions(lr_schedule.lr)
                                            .weight_decay(c.get<double>("weight_decay", 0.04)));
  auto center = torch::zeros({1, out_dim});  // [1, K]
  Augment augment{std::mt19937_64(derive_seed(seed, "pretrain-dino/augment"))};

  PretrainReport report;
  report.weights_path = out_path;
  report.prototypes = out_dim;
  Progress progress("pretrain-dino", steps, "step");
  for (int64_t step = 0; step < steps; ++step) {
    const double lr = learning_rate(lr_schedule, step);
    for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
    const double momentum = 1.0 - (1.0 - ema) * 0.5 * (1.0 + std::cos(M_PI * double(step) / double(steps)));
    auto index = torch::randint(frames.size(0), {batch}, torch::kLong);
    std::vector<std::vector<torch::Tensor>> views(2 + local_crops);
    for (int64_t b = 0; b < batch; ++b) {
      auto image = frames[index[b].item<int64_t>()];
      for (int v = 0; v < 2; ++v) views[v].push_back(augment.crop(image, gscale[0], gscale[1], global_size));
      for (int64_t v = 0; v < local_crops; ++v)
        views[2 + v].push_back(augment.crop(image, lscale[0], lscale[1], local_size));
    }
    auto globals = imagenet(torch::cat({torch::stack(views[0]), torch::stack(views[1])}));  // [2B, 3, G, G]
    // Teacher: centred and sharpened distributions on the global crops.
    torch::Tensor teacher_logits;
    std::vector<torch::Tensor> teacher_probs;  // 2 x [B, K]
    {
      torch::NoGradGuard no_grad;
      teacher_logits = teacher_head(teacher->forward_features(globals).cls);    // [2B, K]
      auto probs = torch::softmax((teacher_logits - center) / teacher_temp, -1);  // [2B, K]
      auto entropy = [](const torch::Tensor& p) { return -(p * torch::log(p.clamp_min(1e-12))).sum(-1); };
      report.teacher_entropy.push_back(entropy(probs).mean().item<double>());
      report.teacher_batch_entropy.push_back(entropy(probs.mean(0)).item<double>());
      teacher_probs = probs.chunk(2);
    }
    // Student on every crop.
    std::vector<torch::Tensor> student_logp;
    auto g = student_head(student->forward_features(globals).cls).chunk(2);      // 2 x [B, K]
    for (auto& s : g) student_logp.push_back(torch::log_softmax(s / student_temp, -1));
    if (local_crops > 0) {
      std::vector<torch::Tensor> local_list;
      for (int64_t v = 0; v < local_crops; ++v) local_list.push_back(torch::stack(views[2 + v]));
      auto locals = imagenet(torch::cat(local_list));                            // [L*B, 3, l, l]
      auto l = student_head(student->forward_features(locals).cls).chunk(local_crops);
      for (auto& s : l) student_logp.push_back(torch::log_softmax(s / student_temp, -1));
    }
    torch::Tensor loss = torch::zeros({});
    int64_t pairs = 0;
    for (int t = 0; t < 2; ++t)
      for (size_t v = 0; v < student_logp.size(); ++v) {
        if (static_cast<int>(v) == t) continue;
        loss = loss + torch::sum(-teacher_probs[t] * student_logp[v], -1).mean();
        ++pairs;
      }
    loss = loss / static_cast<double>(pairs);
    optimizer.zero_grad();
    loss.backward();
    if (clip > 0) torch::nn::utils::clip_grad_norm_(params, clip);
    optimizer.step();
    {
      torch::NoGradGuard no_grad;
      // EMA teacher and centre.
      auto sp = student->parameters(), tp = teacher->parameters();
      for (size_t i = 0; i < sp.size(); ++i) tp[i].mul_(momentum).add_(sp[i].detach(), 1.0 - momentum);
      auto shp = student_head->parameters(), thp = teacher_head->parameters();
      for (size_t i = 0; i < shp.size(); ++i) thp[i].mul_(momentum).add_(shp[i].detach(), 1.0 - momentum);
      center.mul_(center_momentum).add_(teacher_logits.mean(0, true), 1.0 - center_momentum);
    }
    report.losses.push_back(loss.item<double>());
    progress.tick(1, "loss " + format_loss(report.losses.back()) + " H " + format_loss(report.teacher_entropy.back()) + " H(mean) " +
                         format_loss(report.teacher_batch_entropy.back()));
  }
  progress.finish();
  teacher->eval();
  io::save_safetensors(out_path, targets::vit_state(teacher),
                       {{"kind", "egowam-dino-vit"},
                        {"num_attention_heads", std::to_string(opt.heads())},
                        {"layer_norm_eps", "1e-6"},
                        {"image_size", std::to_string(global_size)}});
  save_config_beside(config, out_path);
  const size_t tail = std::max<size_t>(1, report.teacher_entropy.size() / 10);
  log_info("pretrain-dino: loss ", format_loss(report.first_loss()), " -> ", format_loss(report.last_loss()),
           "; teacher entropy per image ", format_loss(mean_between(report.teacher_entropy, report.teacher_entropy.size() - tail,
                                                       report.teacher_entropy.size())),
           " of ln K = ", format_loss(std::log(double(out_dim))), ", of the batch mean ",
           format_loss(mean_between(report.teacher_batch_entropy, report.teacher_batch_entropy.size() - tail,
                       report.teacher_batch_entropy.size())),
           "; wrote ", out_path);
  if (!report.collapse().empty())
    log_warn("pretrain-dino: the teacher has collapsed (", report.collapse(),
             "): its features carry little about the image; lower targets.pretrain_dino.lr or train longer");
  return report;
}

Encoder dino_encoder() {
  Encoder e;
  e.name = "dino";
  e.options = "targets.pretrain_dino";
  e.help = "DINO self-distillation of a small ViT on a dataset's ego frames";
  e.pretrain = pretrain_dino;
  return e;
}

}  // namespace egowam::pipeline
