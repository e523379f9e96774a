#pragma once
// Pictures of world targets for one episode (`egowam viz-targets EPISODE`), each drawn by its
// kind (targets::TargetKind::picture), in registry order; today:
//   flow3d.png   the ego frame at t with each query's stabilised 3D flow drawn as an arrow
//                from X_t to X_t + s projected with K (static background stays a dot);
//                unstabilised flow beside it for contrast
//   dino_pca.png the frame at t+T next to its DINO patch features projected onto their first
//                three principal components as RGB
//   pixel.png    the frame at t+T next to the VAE's reconstruction
// A panel whose inputs are absent (no tracks, no weights configured) is skipped with a warning.
#include <cstdint>
#include <string>
#include <vector>

namespace egowam {
class Config;
}

namespace egowam::targets {

/// Writes the PNGs into `out_dir` (created); returns the paths written.
std::vector<std::string> viz_targets(const Config& config, const std::string& episode_path, const std::string& out_dir,
                                     int64_t t);

}  // namespace egowam::targets
