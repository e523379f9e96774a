#include "egowam/targets/cache.h"

#include <H5Cpp.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/data/action_chunk.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/safetensors.h"
#include "egowam/targets/flow3d.h"
#include "egowam/targets/frames.h"
#include "egowam/targets/pixel_vae.h"
#include "egowam/targets/vit.h"
#include "egowam/io/hdf5_util.h"

namespace egowam::targets {
namespace {

using json = nlohmann::json;

double horizon_for(const Config& config, const std::string& embodiment) {
  return data::ChunkSpec::from_config(config, embodiment).horizon_s;
}

const CameraStream& ego_camera(const Episode& episode, const std::string& source) {
  auto it = episode.cameras.find("ego");
  if (it == episode.cameras.end()) fail(source, ": episode has no camera/ego");
  if (it->second.rgb.empty()) fail(source, ": camera/ego/rgb was not loaded");
  return it->second;
}

std::vector<int64_t> config_size(const Config& config, const std::string& key, std::vector<int64_t> fallback) {
  auto v = config.get<std::vector<int64_t>>(key, fallback);
  check(v.size() == 2 && v[0] > 0 && v[1] > 0, config.source(), ": ", key, " must be [H, W] with positive sizes");
  return v;
}

// Base of the per-kind computers: horizon per embodiment and the version record.
class ComputerBase : public TargetComputer {
 public:
  explicit ComputerBase(const Config& config) : config_(config) {}
  std::string version(const std::string& embodiment) const override {
    json v = version_fields();
    v["kind"] = kind();
    v["code_version"] = kTargetsCodeVersion * 1000 + config_.get<int>("targets.cache_version", 1);
    v["horizon_s"] = horizon_for(config_, embodiment);
    return v.dump();
  }

 protected:
  virtual json version_fields() const = 0;
  // Frames t and their futures for an episode.
  void timesteps(const Episode& episode, EpisodeTargets& out) const {
    target_timesteps(episode.t_ns, horizon_for(config_, episode.meta.embodiment), &out.t, &out.t_future);
  }
  Config config_;
};

class Flow3dComputer : public ComputerBase {
 public:
  explicit Flow3dComputer(const Config& config) : ComputerBase(config) {
    options_.num_queries = config.get<int>("targets.flow3d.num_queries", 256);
    options_.seed = config.get<uint64_t>("targets.flow3d.seed", 0);
    check(options_.num_queries > 0, config.source(), ": targets.flow3d.num_queries = ", options_.num_queries,
          " must be positive");
  }
  std::string kind() const override { return "flow3d"; }
  json version_fields() const override {
    return {{"num_queries", options_.num_queries}, {"seed", options_.seed}, {"encoder_hash", "tracks"}};
  }
  EpisodeTargets compute(const Episode& episode, const std::string& source) override {
    EpisodeTargets out;
    out.kind = kind();
    timesteps(episode, out);
    io::import::PointTracks tracks = io::import::tracks_from_episode(episode, source);
    const int64_t V = static_cast<int64_t>(out.t.size()), M = options_.num_queries;
    auto& uv = out.arrays["query_uv"];
    auto& xyz = out.arrays["xyz_cam"];
    auto& flow = out.arrays["flow"];
    auto& mask = out.arrays["mask"];
    uv.shape = {V, M, 2};
    xyz.shape = flow.shape = {V, M, 3};
    mask.shape = {V, M};
    for (int64_t v = 0; v < V; ++v) {
      Flow3dTarget f = compute_flow3d(tracks, out.t[v], out.t_future[v], options_);
      uv.values.insert(uv.values.end(), f.query_uv.begin(), f.query_uv.end());
      xyz.values.insert(xyz.values.end(), f.xyz_cam.begin(), f.xyz_cam.end());
      flow.values.insert(flow.values.end(), f.flow.begin(), f.flow.end());
      mask.values.insert(mask.values.end(), f.mask.begin(), f.mask.end());
    }
    return out;
  }

 private:
  Flow3dOptions options_;
};

// Encodes the future frames of an episode in batches with `encode` ([B,3,H,W] in [0,1] -> [B,...]).
torch::Tensor encode_future_frames(const Episode& episode, const std::vector<int64_t>& t_future,
                                   const std::vector<int64_t>& size, const std::string& source,
                                   const std::function<torch::Tensor(const torch::Tensor&)>& encode) {
  const CameraStream& cam = ego_camera(episode, source);
  const size_t frame_bytes = static_cast<size_t>(cam.height) * cam.width * 3;
  std::vector<torch::Tensor> outputs;
  torch::NoGradGuard no_grad;
  const size_t kBatch = 16;
  for (size_t begin = 0; begin < t_future.size(); begin += kBatch) {
    std::vector<torch::Tensor> batch;
    for (size_t i = begin; i < std::min(t_future.size(), begin + kBatch); ++i)
      batch.push_back(frame_to_tensor(cam.rgb.data() + t_future[i] * frame_bytes, cam.height, cam.width,
                                      static_cast<int>(size[0]), static_cast<int>(size[1])));
    outputs.push_back(encode(torch::stack(batch)).contiguous());
  }
  return torch::cat(outputs);
}

TargetArray to_array(const torch::Tensor& t) {
  auto c = t.to(torch::kFloat32).contiguous();
  TargetArray a;
  a.shape = c.sizes().vec();
  a.values.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  return a;
}

class DinoComputer : public ComputerBase {
 public:
  explicit DinoComputer(const Config& config) : ComputerBase(config) {
    weights_ = config.get<std::string>("targets.dino.weights", "");
    if (weights_.empty())
      fail(config.source(), ": targets.dino.weights is empty; train one with `egowam pretrain-dino` or point it at HF "
           "Dinov2 safetensors");
    vit_ = load_vit(weights_, config.get<int64_t>("targets.dino.heads", 6));
    size_ = config_size(config, "targets.dino.image_size", {56, 56});
    check(size_[0] % vit_->options.patch() == 0 && size_[1] % vit_->options.patch() == 0, config.source(),
          ": targets.dino.image_size [", size_[0], ", ", size_[1], "] is not a multiple of the patch size ",
          vit_->options.patch());
    hash_ = io::file_hash_hex(weights_);
  }
  std::string kind() const override { return "dino"; }
  json version_fields() const override {
    return {{"encoder_hash", hash_}, {"image_size", size_}};
  }
  EpisodeTargets compute(const Episode& episode, const std::string& source) override {
    EpisodeTargets out;
    out.kind = kind();
    timesteps(episode, out);
    int64_t gh = 0, gw = 0;
    auto features = encode_future_frames(episode, out.t_future, size_, source, [&](const torch::Tensor& x) {
      auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1});
      auto std = torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1});
      VitOutput o = vit_->forward_features((x - mean) / std);
      gh = o.grid_h, gw = o.grid_w;
      return o.patches;  // [B, P, D]
    });
    out.arrays["features"] = to_array(features);
    out.attributes["grid"] = "[" + std::to_string(gh) + ", " + std::to_string(gw) + "]";
    return out;
  }
  Vit& vit() { return vit_; }

 private:
  std::string weights_, hash_;
  std::vector<int64_t> size_;
  Vit vit_ = nullptr;
};

class PixelComputer : public ComputerBase {
 public:
  explicit PixelComputer(const Config& config) : ComputerBase(config) {
    weights_ = config.get<std::string>("targets.pixel.weights", "");
    if (weights_.empty())
      fail(config.source(), ": targets.pixel.weights is empty; train one with `egowam pretrain-vae` or give TAEHV "
           "safetensors with targets.pixel.encoder=taehv");
    encoder_ = config.get<std::string>("targets.pixel.encoder", "vae");
    if (encoder_ == "vae") vae_ = load_pixel_vae(weights_);
    else if (encoder_ == "taehv") taehv_ = load_taehv(weights_);
    else fail(config.source(), ": targets.pixel.encoder = '", encoder_, "' (expected vae or taehv)");
    size_ = config_size(config, "targets.pixel.image_size", {64, 64});
    check(size_[0] % 8 == 0 && size_[1] % 8 == 0, config.source(), ": targets.pixel.image_size must be multiples of 8");
    hash_ = io::file_hash_hex(weights_);
  }
  std::string kind() const override { return "pixel"; }
  json version_fields() const override {
    return {{"encoder_hash", hash_}, {"encoder", encoder_}, {"image_size", size_}};
  }
  EpisodeTargets compute(const Episode& episode, const std::string& source) override {
    EpisodeTargets out;
    out.kind = kind();
    timesteps(episode, out);
    auto latents = encode_future_frames(episode, out.t_future, size_, source, [&](const torch::Tensor& x) {
      if (vae_) return vae_->latent(x * 2.0 - 1.0);  // [B, C, h, w]
      // TAEHV is a video codec: a still frame repeated over 4 frames gives one latent frame.
      return taehv_->encode_video(x.unsqueeze(1).expand({x.size(0), 4, 3, x.size(2), x.size(3)})).select(1, 0);
    });
    out.arrays["latents"] = to_array(latents);
    return out;
  }

 private:
  std::string weights_, hash_, encoder_;
  std::vector<int64_t> size_;
  PixelVae vae_ = nullptr;
  Taehv taehv_ = nullptr;
};

template <typename F>
auto with_h5(const std::string& path, F&& f) -> decltype(f()) {
  std::lock_guard<std::recursive_mutex> lock(io::h5::mutex());
  io::h5::quiet();
  try {
    return f();
  } catch (const H5::Exception& e) {
    fail(path, ": HDF5 error: ", e.getDetailMsg());
  }
}

void write_string_attr(H5::H5Object& obj, const std::string& name, const std::string& value) {
  H5::StrType type(H5::PredType::C_S1, std::max<size_t>(1, value.size()));
  H5::Attribute attr = obj.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
  attr.write(type, value);
}

std::string read_string_attr(const H5::H5Object& obj, const std::string& name) {
  H5::Attribute attr = obj.openAttribute(name);
  std::string value;
  attr.read(attr.getStrType(), value);
  return value;
}

}  // namespace

std::vector<std::string> parse_target_kinds(const std::string& list) {
  std::vector<std::string> kinds;
  std::stringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item.empty()) continue;
    const auto& all = target_kinds();
    if (std::find(all.begin(), all.end(), item) == all.end())
      fail_usage("--targets: unknown target kind '", item, "' (expected flow3d, dino, pixel)");
    if (std::find(kinds.begin(), kinds.end(), item) == kinds.end()) kinds.push_back(item);
  }
  if (kinds.empty()) fail_usage("--targets: no target kind given (expected a list of flow3d, dino, pixel)");
  return kinds;
}

std::unique_ptr<TargetComputer> make_target_computer(const std::string& kind, const Config& config) {
  if (kind == "flow3d") return std::make_unique<Flow3dComputer>(config);
  if (kind == "dino") return std::make_unique<DinoComputer>(config);
  if (kind == "pixel") return std::make_unique<PixelComputer>(config);
  fail("unknown target kind '", kind, "' (expected flow3d, dino, pixel)");
}

void target_timesteps(const std::vector<int64_t>& t_ns, double horizon_s, std::vector<int64_t>* t,
                      std::vector<int64_t>* t_future) {
  t->clear();
  t_future->clear();
  if (t_ns.empty()) return;
  const int64_t horizon_ns = static_cast<int64_t>(std::llround(horizon_s * 1e9));
  for (size_t i = 0; i < t_ns.size(); ++i) {
    const int64_t goal = t_ns[i] + horizon_ns;
    if (goal > t_ns.back()) break;
    // Nearest frame to t + horizon.
    size_t j = static_cast<size_t>(std::lower_bound(t_ns.begin(), t_ns.end(), goal) - t_ns.begin());
    if (j > 0 && (j == t_ns.size() || goal - t_ns[j - 1] < t_ns[j] - goal)) --j;
    t->push_back(static_cast<int64_t>(i));
    t_future->push_back(static_cast<int64_t>(std::max(j, i)));
  }
}

std::string cache_path(const std::string& dataset_dir, const std::string& kind, const std::string& episode_file) {
  const std::string stem = std::filesystem::path(episode_file).stem().string();
  return fs::join(fs::join(fs::join(dataset_dir, "targets"), kind), stem + ".h5");
}

void write_target_cache(const std::string& path, const EpisodeTargets& targets, const std::string& version) {
  fs::AtomicPath out(path);
  with_h5(path, [&] {
    H5::H5File file(out.tmp(), H5F_ACC_TRUNC);
    write_string_attr(file, "version", version);
    write_string_attr(file, "kind", targets.kind);
    for (const auto& [name, value] : targets.attributes) write_string_attr(file, name, value);
    auto write_i64 = [&](const std::string& name, const std::vector<int64_t>& v) {
      hsize_t dims[1] = {v.size()};
      H5::DataSet ds = file.createDataSet(name, H5::PredType::STD_I64LE, H5::DataSpace(1, dims));
      if (!v.empty()) ds.write(v.data(), H5::PredType::NATIVE_INT64);
    };
    write_i64("t", targets.t);
    write_i64("t_future", targets.t_future);
    for (const auto& [name, array] : targets.arrays) {
      std::vector<hsize_t> dims(array.shape.begin(), array.shape.end());
      int64_t n = 1;
      for (int64_t d : array.shape) n *= d;
      check(static_cast<int64_t>(array.values.size()) == n, path, ": target '", name, "' has ", array.values.size(),
            " values for its shape");
      H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
      if (name == "mask") {
        std::vector<uint8_t> bytes(array.values.begin(), array.values.end());
        H5::DataSet ds = file.createDataSet(name, H5::PredType::STD_U8LE, space);
        if (n) ds.write(bytes.data(), H5::PredType::NATIVE_UINT8);
      } else {
        H5::DSetCreatPropList props;
        if (n > 0 && !dims.empty()) {
          std::vector<hsize_t> chunk = dims;
          chunk[0] = 1;  // one timestep per chunk
          props.setChunk(static_cast<int>(chunk.size()), chunk.data());
          props.setDeflate(1);
        }
        H5::DataSet ds = file.createDataSet(name, H5::PredType::IEEE_F32LE, space, props);
        if (n) ds.write(array.values.data(), H5::PredType::NATIVE_FLOAT);
      }
    }
    file.close();
  });
  out.commit();
}

std::string read_cache_version(const std::string& path) {
  if (!fs::exists(path)) return "";
  try {
    return with_h5(path, [&] {
      H5::H5File file(path, H5F_ACC_RDONLY);
      return read_string_attr(file, "version");
    });
  } catch (const Error&) {
    return "";
  }
}

EpisodeTargets read_target_cache(const std::string& path) {
  if (!fs::exists(path)) fail(path, ": no such target cache (run `egowam prepare --targets ...`)");
  return with_h5(path, [&] {
    H5::H5File file(path, H5F_ACC_RDONLY);
    EpisodeTargets out;
    out.kind = read_string_attr(file, "kind");
    out.attributes["version"] = read_string_attr(file, "version");
    if (file.attrExists("grid")) out.attributes["grid"] = read_string_attr(file, "grid");
    auto read_i64 = [&](const std::string& name) {
      if (!file.nameExists(name)) fail(path, ": target cache lacks '", name, "'");
      H5::DataSet ds = file.openDataSet(name);
      std::vector<int64_t> v(static_cast<size_t>(ds.getSpace().getSimpleExtentNpoints()));
      if (!v.empty()) ds.read(v.data(), H5::PredType::NATIVE_INT64);
      return v;
    };
    out.t = read_i64("t");
    out.t_future = read_i64("t_future");
    for (const char* name : {"query_uv", "xyz_cam", "flow", "mask", "features", "latents"}) {
      if (!file.nameExists(name)) continue;
      H5::DataSet ds = file.openDataSet(name);
      H5::DataSpace space = ds.getSpace();
      std::vector<hsize_t> dims(static_cast<size_t>(space.getSimpleExtentNdims()));
      space.getSimpleExtentDims(dims.data());
      TargetArray a;
      a.shape.assign(dims.begin(), dims.end());
      a.values.resize(static_cast<size_t>(space.getSimpleExtentNpoints()));
      if (!a.values.empty()) ds.read(a.values.data(), H5::PredType::NATIVE_FLOAT);
      out.arrays[name] = std::move(a);
    }
    return out;
  });
}

PrepareReport prepare_targets(const Config& config, const std::string& dataset_dir,
                              const std::vector<std::string>& kinds, bool force) {
  const auto start = std::chrono::steady_clock::now();
  io::Dataset dataset = io::Dataset::open(dataset_dir);
  PrepareReport report;
  fs::ensure_dir(fs::join(dataset_dir, "targets"));
  config.save(fs::join(fs::join(dataset_dir, "targets"), "config.yaml"));
  for (const std::string& kind : kinds) {
    auto computer = make_target_computer(kind, config);
    Progress progress("prepare " + kind, dataset.size(), "episode");
    for (const auto& entry : dataset.episodes()) {
      const std::string path = cache_path(dataset_dir, kind, entry.file);
      const std::string version = computer->version(entry.embodiment);
      const std::string existing = read_cache_version(path);
      if (!force && existing == version) {
        ++report.skipped;
        progress.tick(1, "skipped " + std::to_string(report.skipped));
        continue;
      }
      if (!existing.empty() && existing != version) {
        ++report.stale;
        log_info(path, ": stale cache (was ", existing, ", now ", version, "): rebuilding");
      }
      io::ReadOptions read;
      read.images = kind != "flow3d";
      Episode episode = io::read_episode(entry.path, read);
      EpisodeTargets targets = computer->compute(episode, entry.path);
      write_target_cache(path, targets, version);
      ++report.computed;
      report.timesteps += static_cast<int64_t>(targets.t.size());
      progress.tick(1, std::to_string(report.timesteps) + " timesteps");
    }
    progress.finish();
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  log_info("prepare: ", report.computed, " computed, ", report.skipped, " up to date, ", report.stale,
           " stale rebuilt, ", report.timesteps, " timesteps in ", format_duration(report.seconds));
  return report;
}

std::map<std::string, double> bench_targets(const Config& config, const std::string& dataset_dir,
                                            const std::vector<std::string>& kinds, int max_episodes) {
  io::Dataset dataset = io::Dataset::open(dataset_dir);
  std::map<std::string, double> rates;
  for (const std::string& kind : kinds) {
    auto computer = make_target_computer(kind, config);
    int64_t targets = 0;
    double seconds = 0;
    int n = 0;
    for (const auto& entry : dataset.episodes()) {
      if (n++ >= max_episodes) break;
      io::ReadOptions read;
      read.images = kind != "flow3d";
      Episode episode = io::read_episode(entry.path, read);
      const auto start = std::chrono::steady_clock::now();
      EpisodeTargets out = computer->compute(episode, entry.path);
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      targets += static_cast<int64_t>(out.t.size());
    }
    rates[kind] = seconds > 0 ? static_cast<double>(targets) / seconds : 0.0;
    std::printf("targets/%s: %lld targets in %.3f s = %.1f targets/s\n", kind.c_str(),
                static_cast<long long>(targets), seconds, rates[kind]);
  }
  return rates;
}

}  // namespace egowam::targets
