// The encoder registry (one line per encoder file) and what their reports share.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/pipeline/pretrain.h"
#include "pipeline/encoders/encoder_base.h"

namespace egowam::pipeline {

double mean_between(const std::vector<double>& v, size_t begin, size_t end) {
  if (end <= begin) return std::nan("");
  return std::accumulate(v.begin() + begin, v.begin() + end, 0.0) / static_cast<double>(end - begin);
}

std::string format_loss(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4f", v);
  return buf;
}

void save_config_beside(const Config& config, const std::string& out_path) { config.save(out_path + ".yaml"); }

double PretrainReport::first_loss() const {
  const size_t n = std::max<size_t>(1, losses.size() / 10);
  return mean_between(losses, 0, std::min(n, losses.size()));
}

double PretrainReport::last_loss() const {
  const size_t n = std::max<size_t>(1, losses.size() / 10);
  return mean_between(losses, losses.size() - std::min(n, losses.size()), losses.size());
}

std::string PretrainReport::collapse() const {
  if (teacher_entropy.empty() || prototypes < 2) return "";
  const size_t n = std::max<size_t>(1, teacher_entropy.size() / 10);
  const size_t begin = teacher_entropy.size() - std::min(n, teacher_entropy.size());
  const double h = mean_between(teacher_entropy, begin, teacher_entropy.size());
  const double h_batch = mean_between(teacher_batch_entropy, begin, teacher_batch_entropy.size());
  if (h > 0.9 * std::log(static_cast<double>(prototypes))) return "uniform";
  if (h_batch < std::log(2.0)) return "one-hot";
  return "";
}

std::string PretrainReport::summary() const {
  std::string s = "loss " + format_loss(first_loss()) + " -> " + format_loss(last_loss());
  if (!collapse().empty()) s += "; the teacher collapsed (" + collapse() + ")";
  return s;
}

const std::vector<Encoder>& encoder_registry() {
  static const std::vector<Encoder> registry = {vae_encoder(), dino_encoder()};
  return registry;
}

const Encoder& encoder(const std::string& name) {
  for (const auto& e : encoder_registry())
    if (e.name == name) return e;
  std::string known;
  for (const auto& e : encoder_registry()) known += (known.empty() ? "" : ", ") + e.name;
  fail("unknown encoder '", name, "' (known: ", known, ")");
}

}  // namespace egowam::pipeline
