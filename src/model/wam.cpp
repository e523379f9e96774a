#include "egowam/model/wam.h"

#include <condition_variable>
#include <exception>
#include <mutex>
#include <sstream>

#include "egowam/model/autocast.h"
#include "egowam/model/bench.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/kernels.h"
#include "egowam/model/parallel.h"
#include "egowam/model/world_heads/registry.h"

namespace egowam::model {

WamImpl::WamImpl(ModelConfig config, bool with_world_head) : config_(std::move(config)) {
  config_.validate();
  const int64_t d = config_.trunk.width;
  auto vision = [&](bool ego) {
    VisionStemOptions o(config_.vision.base_width, config_.vision.tokens, d);
    o.groups(config_.vision.groups).heads(config_.vision.heads).max_pool(config_.vision.max_pool).last_stride(config_.vision.last_stride);
    if (ego && config_.vision.ego_encoder == "dino")
      o.encoder("dino").dino_weights(config_.vision.dino_weights).dino_heads(config_.vision.dino_heads)
          .freeze(config_.vision.freeze);
    return VisionStem(o);
  };
  ego_stem_ = register_module("stem_ego", vision(true));
  for (const auto& e : config_.embodiments) {
    if (e.wrist_cameras > 0) wrist_stems_.emplace(e.name, register_module("stem_wrist_" + e.name, vision(false)));
    proprio_stems_.emplace(
        e.name, register_module("stem_proprio_" + e.name,
                                ProprioStem(ProprioStemOptions(e.proprio_dim, config_.proprio.tokens, d)
                                                .hidden(config_.proprio.hidden))));
  }
  trunk_ = register_module("trunk", Trunk(TrunkOptions(d, config_.trunk.depth, config_.trunk.heads)
                                              .mlp_ratio(config_.trunk.mlp_ratio)
                                              .dropout(config_.trunk.dropout)
                                              .drop_path(config_.trunk.drop_path)
                                              .embodiments(static_cast<int64_t>(config_.embodiments.size()))
                                              .vision_tokens(config_.vision.tokens)
                                              .proprio_tokens(config_.proprio.tokens)
                                              .action_tokens(config_.action_tokens)
                                              .future_tokens(config_.trunk_future_tokens())));
  const auto& a = config_.action_head;
  action_head_ = register_module(
      "action_head", ActionHead(ActionHeadOptions(config_.action_dim, config_.chunk_k, a.width, d)
                                    .depth(a.depth)
                                    .heads(a.heads)
                                    .tau_min(a.tau_min)));
  if (with_world_head) {
    world_head_ = make_world_head(config_);
    if (world_head_) {
      register_module("world_head", world_head_);
      // Pixel-PT and friends: start the head from a saved one.
      if (!config_.world.init_from.empty()) load_weights(config_.world.init_from, *this, "world_head.");
    }
  }
}

VisionStem& WamImpl::wrist_stem(const std::string& embodiment) {
  auto it = wrist_stems_.find(embodiment);
  check(it != wrist_stems_.end(), config_.source, ": embodiment '", embodiment,
        "' has no wrist stem (config key 'model.embodiments.", embodiment, ".wrist_cameras' = 0)");
  return it->second;
}

ProprioStem& WamImpl::proprio_stem(const std::string& embodiment) {
  config_.embodiment_index(embodiment);  // throws naming the known embodiments
  return proprio_stems_.at(embodiment);
}

bool WamImpl::per_task(const torch::Tensor& images) const {
  if (torch::GradMode::is_enabled() || !images.device().is_cpu() || at::get_num_threads() < 2) return false;
  switch (kernels().inference) {
    case InferenceThreads::kPerOp:
      return false;
    case InferenceThreads::kPerTask:
      return true;
    case InferenceThreads::kAuto:
      break;
  }
  // Below 2^30 FLOPs a stem image, inference's ops are too small to split over threads. Measured
  // at 2 threads (bench/RESULTS.md, session 16), per op -> per task: sim-small (0.011 GFLOP a stem
  // image) 5.4 -> 2.5 ms; the compare table's small config (64 px ResNet-18 stems, 0.32 GFLOP)
  // 20-22 -> 16 ms; the paper preset (224 px, 3.7 GFLOP) 138-140 -> 162-172 ms, so it stays per op.
  return small_stems(images.size(-2), images.size(-1), 30);
}

bool WamImpl::small_stems(int64_t height, int64_t width, int log2_flops) const {
  return vision_stem_flops(config_, static_cast<double>(height), static_cast<double>(width)) <
         static_cast<double>(int64_t{1} << log2_flops);
}

std::vector<std::pair<TokenGroup, torch::Tensor>> WamImpl::vision_tokens(const EmbodimentBatch& batch) {
  const auto& spec = config_.embodiment(batch.embodiment);
  const int64_t b = batch.size();
  torch::Tensor ego, both;  // [B, T, D], [2B, T, D]
  const bool tasks = per_task(batch.ego);
  if (batch.wrist.defined()) {
    auto& stem = wrist_stem(batch.embodiment);
    TORCH_CHECK(batch.wrist.dim() == 5 && batch.wrist.size(0) == b && batch.wrist.size(1) == 2,
                "wrist images must be [B, 2, 3, H, W], got ", batch.wrist.sizes());
    const auto& w = batch.wrist;
    const auto wrists = w.reshape({2 * b, w.size(2), w.size(3), w.size(4)});
    if (tasks) {
      run_concurrently({[&] { ego = ego_stem_->forward(batch.ego); }, [&] { both = stem->forward(wrists); }});
    } else {
      ego = ego_stem_->forward(batch.ego);
      both = stem->forward(wrists);
    }
  } else {
    check(spec.wrist_cameras == 0, config_.source, ": batch for embodiment '", batch.embodiment,
          "' has no wrist images but config key 'model.embodiments.", batch.embodiment, ".wrist_cameras' = ",
          spec.wrist_cameras);
    IntraOpThreads threads(tasks ? 1 : 0);  // a lone stem too runs on one thread per task
    ego = ego_stem_->forward(batch.ego);
  }
  std::vector<std::pair<TokenGroup, torch::Tensor>> tokens{{TokenGroup::kEgo, ego}};
  if (both.defined()) {
    auto per_camera = both.view({b, 2, both.size(1), both.size(2)});
    tokens.emplace_back(TokenGroup::kWristLeft, per_camera.select(1, 0));
    tokens.emplace_back(TokenGroup::kWristRight, per_camera.select(1, 1));
  }
  return tokens;
}

TrunkOutput WamImpl::encode(const EmbodimentBatch& batch) {
  const int64_t id = config_.embodiment_index(batch.embodiment);
  auto tokens = vision_tokens(batch);
  IntraOpThreads threads(per_task(batch.ego) ? 1 : 0);
  tokens.emplace_back(TokenGroup::kProprio, proprio_stems_.at(batch.embodiment)->forward(batch.proprio));
  return trunk_->forward(tokens, id, batch.seeds);
}

LossTerms WamImpl::loss(const std::vector<EmbodimentBatch>& batches) { return loss(batches, rank_mean_); }

LossTerms WamImpl::loss(const std::vector<EmbodimentBatch>& batches, const std::function<double(double)>& mean) {
  TORCH_CHECK(!batches.empty(), "WAM loss needs at least one batch");
  const bool by_sample = config_.loss_weighting == LossWeighting::kSample;
  // Per embodiment: per-sample action losses [B] and world losses with their weights [B].
  struct Parts {
    std::string embodiment;
    torch::Tensor action, world, world_weight;
  };
  std::vector<Parts> parts;
  int64_t action_samples = 0;
  torch::Tensor world_weight_total;  // [] sum of the valid world weights over every batch
  auto add = [](torch::Tensor& sum, const torch::Tensor& term) { sum = sum.defined() ? sum + term : term; };
  for (const auto& batch : batches) {
    for (const auto& p : parts)
      check(p.embodiment != batch.embodiment, "WAM loss got two batches for embodiment '", batch.embodiment, "'");
    auto out = encode(batch);
    Parts p{batch.embodiment, action_head_->loss(batch.actions, out.action, batch.action_mask, batch.flow_u, batch.flow_eps), {}, {}};
    action_samples += batch.size();
    if (world_head_ && batch.world.target.defined()) {
      auto [per_sample, weight] =
          world_head_->loss(out.future, batch.world, {batch.ego.size(2), batch.ego.size(3)});  // [B], [B]
      if (batch.world.valid.defined()) weight = weight * batch.world.valid.to(weight.dtype()).view({-1});
      p.world = per_sample;
      p.world_weight = weight;
      add(world_weight_total, weight.sum());
    }
    parts.push_back(std::move(p));
  }
  if (mean && world_weight_total.defined())  // the normaliser of the whole data-parallel batch
    world_weight_total = torch::full({}, mean(world_weight_total.item<double>()), world_weight_total.options());
  LossTerms terms;
  torch::Tensor action_total, world_total;
  for (const auto& p : parts) {
    terms["action/" + p.embodiment] = p.action.mean();
    const double w = config_.embodiment(p.embodiment).action_loss_weight;
    // This embodiment's share of the action term under the weighting.
    auto action = by_sample ? p.action.sum() / static_cast<double>(action_samples) : p.action.mean();
    if (w != 1.0) action = w * action;
    add(action_total, action);
    torch::Tensor contribution = config_.world.action_weight == 1.0 ? action : config_.world.action_weight * action;
    if (p.world.defined()) {
      // Weighted mean over valid samples; with none valid the term is 0 and carries no gradient weight.
      const auto weighted = (p.world * p.world_weight).sum();
      terms["world/" + p.embodiment] = weighted / p.world_weight.sum().clamp_min(1.0);
      auto world = by_sample ? weighted / world_weight_total.clamp_min(1.0) : terms["world/" + p.embodiment];
      add(world_total, world);
      contribution = contribution + config_.world.lambda * world;
    }
    terms["total/" + p.embodiment] = contribution;
  }
  terms["action"] = action_total;
  torch::Tensor total = config_.world.action_weight == 1.0 ? action_total : config_.world.action_weight * action_total;
  if (world_total.defined()) {
    terms["world"] = world_total;
    total = total + config_.world.lambda * world_total;
  }
  terms["total"] = total;
  return terms;
}

namespace {

// What a shard throws when another one failed (the other's error is the one to report).
struct ShardAborted : Error {
  ShardAborted() : Error("sharded step: another shard failed") {}
};

// The shards' mean of a batch-wide normaliser: each shard brings its value and waits; the last
// one in takes the mean, summing in shard order whatever order they came in (the same bits every
// run), passes it once through `then` (the ranks' mean) and wakes the others. abort() wakes every
// waiter with an error, so a shard that fails leaves none waiting.
class ShardMean {
 public:
  ShardMean(int shards, std::function<double(double)> then)
      : shards_(shards), then_(std::move(then)), values_(static_cast<size_t>(shards), 0.0) {}

  double operator()(int shard, double value) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (aborted_) throw ShardAborted();
    values_[static_cast<size_t>(shard)] = value;
    if (++arrived_ < shards_) {
      const int64_t generation = generation_;
      cv_.wait(lock, [&] { return aborted_ || generation_ != generation; });
      if (aborted_) throw ShardAborted();
      return result_;
    }
    try {
      double sum = 0;
      for (double v : values_) sum += v;
      result_ = sum / shards_;
      if (then_) result_ = then_(result_);
    } catch (...) {
      aborted_ = true;
      cv_.notify_all();
      throw;
    }
    arrived_ = 0;
    ++generation_;
    cv_.notify_all();
    return result_;
  }

  void abort() {
    std::lock_guard<std::mutex> lock(mutex_);
    aborted_ = true;
    cv_.notify_all();
  }

 private:
  const int shards_;
  const std::function<double(double)> then_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<double> values_;  // this round's, by shard
  int arrived_ = 0;
  int64_t generation_ = 0;
  double result_ = 0;
  bool aborted_ = false;
};

}  // namespace

std::string WamImpl::shard_refusal(const std::vector<EmbodimentBatch>& batches, int shards) const {
  std::ostringstream why;
  if (shards < 1) {
    why << "shards = " << shards << ", expected at least 1";
    return why.str();
  }
  if (shards == 1) return "";
  if (!torch::GradMode::is_enabled()) return "autograd is off";
  if (any_autocast()) return "autocast is on (it is per thread)";
  const bool draws = is_training() && (config_.trunk.dropout > 0 || config_.trunk.drop_path > 0);
  for (const auto& b : batches) {
    if (!b.ego.device().is_cpu()) return "the batches are not on the CPU";
    if (b.size() % shards != 0) {
      why << "the batch of " << b.size() << " '" << b.embodiment << "' samples does not split into " << shards << " shards";
      return why.str();
    }
    if (!b.flow_u.defined() || !b.flow_eps.defined() || (b.world.target.defined() && !b.world.seeds.defined())) {
      why << "the '" << b.embodiment << "' batch carries no flow-matching draws of its own (the loader's)";
      return why.str();
    }
    if (draws && !b.seeds.defined()) {
      why << "the '" << b.embodiment << "' batch carries no per-sample seeds for model.trunk.dropout / drop_path "
          << "(the loader's): they would draw from the global generator";
      return why.str();
    }
  }
  return "";
}

int WamImpl::auto_shards(const std::vector<EmbodimentBatch>& batches, int threads) const {
  // A training step's ops split well over threads from smaller stems on than inference's do: below
  // 2^26 FLOPs a stem image the shards win. Measured at 2 threads, batch 32 + 32, one shard -> two
  // (bench/RESULTS.md, session 22): sim-small (0.011 GFLOP) 0.062-0.066 -> 0.044 s, at 128 px (0.044)
  // 0.135 -> 0.110-0.126 s; the compare table's small config at 32 px (0.08) 0.35 -> 0.49-0.55 s,
  // at 64 px (0.32) 0.61 -> 0.71-0.75 s.
  if (threads < 2 || batches.empty() || !small_stems(batches.front().ego.size(-2), batches.front().ego.size(-1), 26))
    return 1;
  return shard_refusal(batches, threads).empty() ? threads : 1;
}

LossTerms WamImpl::backward_sharded(const std::vector<EmbodimentBatch>& batches, int shards) {
  const auto refusal = shard_refusal(batches, shards);
  check(refusal.empty(), "sharded co-training step over ", shards, " shards: ", refusal);
  LossTerms out;
  if (shards == 1) {
    auto terms = loss(batches);
    terms.at("total").backward();
    for (const auto& [name, value] : terms) out[name] = value.detach();
    return out;
  }
  std::vector<std::vector<EmbodimentBatch>> slices(static_cast<size_t>(shards));
  for (const auto& b : batches) {
    const int64_t n = b.size() / shards;
    for (int s = 0; s < shards; ++s) slices[static_cast<size_t>(s)].push_back(slice_batch(b, s * n, n));
  }
  std::vector<torch::Tensor> params;  // what takes gradients
  for (const auto& p : parameters())
    if (p.requires_grad()) params.push_back(p);
  ShardMean mean(shards, rank_mean_);
  std::vector<LossTerms> terms(static_cast<size_t>(shards));
  std::vector<std::vector<torch::Tensor>> grads(static_cast<size_t>(shards));
  std::exception_ptr cause;  // the first shard's own failure
  std::mutex cause_mutex;
  std::vector<std::function<void()>> tasks;
  for (int s = 0; s < shards; ++s) {
    tasks.push_back([&, s] {
      try {
        auto t = loss(slices[static_cast<size_t>(s)], [&mean, s](double v) { return mean(s, v); });
        auto total = t.at("total") / static_cast<double>(shards);
        // Shard 0 accumulates into .grad; the others keep theirs, added below in shard order.
        if (s == 0)
          total.backward();
        else
          grads[static_cast<size_t>(s)] = torch::autograd::grad({total}, params, {}, false, false, /*allow_unused=*/true);
        for (const auto& [name, value] : t) terms[static_cast<size_t>(s)][name] = value.detach();
      } catch (const ShardAborted&) {
        throw;
      } catch (...) {
        {
          std::lock_guard<std::mutex> lock(cause_mutex);
          if (!cause) cause = std::current_exception();
        }
        mean.abort();
        throw;
      }
    });
  }
  try {
    run_side_by_side(tasks);
  } catch (...) {
    if (cause) std::rethrow_exception(cause);  // not the abort it caused in another shard
    throw;
  }
  torch::NoGradGuard no_grad;
  for (int s = 1; s < shards; ++s) {
    for (size_t i = 0; i < params.size(); ++i) {
      const auto& g = grads[static_cast<size_t>(s)][i];
      if (!g.defined()) continue;
      auto& grad = params[i].mutable_grad();
      if (grad.defined())
        grad.add_(g);
      else
        grad = g;
    }
  }
  for (const auto& [name, value] : terms.front()) {
    auto sum = value.clone();
    for (int s = 1; s < shards; ++s) sum += terms[static_cast<size_t>(s)].at(name);
    out[name] = sum / static_cast<double>(shards);
  }
  return out;
}

torch::Tensor WamImpl::sample_actions(const EmbodimentBatch& batch, const torch::Tensor& noise, int64_t steps) {
  auto out = encode(batch);
  IntraOpThreads threads(per_task(batch.ego) ? 1 : 0);
  return action_head_->sample(out.action, noise, steps);
}

torch::Tensor WamImpl::sample_world(const EmbodimentBatch& batch, const torch::Tensor& noise, int64_t steps) {
  check(world_head_ != nullptr, config_.source, ": sample_world needs a world head (config key 'model.world.head' = '",
        config_.world.head, "', or built without it)");
  auto out = encode(batch);
  return world_head_->sample(out.future, batch.world, noise, steps, {batch.ego.size(2), batch.ego.size(3)});
}

int64_t parameter_count(const torch::nn::Module& module, const std::string& prefix) {
  int64_t n = 0;
  for (const auto& item : module.named_parameters(true))
    if (item.key().rfind(prefix, 0) == 0) n += item.value().numel();
  return n;
}

}  // namespace egowam::model
