#include "egowam/train/trainer.h"

#include <c10/core/impl/DeviceGuardImplInterface.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <iomanip>
#include <optional>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/options.h"
#include "egowam/core/runtime.h"
#include "egowam/data/action_chunk.h"
#include "egowam/data/stats.h"
#include "egowam/core/plot.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/npy.h"
#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"
#include "egowam/model/autocast.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/flat_adamw.h"
#include "egowam/model/model_config.h"
#include "egowam/model/wam.h"
#include "egowam/train/loader.h"
#include "egowam/train/metrics_log.h"
#include "egowam/io/dataset.h"
#include "egowam/run/provenance.h"
#include "egowam/run/run_dir.h"
#include "egowam/core/schedule.h"
#include "egowam/core/device.h"
#include "diagnostics.h"
#include "ema.h"
#include "process_group.h"
#include "rng_state.h"
#include "validation.h"

namespace egowam::train {

namespace {

using options::Table;

const Table<TrainerOptions>& trainer_table() {
  static const auto table =
      Table<TrainerOptions>()
          .add("train.steps", &TrainerOptions::steps, "optimiser steps of the run", options::positive())
          .add("train.lr", &TrainerOptions::lr, "peak learning rate (AdamW)", options::positive())
          .add("train.min_lr_ratio", &TrainerOptions::min_lr_ratio, "cosine floor of the learning rate over its peak",
               options::in_closed(0, 1))
          .add("train.warmup_steps", &TrainerOptions::warmup_steps, "linear warm-up steps", options::at_least(0))
          .add("train.weight_decay", &TrainerOptions::weight_decay, "AdamW weight decay", options::at_least(0))
          .add("train.grad_clip", &TrainerOptions::grad_clip, "max global gradient norm (0: off)", options::at_least(0))
          .add("train.ema_decay", &TrainerOptions::ema_decay, "EMA of the weights (0: none)", options::in_half_open(0, 1))
          .add("train.log_every", &TrainerOptions::log_every, "steps between log lines and metrics.csv rows",
               options::positive())
          .add("train.diagnostics_every", &TrainerOptions::diagnostics_every,
               "steps between transfer diagnostics: per-term gradient norms on the trunk (0: off)", options::at_least(0))
          .add("train.shards", &TrainerOptions::shards, "slices of a step side by side (0: auto)", options::at_least(0))
          .add("train.checkpoint_every", &TrainerOptions::checkpoint_every,
               "steps between checkpoints (0: only at the end)", options::at_least(0))
          .add("train.keep_checkpoints", &TrainerOptions::keep_checkpoints,
               "checkpoints kept (the newest always is)", options::at_least(1))
          .add("train.device", &TrainerOptions::device, "cpu | cuda | cuda:N")
          .add("train.precision", &TrainerOptions::precision, "auto: bf16 on CUDA, fp32 on the CPU",
               options::one_of({"fp32", "bf16", "auto"}))
          .add("train.tf32", &TrainerOptions::tf32, "TF32 matmuls on CUDA")
          .add("train.stop_after", &TrainerOptions::stop_after,
               "stop, resumably, after this many steps (0: run to train.steps)", options::at_least(0))
          .add("train.dist.timeout_s", &TrainerOptions::dist_timeout_s,
               "data-parallel: seconds a collective may wait for the other ranks", options::positive())
          .add("train.dist.bucket_mb", &TrainerOptions::dist_bucket_mb, "data-parallel: gradient bucket size",
               options::positive())
          .add("train.dist.overlap", &TrainerOptions::dist_overlap,
               "data-parallel: all-reduce buckets while the backward pass runs")
          .add("train.dist.check_every", &TrainerOptions::dist_check_every,
               "data-parallel: steps between weight-agreement checks (0: never)", options::at_least(0))
          .add("train.dist.backend", &TrainerOptions::dist_backend, "data-parallel collectives",
               options::one_of({"auto", "gloo", "nccl"}))
          .add("train.val.every", &TrainerOptions::val_every, "steps between held-out validation losses",
               options::positive())
          .add("train.val.samples", &TrainerOptions::val_samples, "held-out samples per validation", options::positive())
          .registered();
  return table;
}
EGOWAM_OPTIONS(trainer_table);

}  // namespace

TrainerOptions TrainerOptions::from_config(const Config& c) {
  TrainerOptions o;
  // train.bf16 (before train.precision): bf16 on CUDA, fp32 on the CPU, what "auto" means now.
  o.precision = c.get<bool>("train.bf16", false) ? "auto" : o.precision;
  trainer_table().read(c, o);
  o.beta1 = c.get<double>("train.betas.0", o.beta1);
  o.beta2 = c.get<double>("train.betas.1", o.beta2);
  check(o.beta1 >= 0 && o.beta1 < 1 && o.beta2 >= 0 && o.beta2 < 1, c.source(), ": config key 'train.betas' = [",
        o.beta1, ", ", o.beta2, "] must each be in [0, 1)");
  check(o.device == "cpu" || o.device == "cuda" || o.device.rfind("cuda:", 0) == 0, c.source(),
        ": config key 'train.device' = '", o.device, "' (cpu | cuda | cuda:N)");
  check(o.dist_backend != "nccl" || o.device != "cpu", c.source(),
        ": train.dist.backend = 'nccl' needs train.device cuda (NCCL carries CUDA tensors only)");
  check(o.dist_backend != "nccl" || nccl_available(), c.source(),
        ": train.dist.backend = 'nccl', but this build has no ProcessGroupNCCL (it needs a CUDA LibTorch and nccl.h;"
        " EGOWAM_NCCL in src/train/sources.cmake)");
  return o;
}

namespace {

namespace stdfs = std::filesystem;

data::NormalizerStats compute_training_stats(const Config& config,
                                             const std::map<std::string, std::vector<io::EpisodeEntry>>& episodes,
                                             const std::map<std::string, data::ChunkSpec>& specs) {
  std::vector<data::EpisodeSource> sources;
  for (const auto& [embodiment, entries] : episodes) {
    for (const auto& entry : entries) {
      sources.push_back({entry.path, embodiment, [path = entry.path] {
                           io::ReadOptions options;
                           options.images = false;
                           options.tracks = false;
                           return io::read_episode(path, options);
                         }});
    }
  }
  return data::compute_stats(sources, specs, data::StatsOptions::from_config(config), "training episodes");
}


class Run {
 public:
  // `group`: the data-parallel process group, null for one process.
  Run(Config config, std::string run_dir, bool resuming, ProcessGroup* group)
      : config_(std::move(config)), dir_(std::move(run_dir)), group_(group) {
    options_ = TrainerOptions::from_config(config_);
    // A run folder is never a dataset, nor inside or around one it trains on: its stats.json and
    // checkpoints would land in the data (issue 46: `train ... --out DATASET` replaced the
    // dataset's stats.json).
    check(!fs::exists(fs::join(dir_, io::kManifestName)), dir_, ": holds a dataset (", io::kManifestName,
          "); a run needs a folder of its own");
    for (const auto& [embodiment, dataset] : run::training_datasets(config_)) fs::check_output_apart(dir_, dataset);
    auto episodes = training_episodes(config_);
    std::vector<std::string> embodiments;
    for (const auto& [e, _] : episodes) embodiments.push_back(e);
    specs_ = data::chunk_specs_for(config_, embodiments);
    const std::string stats_path = fs::join(dir_, "stats.json");
    if (resuming) {
      stats_ = data::NormalizerStats::load(stats_path);
      stats_.check_rotation(data::to_string(data::rotation_rep_from_config(config_)), config_.source() + ": data.rotation");
    } else {
      log_info("train: computing normaliser over ", embodiments.size(), " embodiments");
      stats_ = compute_training_stats(config_, episodes, specs_);
    }
    auto model_config = model::ModelConfig::from_config(config_);
    // A data-parallel rank's bare "cuda" is its local rank's GPU (core/device.h).
    device_ = parse_device(options_.device, config_.source() + ": train.device", group_ ? group_->local_rank() : 0);
    check(device_.is_cpu() || options_.shards <= 1, config_.source(), ": train.shards = ", options_.shards, " on ",
          device_.str(), ": shards are slices of a step side by side on the CPU's threads (0: auto, or 1)");
    if (device_.is_cuda()) {
      allow_tf32(options_.tf32);
      // The rank's GPU current for this thread too (as DDP recipes set it): anything that takes
      // the current device, a library context or a stray allocation, lands on it, not on GPU 0.
      c10::impl::getDeviceGuardImpl(device_.type())->setDevice(device_);
    }
    guard_convolution_gradients();  // before the first convolution this process trains
    seed_torch(config_.get<uint64_t>("seed", 0));
    wam_ = model::Wam(model_config, /*with_world_head=*/true);
    wam_->to(device_);
    torch::optim::AdamWOptions adam(options_.lr);
    adam.betas({options_.beta1, options_.beta2}).weight_decay(options_.weight_decay);
    if (group_) {
      // Every rank starts from rank 0's weights, on the same config.
      group_->check_same(static_cast<double>(std::hash<std::string>{}(config_.dump()) % (uint64_t{1} << 52)),
                         "the resolved config");
      std::vector<torch::Tensor> state;
      for (const auto& p : wam_->parameters()) state.push_back(p.detach());
      for (const auto& b : wam_->buffers()) state.push_back(b);
      group_->broadcast(state, "the parameter broadcast from rank 0");
      wam_->set_rank_mean([group = group_](double value) {
        auto t = torch::tensor({value}, torch::kFloat64);
        group->all_reduce_sum(t, "the world-weight all-reduce");
        return t.item<double>() / group->size();
      });
      // Each rank its own stream for whatever the model draws itself from the global generator
      // (nothing in the presets: dropout and drop-path come from each sample's seed on either
      // device, model/draws.h; the flow-matching and world draws come from the loader).
      seed_rank_stream("");
    }
    optimizer_ = std::make_unique<torch::optim::AdamW>(wam_->parameters(), adam);
    flat_ = std::make_unique<model::FlatAdamW>(*optimizer_);
    ema_.decay = options_.ema_decay;
    if (ema_.decay > 0) ema_.init(*wam_);
    LoaderOptions loader_options = LoaderOptions::from_config(config_, embodiments);
    if (group_) {
      loader_options.rank = group_->rank();
      loader_options.world_size = group_->size();
    }
    loader_options.pin_memory = device_.is_cuda();  // so that to_device's copies do not block
    expect_current_caches(loader_options, config_);
    loader_ = std::make_unique<CoTrainLoader>(episodes, specs_, stats_, loader_options);
    // Validation frames: normalised with the training data's stats, never augmented.
    val_sources_ = validation_sources(validation_episodes(config_), specs_, stats_, loader_options,
                                      config_.source() + ": train.val.data");
  }

  // Writes what a fresh run starts from: stats.json, then config.yaml (which marks the folder
  // as holding a run), only once everything above has been validated and built.
  void write_start() {
    stats_.save(fs::join(dir_, "stats.json"));
    run::write_run_provenance(dir_, run::run_provenance(config_));
    config_.save(fs::join(dir_, "config.yaml"));
  }

  // A resumed run must go on with the data and encoders it started with.
  void check_provenance() const {
    const nlohmann::json recorded = run::read_run_provenance(dir_);
    if (recorded.is_null()) return;  // a run from before provenance was recorded
    nlohmann::json now = run::run_provenance(config_);
    auto changes = run::json_differences(nlohmann::json{{"datasets", recorded.value("datasets", nlohmann::json())},
                                                   {"encoders", recorded.value("encoders", nlohmann::json())}},
                                    nlohmann::json{{"datasets", now["datasets"]}, {"encoders", now["encoders"]}});
    check(changes.empty(), dir_, ": its data or encoders changed since the run started (",
          run::join_differences(changes), "); start a new run");
    if (recorded.value("code_version", "") != now["code_version"].get<std::string>())
      log_warn("train: ", dir_, " was started by egowam ", recorded.value("code_version", "?"), ", this is ",
               now["code_version"].get<std::string>());
  }

  // Restores weights, optimiser, EMA and RNG from the latest checkpoint; returns its step
  // (0 when a run was killed before its first checkpoint: it starts again).
  int64_t restore() {
    if (run::latest_step(dir_) < 0 && !fs::exists(fs::join(run::checkpoints_dir(dir_), "latest"))) {
      log_info("train: ", dir_, " has no checkpoint yet; starting it again from step 0");
      return 0;
    }
    std::string ckpt = run::latest_checkpoint(dir_);
    const int64_t named = run::latest_step(dir_);
    model::load_weights(ckpt, *wam_);
    const std::string optimizer_path = fs::join(ckpt, "optimizer.pt");
    check(fs::exists(optimizer_path), optimizer_path, ": missing optimiser state");
    try {
      torch::load(*optimizer_, optimizer_path, device_);  // the state onto the weights' device
    } catch (const c10::Error& e) {
      fail(optimizer_path, ": cannot read optimiser state: ", e.msg());
    }
    if (ema_.decay > 0) ema_.load(fs::join(ckpt, model::kEmaFile));
    const std::string state_path = fs::join(ckpt, "trainer_state.pt");
    int saved_world = 1;
    int64_t step = load_generator_state(state_path, &saved_world);
    if (saved_world != world_size())
      log_warn("train: ", ckpt, " was written by a run of ", saved_world, " rank(s), this one has ", world_size(),
               ": the global batch and the sample stream change from here on (the resume is not exact)");
    seed_rank_stream("/" + std::to_string(step));
    check(step == named, state_path, ": trainer state is for step ", step, ", but its checkpoint folder is ",
          run::step_name(named), " (a file copied from another checkpoint?)");
    log_info("train: resumed ", dir_, " at step ", step, " from ", ckpt);
    return step;
  }

  std::string save(int64_t step) {
    std::string final_dir = fs::join(run::checkpoints_dir(dir_), run::step_name(step));
    fs::AtomicPath out(final_dir);
    model::save_checkpoint(out.tmp(), *wam_, config_, stats_);
    {
      torch::serialize::OutputArchive archive;
      optimizer_->save(archive);
      save_archive(archive, fs::join(out.tmp(), "optimizer.pt"));
    }
    save_generator_state(fs::join(out.tmp(), "trainer_state.pt"), step, world_size());
    if (ema_.decay > 0) ema_.save(fs::join(out.tmp(), model::kEmaFile));
    out.commit();
    run::mark_latest(dir_, step);
    run::prune_checkpoints(dir_, options_.keep_checkpoints);
    return final_dir;
  }

  TrainResult run(int64_t first_step) {
    TrainResult result;
    result.run_dir = dir_;
    result.first_step = first_step;
    int64_t end = options_.steps;
    if (options_.stop_after > 0) end = std::min(end, first_step + options_.stop_after);
    ScheduleOptions schedule{options_.lr, options_.warmup_steps, options_.steps, options_.min_lr_ratio};
    std::vector<std::string> columns;
    for (const auto& e : loader_->embodiments()) columns.push_back("action/" + e);
    if (wam_->has_world_head()) {
      for (const auto& e : loader_->embodiments()) columns.push_back("world/" + e);
    }
    // allreduce_s: seconds per step in the gradient all-reduce (0 for one process; there for every
    // run so that a run resumed with another world size keeps its columns).
    for (const char* c : {"action", "world", "total", "grad_norm", "lr", "samples_per_s", "loader_wait_s", "allreduce_s"})
      columns.push_back(c);
    for (const auto& [e, source] : val_sources_) {
      const auto val = validation_columns(e, wam_->has_world_head());
      columns.insert(columns.end(), val.begin(), val.end());
    }
    const bool diagnostics = options_.diagnostics_every > 0;
    if (diagnostics) {
      for (const auto& e : loader_->embodiments())
        for (const auto& g : kGradGroups) columns.push_back("grad/" + e + "/" + g);
      if (loader_->embodiments().size() >= 2) {
        for (const auto& g : kSharedGradGroups) columns.push_back("grad_cos/" + g);
        columns.push_back("grad_cos/shared");
      }
      if (wam_->has_world_head()) {
        for (const auto& g : encoder_grad_groups()) {
          columns.push_back("grad_term/action/" + g);
          columns.push_back("grad_term/world/" + g);
          columns.push_back("grad_cos_term/" + g);
        }
      }
    }
    // Rank 0 alone writes the run folder.
    const bool writer = rank() == 0;
    std::optional<MetricsLog> metrics;
    if (writer) metrics.emplace(dir_, columns, /*append=*/first_step > 0, first_step);
    int64_t per_step = 0;  // samples per step over every rank
    for (const auto& [e, b] : loader_->options().batch_size) per_step += b * world_size();
    const auto bucket_bytes = static_cast<int64_t>(options_.dist_bucket_mb * (1 << 20));

    wam_->train();
    loader_->start(first_step);
    Progress progress("train", end - first_step, "step");
    auto interval_start = std::chrono::steady_clock::now();
    double wait_sum = 0, reduce_sum = 0;
    int64_t steps_since_log = 0;
    int logged_shards = 0;  // the shard count last logged (diagnostic steps run whole, unlogged)
    for (int64_t step = first_step; step < end; ++step) {
      double waited = 0;
      auto batches = loader_->next(&waited);
      wait_sum += waited;
      ++steps_since_log;
      for (auto& batch : batches) to_device(batch);
      double lr = learning_rate(schedule, step);
      for (auto& group : optimizer_->param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);

      flat_->zero_grad();
      std::map<std::string, double> diagnosed;
      const bool diagnose = diagnostics && step % options_.diagnostics_every == 0;
      const int shards = diagnose || bf16() ? 1 : shards_for(batches);
      if (!diagnose && shards != logged_shards) {
        log_info("train: step ", step, " on ", shards, shards == 1 ? " shard" : " shards side by side",
                 options_.shards == 0 ? " (train.shards: auto)" : "");
        logged_shards = shards;
      }
      model::LossTerms terms;
      if (shards > 1) {
        terms = wam_->backward_sharded(batches, shards);
      } else {
        terms = forward(batches);
        if (diagnose) diagnosed = transfer_diagnostics(*wam_, terms, loader_->embodiments());
        if (averager_) averager_->arm();  // the buckets may start inside this backward
        terms.at("total").backward();
      }
      flat_->bind();
      if (group_) {
        if (!averager_) {  // the flat gradient buffer exists from the first bind()
          const bool overlap = options_.dist_overlap && device_.is_cpu();
          averager_ = std::make_unique<GradientAverager>(*group_, flat_->flat_grad(), flat_->trained(), bucket_bytes, overlap);
          log_info("train: gradients averaged in ", averager_->buckets(), " bucket(s) of at most ",
                   options_.dist_bucket_mb, " MiB, ", overlap ? "started inside the backward" : "after the backward");
        }
        const auto reduce_start = std::chrono::steady_clock::now();
        averager_->finish();
        reduce_sum += std::chrono::duration<double>(std::chrono::steady_clock::now() - reduce_start).count();
        if (step == first_step + 1)
          log_info("train: step ", step, ": ", averager_->started_in_backward(), " of ", averager_->buckets(),
                   " gradient bucket(s) started inside the backward");
      }
      const double grad_norm = flat_->clip_grad_norm(options_.grad_clip);
      flat_->step();
      if (ema_.decay > 0) ema_.update(*wam_);

      std::map<std::string, double> values = term_values(terms);
      double total = values.at("total");
      check(std::isfinite(total), dir_, ": loss became ", total, " at step ", step, " (lr ", lr, ")");
      result.total_loss.push_back(total);
      if (group_ && options_.dist_check_every > 0 && (step + 1) % options_.dist_check_every == 0)
        group_->check_same(weights_checksum(*wam_), "the weights after step " + std::to_string(step));
      values.insert(diagnosed.begin(), diagnosed.end());
      const bool validating = !val_sources_.empty() && ((step + 1) % options_.val_every == 0 || step + 1 == options_.steps);
      if (validating) {
        const auto val = validate();
        values.insert(val.begin(), val.end());
      }
      if ((step + 1) % options_.log_every == 0 || step == first_step || step + 1 == end || diagnose || validating) {
        double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - interval_start).count();
        values["grad_norm"] = grad_norm;
        values["lr"] = lr;
        values["samples_per_s"] = seconds > 0 ? per_step * steps_since_log / seconds : 0;
        values["loader_wait_s"] = wait_sum / steps_since_log;
        values["allreduce_s"] = reduce_sum / steps_since_log;
        if (metrics) metrics->log(step, values);
        interval_start = std::chrono::steady_clock::now();
        wait_sum = 0;
        reduce_sum = 0;
        steps_since_log = 0;
      }
      result.last_terms = values;
      std::ostringstream status;
      status << std::setprecision(4) << "loss " << total;
      for (const auto& [name, value] : values) {
        if (name.find('/') != std::string::npos && name.rfind("total/", 0) != 0 && name.rfind("grad", 0) != 0)
          status << " " << name << " " << value;
      }
      progress.tick(1, status.str());
      bool last = step + 1 == end;
      if (last || (options_.checkpoint_every > 0 && (step + 1) % options_.checkpoint_every == 0)) {
        const std::string dir = fs::join(run::checkpoints_dir(dir_), run::step_name(step + 1));
        if (writer) save(step + 1);
        result.checkpoint = dir;
      }
    }
    progress.finish();
    // The others wait until rank 0 has written the last checkpoint.
    if (group_) group_->barrier("the wait for rank 0's last checkpoint");
    result.last_step = end;
    // A resume of a finished run trains nothing: its checkpoint is the one it has.
    if (result.checkpoint.empty() && run::latest_step(dir_) >= 0) result.checkpoint = run::latest_checkpoint(dir_);
    if (writer) plot_losses(dir_);
    return result;
  }

 private:
  int rank() const { return group_ ? group_->rank() : 0; }
  int world_size() const { return group_ ? group_->size() : 1; }

  // Ranks other than 0 get their own stream for whatever still draws from the global generator
  // (the loader's batches carry every training draw, dropout's seeds included, so nothing in a
  // step should), from (seed, rank, tag); rank 0 keeps the run's.
  void seed_rank_stream(const std::string& tag) {
    if (rank() > 0) seed_torch(derive_seed(config_.get<uint64_t>("seed", 0), "rank/" + std::to_string(rank()) + tag));
  }

  // train.shards, or the model's choice for this many intra-op threads.
  int shards_for(const std::vector<model::EmbodimentBatch>& batches) const {
    return options_.shards > 0 ? static_cast<int>(options_.shards) : wam_->auto_shards(batches, at::get_num_threads());
  }

  // On CUDA the loader's batches are in pinned memory: the copies run behind the step's work.
  void to_device(model::EmbodimentBatch& b) { model::to_device(b, device_, /*non_blocking=*/true); }

  // bf16 autocast (train.precision) around the forward: matmuls and convolutions in bf16, the
  // weights, gradients and optimiser state in fp32; the loss terms come back in fp32.
  bool bf16() const { return options_.precision == "bf16" || (options_.precision == "auto" && device_.is_cuda()); }

  model::LossTerms forward(const std::vector<model::EmbodimentBatch>& batches) {
    if (!bf16()) return wam_->loss(batches);
    model::LossTerms terms;
    {
      model::Bf16Autocast autocast(device_);
      terms = wam_->loss(batches);
    }
    for (auto& [name, value] : terms) value = value.to(torch::kFloat32);
    return terms;
  }

  // The held-out losses (TrainerOptions::val_every; train/validate.h).
  std::map<std::string, double> validate() {
    return validation_losses(*wam_, val_sources_, config_.get<uint64_t>("seed", 0), options_.val_samples, device_);
  }

  // The loss terms' values (not the per-embodiment totals), averaged over the ranks.
  std::map<std::string, double> term_values(const model::LossTerms& terms) {
    std::vector<std::string> names;
    std::vector<double> values;
    for (const auto& [name, value] : terms) {
      if (name.rfind("total/", 0) == 0 && name != "total") continue;
      names.push_back(name);
      values.push_back(value.item<double>());
    }
    if (group_) {
      auto t = torch::tensor(values, torch::kFloat64);
      group_->all_reduce_sum(t, "the loss all-reduce");
      t.div_(group_->size());
      values.assign(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
    }
    std::map<std::string, double> out;
    for (size_t i = 0; i < names.size(); ++i) out[names[i]] = values[i];
    return out;
  }

  Config config_;
  std::string dir_;
  ProcessGroup* group_ = nullptr;
  TrainerOptions options_;
  std::map<std::string, data::ChunkSpec> specs_;
  data::NormalizerStats stats_;
  torch::Device device_{torch::kCPU};
  model::Wam wam_ = nullptr;
  std::unique_ptr<torch::optim::AdamW> optimizer_;  // the state checkpoints hold
  std::unique_ptr<model::FlatAdamW> flat_;                  // what steps it
  std::unique_ptr<GradientAverager> averager_;  // data-parallel: hooks on wam_'s parameters, so after it
  ValidationSources val_sources_;  // train.val.data
  Ema ema_;
  std::unique_ptr<CoTrainLoader> loader_;
};

}  // namespace


namespace {

// The process group of a data-parallel launch (train/distributed.h), null for one process.
// Ranks other than 0 log warnings and errors only.
std::unique_ptr<ProcessGroup> join_world(const TrainerOptions& options) {
  const WorldInfo world = world_from_environment();
  if (!world.distributed()) return nullptr;
  if (world.rank > 0 && log_level() < LogLevel::kWarn) set_log_level(LogLevel::kWarn);
  const bool nccl = options.dist_backend == "nccl" || (options.dist_backend == "auto" && options.device != "cpu" && nccl_available());
  return std::make_unique<ProcessGroup>(
      world, std::chrono::milliseconds(static_cast<int64_t>(options.dist_timeout_s * 1000.0)), nccl);
}

// Runs `part` on this rank, then makes every rank agree that it succeeded everywhere: a rank
// whose part threw rethrows its error, the others fail naming the failure.
template <typename F>
void on_every_rank(ProcessGroup* group, const std::string& what, F&& part) {
  try {
    part();
  } catch (...) {
    if (group) {
      try {
        group->agree(false, what);
      } catch (...) {  // the others are gone already: this rank's own error says more
      }
    }
    throw;
  }
  if (group) group->agree(true, what);
}

}  // namespace

// A run folder holds a run once config.yaml is there; it is written last, after the
// options, data, stats and model have been validated and built, so a start that fails
// leaves a folder the same command can use again, and none where this call made it. In a
// data-parallel run rank 0 alone locks and writes the folder; the others read it.
TrainResult train(const Config& config, const std::string& run_dir) {
  const TrainerOptions options = TrainerOptions::from_config(config);  // bad values fail before anything is written
  auto group = join_world(options);
  const bool writer = !group || group->rank() == 0;
  // Removes the folder this call made if the start fails: armed once this call holds the lock
  // of a folder that was not there (no other writer's, nothing a link or a ".." reaches), and
  // declared before the lock so that the lock is released first.
  struct RemoveIfTheStartFails {
    std::string dir;
    bool armed = false;
    ~RemoveIfTheStartFails() {
      std::error_code ignored;
      if (armed) std::filesystem::remove_all(dir, ignored);
    }
  } undo{run_dir};
  const std::filesystem::path out_path(run_dir);
  const bool new_folder = writer && !fs::exists(run_dir) && !std::filesystem::is_symlink(out_path) &&
                          std::none_of(out_path.begin(), out_path.end(), [](const auto& part) { return part == ".."; });
  std::optional<run::RunLock> lock;
  on_every_rank(group.get(), "the check of the run folder", [&] {
    if (!writer) return;
    check(!fs::exists(fs::join(run_dir, "config.yaml")), run_dir,
          ": already holds a run (use --resume to continue it, or another --out)");
    lock.emplace(run_dir);
    undo.armed = new_folder;
    check(!fs::exists(fs::join(run_dir, "config.yaml")), run_dir,
          ": already holds a run (use --resume to continue it, or another --out)");
    if (int removed = run::clean_run_temporaries(run_dir)) log_info("train: removed ", removed, " stale temporaries in ", run_dir);
  });
  std::unique_ptr<Run> run;
  on_every_rank(group.get(), "building the run", [&] { run = std::make_unique<Run>(config, run_dir, false, group.get()); });
  on_every_rank(group.get(), "writing the run's start", [&] {
    if (writer) run->write_start();
  });
  undo.armed = false;  // a run now: a later failure leaves it to --resume
  return run->run(0);
}

TrainResult resume(const std::string& run_dir, const std::vector<std::string>& overrides) {
  const std::string config_path = fs::join(run_dir, "config.yaml");
  check(fs::exists(config_path), run_dir, ": not a run folder (no config.yaml)");
  for (const auto& o : overrides) {
    check(o.rfind("train.", 0) == 0, run_dir, ": a resumed run may only override train.* keys, got '", o, "'");
  }
  Config config = Config::load(config_path);
  config.apply_overrides(overrides);
  const TrainerOptions options = TrainerOptions::from_config(config);
  auto group = join_world(options);
  const bool writer = !group || group->rank() == 0;
  std::optional<run::RunLock> lock;
  on_every_rank(group.get(), "locking the run folder", [&] {
    if (!writer) return;
    lock.emplace(run_dir);
    if (int removed = run::clean_run_temporaries(run_dir)) log_info("train: removed ", removed, " stale temporaries in ", run_dir);
  });
  std::unique_ptr<Run> run;
  int64_t step = 0;
  on_every_rank(group.get(), "restoring the run", [&] {
    run = std::make_unique<Run>(config, run_dir, /*resuming=*/true, group.get());  // validates the overridden values
    run->check_provenance();
    step = run->restore();
  });
  on_every_rank(group.get(), "saving the run's overrides", [&] {
    if (writer && !overrides.empty()) config.save(config_path);
  });
  return run->run(step);
}

}  // namespace egowam::train
