#pragma once
// The synthetic episodes' scene and its renderer (a checkered table with spheres and the end
// effectors' markers, rasterised with OpenCV): rgb, depth and segmentation of one view.
// Private to src/data/ (synthetic.cpp assembles episodes from it).
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "egowam/io/episode.h"

namespace egowam::data::synthetic {

inline constexpr int kSegLeftEe = 100, kSegRightEe = 101;

// splitmix64: a small generator whose output is the same on every platform (std::
// distributions are not), so a seed names one episode everywhere.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform(double lo = 0.0, double hi = 1.0) {
    return lo + (hi - lo) * static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0);
  }
  bool coin(double p = 0.5) { return uniform() < p; }

 private:
  uint64_t state_;
};

struct Sphere {
  Eigen::Vector3d c_world;
  double radius;
  cv::Scalar rgb;
  int seg_id;
};

struct Scene {
  double half_x = 0.5, half_y = 0.35;  // table top at z = 0
  double floor_z = -0.75;
  double check = 0.08;  // checker size, metres
  cv::Vec3b table_a, table_b, floor_rgb, sky_rgb;
  std::vector<Sphere> objects;
};

struct Marker {
  Pose T_world_ee;
  double grip;
  int seg_id;
  bool human;
};

struct Frame {
  cv::Mat rgb;    // [H, W] CV_8UC3, RGB order
  cv::Mat depth;  // [H, W] CV_32F, metres along the optical axis, 0 = no surface
  cv::Mat seg;    // [H, W] CV_32S
};

/// A random table scene: colours and 3-5 spheres.
Scene make_scene(Rng& rng);

/// Renders the scene seen from T_world_cam through K. `skip_seg` hides one marker (the
/// wrist camera's own end effector).
Frame render(const Scene& scene, const std::vector<Marker>& markers, const Pose& T_world_cam,
             const Eigen::Matrix3d& K, int height, int width, int skip_seg = -1);

}  // namespace egowam::data::synthetic
