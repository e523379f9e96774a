#pragma once
// What the encoders' pretraining files share. Private to src/pipeline/encoders/.
#include <cstddef>
#include <string>
#include <vector>

namespace egowam {
class Config;
}

namespace egowam::pipeline {

/// The mean of v[begin, end); NaN when empty.
double mean_between(const std::vector<double>& v, size_t begin, size_t end);
/// A loss as progress and log lines show it (4 decimals).
std::string format_loss(double v);
/// Writes the resolved config beside the weights (<out_path>.yaml).
void save_config_beside(const Config& config, const std::string& out_path);

}  // namespace egowam::pipeline
