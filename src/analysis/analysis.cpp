#include "egowam/analysis/analysis.h"

#include <torch/torch.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>
#include <opencv2/imgproc.hpp>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/data/action_chunk.h"
#include "egowam/data/stats.h"
#include "egowam/eval/effects.h"
#include "egowam/core/plot.h"
#include "egowam/io/episode_store.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/model_config.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/model/wam.h"
#include "egowam/targets/frames.h"
#include "egowam/targets/picture.h"
#include "egowam/targets/pixel_vae.h"
#include "egowam/train/loader.h"
#include "egowam/train/trainer.h"

namespace egowam::analysis {
namespace {

constexpr int kScale = 3;  // 64 px frames drawn at 192 px

// A run's newest checkpoint, its model and a loader over its training data (no augmentation).
struct LoadedRun {
  Config config;
  std::string checkpoint;
  model::Wam wam = nullptr;
  std::unique_ptr<train::CoTrainLoader> loader;

  // `data`: embodiment -> dataset folders to read instead of the run's training data (their
  // 'train' split; embodiments the run does not have are an error, missing ones are dropped).
  LoadedRun(const std::string& run_dir, bool with_world_head, int64_t batch,
            const std::map<std::string, std::vector<std::string>>* data = nullptr) {
    checkpoint = run::latest_checkpoint(run_dir);
    config = model::load_checkpoint_config(checkpoint);
    wam = model::Wam(model::ModelConfig::from_config(config), with_world_head);
    model::load_inference_weights(checkpoint, *wam);
    wam->eval();
    if (data) {
      YAML::Node node(YAML::NodeType::Map);
      for (const auto& [embodiment, dirs] : *data) {
        check(config.has("train.data." + embodiment), run_dir, ": held-out data for embodiment '", embodiment,
              "', which the run does not train on");
        YAML::Node list(YAML::NodeType::Sequence);
        for (const auto& d : dirs) list.push_back(d);
        node[embodiment] = list;
      }
      config.set_node("train.data", node);
    }
    auto episodes = train::training_episodes(config);
    std::vector<std::string> embodiments;
    for (const auto& [e, _] : episodes) embodiments.push_back(e);
    auto options = train::LoaderOptions::from_config(config, embodiments);
    options.augment = false;
    if (!with_world_head) options.world_target.clear();
    train::expect_current_caches(options, config);
    for (auto& [_, b] : options.batch_size) b = batch;
    auto stats = data::NormalizerStats::load(fs::join(checkpoint, "stats.json"));
    stats.check_rotation(data::to_string(data::rotation_rep_from_config(config)), config.source() + ": data.rotation");
    loader = std::make_unique<train::CoTrainLoader>(episodes, data::chunk_specs_for(config, embodiments), stats,
                                                    options);
  }

  // `n` samples of an embodiment spread evenly over its training frames.
  std::vector<train::SampleRef> spread(const std::string& embodiment, int64_t n) const {
    const auto& source = loader->source(embodiment);
    std::vector<train::SampleRef> refs;
    for (int64_t i = 0; i < n; ++i) refs.push_back(source.locate((2 * i + 1) * source.num_samples() / (2 * n)));
    return refs;
  }
};

cv::Mat to_bgr(const torch::Tensor& chw01) { return targets::tensor_to_bgr(chw01, kScale); }

// Pinhole intrinsics fitted by least squares to u = fx x/z + cx, v = fy y/z + cy.
std::array<double, 4> fit_intrinsics(const torch::Tensor& uv, const torch::Tensor& xyz) {  // [M, 2], [M, 3]
  auto z = xyz.select(1, 2);
  auto ok = z > 1e-3;
  std::array<double, 4> k{1, 0, 1, 0};
  for (int axis = 0; axis < 2; ++axis) {
    auto a = (xyz.select(1, axis) / z.clamp_min(1e-3)).masked_select(ok).to(torch::kDouble);
    auto b = uv.select(1, axis).masked_select(ok).to(torch::kDouble);
    if (a.numel() < 2) continue;
    double ma = a.mean().item<double>(), mb = b.mean().item<double>();
    double var = (a - ma).pow(2).sum().item<double>();
    double f = var > 1e-12 ? ((a - ma) * (b - mb)).sum().item<double>() / var : 1.0;
    k[2 * axis] = f;
    k[2 * axis + 1] = mb - f * ma;
  }
  return k;
}

// Arrows from each query's pixel: a 3-value flow is a 3D displacement, drawn to the projection
// of xyz + flow with `k`; a 2-value one an image-plane displacement in fractions of the image
// (width, height) = `hw`, drawn as it is.
void draw_flow(cv::Mat& canvas, const torch::Tensor& uv, const torch::Tensor& xyz, const torch::Tensor& flow,
               const torch::Tensor& mask, const std::array<double, 4>& k, std::array<int64_t, 2> hw,
               const cv::Scalar& color) {
  for (int64_t q = 0; q < uv.size(0); ++q) {
    if (mask.defined() && mask[q].item<float>() < 0.5f) continue;
    cv::Point2d a(uv[q][0].item<double>() * kScale, uv[q][1].item<double>() * kScale), b;
    if (flow.size(1) == 2) {
      b = a + cv::Point2d(flow[q][0].item<double>() * hw[1] * kScale, flow[q][1].item<double>() * hw[0] * kScale);
    } else {
      auto end = (xyz[q] + flow[q]).to(torch::kDouble);
      double z = end[2].item<double>();
      if (z < 1e-3) continue;
      b = cv::Point2d((k[0] * end[0].item<double>() / z + k[1]) * kScale, (k[2] * end[1].item<double>() / z + k[3]) * kScale);
    }
    cv::arrowedLine(canvas, a, b, color, 1, cv::LINE_AA, 0, 0.25);
  }
}

// Features [N, D] on a square patch grid as PCA-RGB in the basis of `basis_of`.
torch::Tensor square_pca_rgb(const torch::Tensor& features, const torch::Tensor& basis_of) {
  const int64_t side = static_cast<int64_t>(std::lround(std::sqrt(static_cast<double>(features.size(0)))));
  check(side * side == features.size(0), "world samples: the patch-feature target has ", features.size(0),
        " patch tokens, not a square grid");
  return targets::pca_rgb(features, basis_of, side, side);
}

cv::Mat fit_to(const cv::Mat& image, const cv::Size& size) {
  cv::Mat out;
  cv::resize(image, out, size, 0, 0, cv::INTER_NEAREST);
  return out;
}

void label(cv::Mat& panel, const std::string& text) {
  cv::putText(panel, text, cv::Point(4, 14), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(panel, text, cv::Point(4, 14), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

}  // namespace

EmbeddingSummary embodiment_alignment(const std::vector<double>& values, int64_t dim, const std::vector<int64_t>& labels,
                                      const std::vector<double>& progress, int k) {
  const int64_t n = static_cast<int64_t>(labels.size());
  check(dim > 0 && static_cast<int64_t>(values.size()) == n * dim && static_cast<int64_t>(progress.size()) == n,
        "embodiment alignment: ", values.size(), " values, ", n, " labels and ", progress.size(),
        " progress values do not describe n x dim = ", n, " x ", dim);
  check(n > k && k > 0, "embodiment alignment: need n > k > 0, got n ", n, ", k ", k);
  auto x = torch::from_blob(const_cast<double*>(values.data()), {n, dim}, torch::kDouble).clone();
  auto label = torch::tensor(labels);
  auto phase = torch::tensor(progress, torch::kDouble);
  auto uniq = std::get<0>(torch::_unique(label));
  check(uniq.numel() >= 2, "embodiment alignment: needs two embodiments, the labels hold ", uniq.numel());

  // Fraction of each point's k nearest neighbours (self excluded) from another embodiment,
  // and that fraction under random labels with the same counts: (n - n_e) / (n - 1).
  auto neighbour_mixing = [&](const torch::Tensor& points, double* other_fraction) {
    auto d = torch::cdist(points, points);
    d.fill_diagonal_(std::numeric_limits<double>::infinity());
    auto nn = std::get<1>(d.topk(k, 1, /*largest=*/false));  // [n, k]
    auto other = (label.index({nn}) != label.unsqueeze(1)).to(torch::kDouble).mean(1);  // [n]
    auto same_count = (label.unsqueeze(1) == label.unsqueeze(0)).to(torch::kDouble).sum(1);  // n_e per point
    auto expected = (double(n) - same_count) / double(n - 1);
    *other_fraction = other.mean().item<double>();
    return *other_fraction / expected.mean().item<double>();
  };
  EmbeddingSummary s;
  s.k = k;
  s.mixing = neighbour_mixing(x, &s.other_fraction);
  auto centred = x.clone();
  for (int64_t i = 0; i < uniq.numel(); ++i) {
    auto rows = label == uniq[i];
    centred.index_put_({rows}, x.index({rows}) - x.index({rows}).mean(0, true));
  }
  double unused = 0;
  s.centred_mixing = neighbour_mixing(centred, &unused);

  // Progress gap to the nearest other-embodiment neighbour, relative to all cross pairs.
  auto cross = label.unsqueeze(1) != label.unsqueeze(0);  // [n, n]
  auto d = torch::cdist(centred, centred).masked_fill(cross.logical_not(), std::numeric_limits<double>::infinity());
  auto nearest = d.argmin(1);
  const double gap = (phase - phase.index({nearest})).abs().mean().item<double>();
  auto pair_gap = (phase.unsqueeze(1) - phase.unsqueeze(0)).abs();
  const double chance = pair_gap.masked_select(cross).mean().item<double>();
  s.phase_gap = chance > 0 ? gap / chance : 0;
  return s;
}

EmbeddingSummary embedding_projection(const std::string& run_dir, int64_t points, int k, const std::string& png,
                                      uint64_t seed) {
  check(points > k && k > 0, "embedding projection: need points > k > 0, got points ", points, ", k ", k);
  torch::NoGradGuard no_grad;
  LoadedRun run(run_dir, /*with_world_head=*/false, points);
  const auto embodiments = run.loader->embodiments();
  check(embodiments.size() >= 2, run_dir, ": embedding projection needs two embodiments, the run has ",
        embodiments.size());
  std::vector<torch::Tensor> embeddings;
  std::vector<int64_t> labels;
  std::vector<double> progress;
  for (size_t e = 0; e < embodiments.size(); ++e) {
    const auto& source = run.loader->source(embodiments[e]);
    const auto refs = run.spread(embodiments[e], points);
    for (const auto& r : refs)
      progress.push_back(double(r.t) / double(std::max<int64_t>(1, source.entry(r.episode).length - 1)));
    auto batch = source.make_batch(refs, seed);
    embeddings.push_back(run.wam->encode(batch).action.mean(1));  // [points, D]
    labels.insert(labels.end(), static_cast<size_t>(points), static_cast<int64_t>(e));
  }
  auto x = torch::cat(embeddings).to(torch::kDouble).contiguous();  // [n, D]
  const int64_t n = x.size(0);
  EmbeddingSummary s = embodiment_alignment(std::vector<double>(x.data_ptr<double>(), x.data_ptr<double>() + x.numel()),
                                            x.size(1), labels, progress, k);
  s.points_per_embodiment = points;

  // 2-D PCA for the picture.
  auto centred = x - x.mean(0, true);
  auto svd = torch::linalg_svd(centred, /*full_matrices=*/false);
  auto sv2 = std::get<1>(svd).pow(2);
  const double total = sv2.sum().item<double>();
  s.explained[0] = total > 0 ? sv2[0].item<double>() / total : 0;
  s.explained[1] = total > 0 && sv2.size(0) > 1 ? sv2[1].item<double>() / total : 0;
  auto pc = torch::matmul(centred, std::get<2>(svd).slice(0, 0, 2).t());  // [n, 2]
  std::vector<ScatterSeries> series;
  for (size_t e = 0; e < embodiments.size(); ++e) {
    ScatterSeries ser;
    ser.name = embodiments[e];
    for (int64_t i = 0; i < n; ++i)
      if (labels[i] == static_cast<int64_t>(e)) {
        ser.x.push_back(pc[i][0].item<double>());
        ser.y.push_back(pc[i][1].item<double>());
      }
    series.push_back(ser);
  }
  std::ostringstream title;
  title << std::fixed << std::setprecision(2) << "trunk embeddings (PCA " << 100 * s.explained[0] << "% / "
        << 100 * s.explained[1] << "%), " << k << "-NN mixing " << s.mixing << ", centred " << s.centred_mixing
        << ", phase gap " << s.phase_gap;
  plot_scatter(png, title.str(), series);
  s.figure = png;
  return s;
}

std::map<std::string, WorldFit> world_fit(const std::string& run_dir,
                                          const std::map<std::string, std::vector<std::string>>& heldout, int samples,
                                          int draws, uint64_t seed) {
  check(samples > 0 && draws > 0, "world fit: need samples and draws > 0, got ", samples, ", ", draws);
  torch::NoGradGuard no_grad;
  LoadedRun run(run_dir, /*with_world_head=*/true, samples, &heldout);
  check(run.wam->has_world_head(), run_dir, ": no world head to evaluate");
  const int64_t steps = run.wam->config().world.steps;
  torch::manual_seed(seed);
  std::map<std::string, WorldFit> out;
  for (const auto& embodiment : run.loader->embodiments()) {
    auto batch = run.loader->source(embodiment).make_batch(run.spread(embodiment, samples), seed);
    if (!batch.world.target.defined()) continue;
    const auto target = batch.world.target;  // [B, ...]
    const int64_t B = target.size(0);
    // The trunk once; the head from the true tokens and from those of the sample half the batch
    // away (a derangement for B > 1; the samples are spread over the frames in order, so that
    // one is of another episode, not a neighbouring frame), with the same noise draws.
    const auto encoded = run.wam->encode(batch);
    const auto shuffled_future = encoded.future.roll(std::max<int64_t>(1, B / 2), 0);
    const std::array<int64_t, 2> image_size{batch.ego.size(2), batch.ego.size(3)};
    torch::Tensor mean = torch::zeros_like(target), mean_shuffled = torch::zeros_like(target);
    for (int d = 0; d < draws; ++d) {
      const auto noise = torch::randn_like(target);
      mean += run.wam->world_head()->sample(encoded.future, batch.world, noise, steps, image_size);
      mean_shuffled += run.wam->world_head()->sample(shuffled_future, batch.world, noise, steps, image_size);
    }
    mean /= static_cast<double>(draws);
    mean_shuffled /= static_cast<double>(draws);
    // Weights [B, ...] of the elements that count: valid samples, known flow points.
    auto weight = torch::ones_like(target);
    if (batch.world.valid.defined()) {
      std::vector<int64_t> shape(target.dim(), 1);
      shape[0] = target.size(0);
      weight = weight * batch.world.valid.to(torch::kFloat).view(shape);
    }
    if (batch.world.point_mask.defined()) weight = weight * batch.world.point_mask.to(torch::kFloat).unsqueeze(-1);
    const double n = weight.sum().item<double>();
    if (n <= 0) continue;
    // The target's variance about its mean over the samples, per element position.
    auto count = weight.sum(0).clamp_min(1.0);                         // [...]
    auto target_mean = (target * weight).sum(0) / count;               // [...]
    WorldFit f;
    f.elements = static_cast<int64_t>(n);
    f.samples = static_cast<int64_t>((weight.flatten(1).sum(1) > 0).sum().item<int64_t>());
    f.mse = ((mean - target).pow(2) * weight).sum().item<double>() / n;
    f.variance = ((target - target_mean).pow(2) * weight).sum().item<double>() / n;
    f.explained = f.variance > 0 ? 1.0 - f.mse / f.variance : 0.0;
    f.mse_shuffled = ((mean_shuffled - target).pow(2) * weight).sum().item<double>() / n;
    // By what the queries lie on: is the head predicting the objects, or only the agent's arm?
    if (batch.world.query_part.defined()) {
      const std::pair<const char*, int> parts[] = {{"static", 0}, {"object", 1}, {"agent", 2}};
      for (const auto& [name, code] : parts) {
        const auto w = weight * (batch.world.query_part == code).to(torch::kFloat).unsqueeze(-1);  // [B, M, 3]
        const double count = w.sum().item<double>();
        if (count <= 0) continue;
        const auto part_mean = (target * w).flatten(0, 1).sum(0) / w.flatten(0, 1).sum(0).clamp_min(1.0);  // [3]
        const double mse = ((mean - target).pow(2) * w).sum().item<double>() / count;
        const double variance = ((target - part_mean).pow(2) * w).sum().item<double>() / count;
        // A part that does not move has no variance to explain: "no motion" (NaN), also when
        // rounding leaves a trace of one (image-plane flow of a fixed camera's static scene:
        // ~1e-14 against a target variance of ~1e-3 gave an "explained" of -1e13).
        const bool moves = variance > 1e-9 * f.variance && variance > 0;
        f.part_explained[name] = moves ? 1.0 - mse / variance : std::numeric_limits<double>::quiet_NaN();
        f.part_mse[name] = mse;
        f.part_elements[name] = static_cast<int64_t>(count / static_cast<double>(target.size(-1)));  // points, not values
      }
    }
    // Per sample: its squared-error difference over its counted elements, in units of variance.
    const auto per_weight = weight.flatten(1).sum(1);                                    // [B]
    const auto per_gap = (((mean_shuffled - target).pow(2) - (mean - target).pow(2)) * weight).flatten(1).sum(1);
    std::vector<double> gaps;
    for (int64_t b = 0; b < B && f.variance > 0; ++b) {
      const double w = per_weight[b].item<double>();
      if (w > 0) gaps.push_back(per_gap[b].item<double>() / w / f.variance);
    }
    if (gaps.size() > 1) {  // the t-interval over samples of effects.h (one row: over its entries)
      const auto e = eval::paired_effect({gaps}, {std::vector<double>(gaps.size(), 0.0)});
      f.gap = e.estimate;
      f.gap_lower = e.ci.lower;
      f.gap_upper = e.ci.upper;
    }
    out[embodiment] = f;
  }
  return out;
}

double world_samples(const std::string& run_dir, int samples, const std::string& png, uint64_t seed) {
  check(samples > 0, "world samples: need at least one sample, got ", samples);
  torch::NoGradGuard no_grad;
  LoadedRun run(run_dir, /*with_world_head=*/true, samples);
  const model::WorldSpec& world = run.wam->config().world;
  const model::WorldPicture picture = model::world_head(world.head).picture;
  check(picture != model::WorldPicture::kNone && run.wam->has_world_head(), run_dir, ": model.world.head is '",
        world.head, "': no world head to sample");
  targets::PixelVae vae = nullptr;
  if (picture == model::WorldPicture::kDecoded)
    vae = targets::load_pixel_vae(
        run.config.get<std::string>(targets::target_kind(model::world_head(world.head).target).weights_key, ""));
  const int64_t steps = world.steps;
  torch::manual_seed(seed);
  std::vector<cv::Mat> rows;
  double se = 0;
  int64_t counted = 0;
  for (const auto& embodiment : run.loader->embodiments()) {
    auto refs = run.spread(embodiment, samples);
    auto batch = run.loader->source(embodiment).make_batch(refs, seed);
    if (!batch.world.target.defined()) continue;
    auto target = batch.world.target;
    auto pred = run.wam->sample_world(batch, torch::randn_like(target), steps);
    const auto& source = run.loader->source(embodiment);
    for (int i = 0; i < samples; ++i) {
      if (batch.world.valid.defined() && batch.world.valid[i].item<float>() < 0.5f) continue;
      se += (pred[i] - target[i]).pow(2).mean().item<double>();
      ++counted;
      std::vector<cv::Mat> panels;
      if (picture == model::WorldPicture::kFlow) {
        cv::Mat canvas = to_bgr(batch.ego[i]);
        check(batch.world.query_xyz.defined(), run_dir, ": point-query samples need the queries' 3D positions");
        auto k = fit_intrinsics(batch.world.query_uv[i], batch.world.query_xyz[i]);
        auto mask = batch.world.point_mask.defined() ? batch.world.point_mask[i] : torch::Tensor();
        const std::array<int64_t, 2> hw{batch.ego.size(2), batch.ego.size(3)};
        draw_flow(canvas, batch.world.query_uv[i], batch.world.query_xyz[i], target[i], mask, k, hw, cv::Scalar(60, 200, 60));
        draw_flow(canvas, batch.world.query_uv[i], batch.world.query_xyz[i], pred[i], mask, k, hw, cv::Scalar(40, 40, 230));
        label(canvas, embodiment + ": green tgt, red pred");
        panels.push_back(canvas);
      } else {
        const auto& entry = source.entry(refs[i].episode);
        io::EpisodeReader reader(entry.path, /*read_tracks=*/false);
        const int64_t tf = source.future_frame(refs[i].episode, refs[i].t);
        auto rgb = reader.rgb("ego", tf);
        cv::Mat future = to_bgr(targets::frame_to_tensor(rgb.data(), reader.height("ego"), reader.width("ego"),
                                                         reader.height("ego"), reader.width("ego")));
        label(future, embodiment + " t+T");
        panels.push_back(future);
        cv::Mat a, b;
        if (picture == model::WorldPicture::kDecoded) {
          a = to_bgr((vae->decode(target[i].unsqueeze(0))[0] + 1) / 2);
          b = to_bgr((vae->decode(pred[i].unsqueeze(0))[0] + 1) / 2);
        } else {
          a = to_bgr(square_pca_rgb(target[i], target[i]));
          b = to_bgr(square_pca_rgb(pred[i], target[i]));
        }
        a = fit_to(a, future.size());
        b = fit_to(b, future.size());
        label(a, picture == model::WorldPicture::kDecoded ? "target (decoded)" : "target PCA");
        label(b, picture == model::WorldPicture::kDecoded ? "predicted (decoded)" : "predicted PCA");
        panels.push_back(a);
        panels.push_back(b);
      }
      cv::Mat row;
      cv::hconcat(panels, row);
      rows.push_back(row);
    }
  }
  check(!rows.empty(), run_dir, ": no training sample has a valid world target");
  // Flow rows are one panel wide: lay them out in a grid of `samples` columns.
  cv::Mat image;
  if (picture == model::WorldPicture::kFlow) {
    std::vector<cv::Mat> lines;
    for (size_t r = 0; r < rows.size(); r += samples) {
      std::vector<cv::Mat> line(rows.begin() + r, rows.begin() + std::min(rows.size(), r + samples));
      while (static_cast<int>(line.size()) < samples) line.push_back(cv::Mat::zeros(rows[0].size(), rows[0].type()));
      cv::Mat l;
      cv::hconcat(line, l);
      lines.push_back(l);
    }
    cv::vconcat(lines, image);
  } else {
    cv::vconcat(rows, image);
  }
  targets::write_png(png, image);
  return se / static_cast<double>(counted);
}

}  // namespace egowam::analysis
