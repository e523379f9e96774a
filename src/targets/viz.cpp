#include "egowam/targets/viz.h"

#include <torch/torch.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/data/action_chunk.h"
#include "egowam/io/episode_store.h"
#include "egowam/targets/cache.h"
#include "egowam/targets/flow3d.h"
#include "egowam/targets/frames.h"
#include "egowam/targets/picture.h"
#include "egowam/targets/pixel_vae.h"
#include "egowam/targets/vit.h"

namespace egowam::targets {
namespace {

cv::Mat frame_bgr(const CameraStream& cam, int64_t t, int scale) {
  cv::Mat rgb(cam.height, cam.width, CV_8UC3,
              const_cast<uint8_t*>(cam.rgb.data() + t * static_cast<size_t>(cam.height) * cam.width * 3));
  cv::Mat bgr, big;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::resize(bgr, big, cv::Size(cam.width * scale, cam.height * scale), 0, 0, cv::INTER_NEAREST);
  return big;
}

void draw_flow(cv::Mat& canvas, const io::import::PointTracks& tracks, const Flow3dTarget& f, int scale, const cv::Scalar& color) {
  for (size_t q = 0; q < f.mask.size(); ++q) {
    if (!f.mask[q]) continue;
    const Eigen::Vector3d x(f.xyz_cam[q * 3], f.xyz_cam[q * 3 + 1], f.xyz_cam[q * 3 + 2]);
    const Eigen::Vector3d s(f.flow[q * 3], f.flow[q * 3 + 1], f.flow[q * 3 + 2]);
    const Eigen::Vector3d a = tracks.K * x, b = tracks.K * (x + s);
    if (a.z() <= 0 || b.z() <= 0) continue;
    cv::Point pa(static_cast<int>(a.x() / a.z() * scale), static_cast<int>(a.y() / a.z() * scale));
    cv::Point pb(static_cast<int>(b.x() / b.z() * scale), static_cast<int>(b.y() / b.z() * scale));
    cv::circle(canvas, pa, 1, color, -1);
    if (s.norm() > 1e-3) cv::arrowedLine(canvas, pa, pb, color, 1, cv::LINE_AA, 0, 0.25);
  }
}

}  // namespace

std::vector<std::string> viz_targets(const Config& config, const std::string& episode_path, const std::string& out_dir,
                                     int64_t t) {
  Episode episode = io::read_episode(episode_path);
  auto cam_it = episode.cameras.find("ego");
  if (cam_it == episode.cameras.end()) fail(episode_path, ": episode has no camera/ego");
  const CameraStream& cam = cam_it->second;
  std::vector<int64_t> ts, futures;
  target_timesteps(episode.t_ns, data::ChunkSpec::from_config(config, episode.meta.embodiment).horizon_s, &ts, &futures);
  if (ts.empty()) fail(episode_path, ": episode is shorter than the horizon; nothing to show");
  if (t < 0 || t >= static_cast<int64_t>(ts.size()))
    fail(episode_path, ": --t ", t, " outside the valid timesteps 0..", ts.size() - 1);
  const int64_t t_future = futures[t];
  const int scale = std::max(1, 256 / std::max(cam.width, cam.height));
  fs::ensure_dir(out_dir);
  std::vector<std::string> written;

  // Flow: stabilised (green) next to unstabilised (red).
  if (episode.tracks) {
    io::import::PointTracks tracks = io::import::tracks_from_episode(episode, episode_path);
    Flow3dOptions opt;
    opt.num_queries = config.get<int>("targets.flow3d.num_queries", 256);
    opt.scene_only = flow3d_scene_only(config);
    Flow3dTarget stabilised = compute_flow3d(tracks, t, t_future, opt);
    opt.stabilise = false;
    Flow3dTarget raw = compute_flow3d(tracks, t, t_future, opt);
    cv::Mat left = frame_bgr(cam, t, scale), right = frame_bgr(cam, t, scale), both;
    draw_flow(left, tracks, stabilised, scale, cv::Scalar(0, 255, 0));
    draw_flow(right, tracks, raw, scale, cv::Scalar(0, 0, 255));
    cv::hconcat(left, right, both);
    written.push_back(fs::join(out_dir, "flow3d.png"));
    write_png(written.back(), both);
  } else {
    log_warn(episode_path, ": no tracks/, flow3d picture skipped");
  }

  torch::NoGradGuard no_grad;
  const size_t frame_bytes = static_cast<size_t>(cam.height) * cam.width * 3;
  // DINO PCA.
  const std::string dino_weights = config.get<std::string>("targets.dino.weights", "");
  if (!dino_weights.empty()) {
    Vit vit = load_vit(dino_weights, config.get<int64_t>("targets.dino.heads", 6));
    auto size = config.get<std::vector<int64_t>>("targets.dino.image_size", {56, 56});
    auto x = frame_to_tensor(cam.rgb.data() + t_future * frame_bytes, cam.height, cam.width, static_cast<int>(size[0]),
                             static_cast<int>(size[1])).unsqueeze(0);  // [1, 3, H, W]
    auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1});
    auto std = torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1});
    VitOutput o = vit->forward_features((x - mean) / std);
    auto f = o.patches[0];                         // [P, D]
    auto rgb = pca_rgb(f, f, o.grid_h, o.grid_w);  // [3, Gh, Gw]
    cv::Mat pca = tensor_to_bgr(rgb, 1), pca_big, both;
    cv::resize(pca, pca_big, cv::Size(cam.width * scale, cam.height * scale), 0, 0, cv::INTER_NEAREST);
    cv::hconcat(frame_bgr(cam, t_future, scale), pca_big, both);
    written.push_back(fs::join(out_dir, "dino_pca.png"));
    write_png(written.back(), both);
  } else {
    log_warn("targets.dino.weights is empty, DINO picture skipped");
  }

  // VAE reconstruction.
  const std::string vae_weights = config.get<std::string>("targets.pixel.weights", "");
  if (!vae_weights.empty() && config.get<std::string>("targets.pixel.encoder", "vae") == "vae") {
    PixelVae vae = load_pixel_vae(vae_weights);
    auto size = config.get<std::vector<int64_t>>("targets.pixel.image_size", {64, 64});
    auto x = frame_to_tensor(cam.rgb.data() + t_future * frame_bytes, cam.height, cam.width, static_cast<int>(size[0]),
                             static_cast<int>(size[1])).unsqueeze(0);
    auto recon = (vae->decode(vae->latent(x * 2 - 1)) + 1) / 2;  // [1, 3, H, W]
    cv::Mat input = tensor_to_bgr(x[0], 1), output = tensor_to_bgr(recon[0], 1), a, b, both;
    cv::resize(input, a, cv::Size(cam.width * scale, cam.height * scale), 0, 0, cv::INTER_NEAREST);
    cv::resize(output, b, a.size(), 0, 0, cv::INTER_NEAREST);
    cv::hconcat(a, b, both);
    written.push_back(fs::join(out_dir, "pixel.png"));
    write_png(written.back(), both);
  } else {
    log_warn("targets.pixel.weights is empty (or not a pixel VAE), pixel picture skipped");
  }
  for (const auto& p : written) log_info("viz-targets: wrote ", p);
  return written;
}

}  // namespace egowam::targets
