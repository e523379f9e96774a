#include "diagnostics.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/plot.h"
#include "egowam/train/metrics_log.h"
#include "egowam/train/trainer.h"

namespace egowam::train {

// The groups below the heads (every term's gradient reaches them) and their union.
std::vector<std::string> encoder_grad_groups() {
  return {kGradGroups[0], kGradGroups[1], kGradGroups[2], kGradGroups[3], "encoder"};
}
// Per-embodiment gradient norms per module group and, with two or more embodiments, the
// cosine of the first two's gradients over the shared groups (kGradGroups). Keeps the graph.
std::map<std::string, double> transfer_diagnostics(model::WamImpl& wam, const model::LossTerms& terms,
                                                   const std::vector<std::string>& embodiments) {
  std::vector<torch::Tensor> params;
  std::vector<int> group_of;  // index into kGradGroups, -1: none
  for (const auto& p : wam.named_parameters(true)) {
    if (!p.value().requires_grad()) continue;
    const std::string& name = p.key();
    int g = -1;
    if (name.rfind("stem_ego.", 0) == 0) g = 0;
    else if (name.rfind("stem_wrist_", 0) == 0) g = 1;
    else if (name.rfind("stem_proprio_", 0) == 0) g = 2;
    else if (name.rfind("trunk.", 0) == 0) g = 3;
    else if (name.rfind("action_head.", 0) == 0) g = 4;
    else if (name.rfind("world_head.", 0) == 0) g = 5;
    params.push_back(p.value());
    group_of.push_back(g);
  }
  std::vector<std::vector<torch::Tensor>> grads;  // [embodiment][parameter], undefined: unused
  std::map<std::string, double> out;
  for (const auto& e : embodiments) {
    auto it = terms.find("total/" + e);
    check(it != terms.end(), "train: the loss has no term 'total/", e, "'");
    grads.push_back(torch::autograd::grad({it->second}, params, {}, /*retain_graph=*/true, /*create_graph=*/false,
                                          /*allow_unused=*/true));
  }
  const size_t G = kGradGroups.size();
  for (size_t i = 0; i < embodiments.size(); ++i) {
    std::vector<double> sq(G, 0.0);
    for (size_t p = 0; p < params.size(); ++p)
      if (group_of[p] >= 0 && grads[i][p].defined()) sq[group_of[p]] += grads[i][p].pow(2).sum().item<double>();
    for (size_t g = 0; g < G; ++g) out["grad/" + embodiments[i] + "/" + kGradGroups[g]] = std::sqrt(sq[g]);
  }
  if (embodiments.size() >= 2) {
    std::map<std::string, std::array<double, 3>> acc;  // group -> (a.b, a.a, b.b)
    for (size_t p = 0; p < params.size(); ++p) {
      if (group_of[p] < 0 || !grads[0][p].defined() || !grads[1][p].defined()) continue;
      const std::string& group = kGradGroups[group_of[p]];
      if (std::find(kSharedGradGroups.begin(), kSharedGradGroups.end(), group) == kSharedGradGroups.end()) continue;
      const double ab = (grads[0][p] * grads[1][p]).sum().item<double>();
      const double aa = grads[0][p].pow(2).sum().item<double>(), bb = grads[1][p].pow(2).sum().item<double>();
      for (const std::string& key : {group, std::string("shared")}) {
        auto& a = acc[key];
        a[0] += ab;
        a[1] += aa;
        a[2] += bb;
      }
    }
    for (const auto& [group, a] : acc)
      if (a[1] > 0 && a[2] > 0) out["grad_cos/" + group] = a[0] / std::sqrt(a[1] * a[2]);
  }
  // With a world head: the action term's and the (lambda-weighted) world term's gradients over
  // the encoder both reach, their norms and cosine: whether the world head's signal pulls the
  // shared representation with the action's, against it, or drowns it.
  if (wam.has_world_head() && terms.count("world")) {
    const auto& m = wam.config();
    const auto action = terms.at("action") * m.world.action_weight, world = terms.at("world") * m.world.lambda;
    const auto ga = torch::autograd::grad({action}, params, {}, /*retain_graph=*/true, false, /*allow_unused=*/true);
    const auto gw = torch::autograd::grad({world}, params, {}, /*retain_graph=*/true, false, /*allow_unused=*/true);
    const auto groups = encoder_grad_groups();
    std::map<std::string, std::array<double, 3>> acc;  // group -> (a.a, w.w, a.w)
    for (size_t p = 0; p < params.size(); ++p) {
      if (group_of[p] < 0 || group_of[p] > 3) continue;  // the stems and the trunk
      const double aa = ga[p].defined() ? ga[p].pow(2).sum().item<double>() : 0.0;
      const double ww = gw[p].defined() ? gw[p].pow(2).sum().item<double>() : 0.0;
      const double aw = ga[p].defined() && gw[p].defined() ? (ga[p] * gw[p]).sum().item<double>() : 0.0;
      for (const std::string& key : {kGradGroups[static_cast<size_t>(group_of[p])], std::string("encoder")}) {
        auto& a = acc[key];
        a[0] += aa;
        a[1] += ww;
        a[2] += aw;
      }
    }
    for (const auto& g : groups) {
      const auto& a = acc[g];
      out["grad_term/action/" + g] = std::sqrt(a[0]);
      out["grad_term/world/" + g] = std::sqrt(a[1]);
      if (a[0] > 0 && a[1] > 0) out["grad_cos_term/" + g] = a[2] / std::sqrt(a[0] * a[1]);
    }
  }
  return out;
}
// Sum and sum of squares of every weight, in double: equal on every rank unless the ranks
// stepped differently.
double weights_checksum(model::WamImpl& wam) {
  torch::NoGradGuard no_grad;
  double sum = 0;
  for (const auto& p : wam.parameters()) {
    auto d = p.detach().to(torch::kFloat64);
    sum += d.sum().item<double>() + d.pow(2).sum().item<double>();
  }
  return sum;
}
void plot_losses(const std::string& run_dir) {
  auto table = read_metrics_csv(fs::join(run_dir, "metrics.csv"));
  std::vector<LineSeries> series;
  for (const auto& [name, values] : table) {
    if (name == "step" || name == "lr" || name.rfind("grad", 0) == 0 || name == "samples_per_s" ||
        name == "loader_wait_s" || name == "allreduce_s")
      continue;
    series.push_back({name, table.at("step"), values});
  }
  LinePlot plot{"training losses: " + run_dir, "step", "loss", true};
  try {
    plot_lines(fs::join(run_dir, "loss.png"), plot, series);
  } catch (const Error& e) {
    log_warn("train: loss plot not written: ", e.what());
  }
}

}  // namespace egowam::train
