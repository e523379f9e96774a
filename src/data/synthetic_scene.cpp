#include "data/synthetic_scene.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "egowam/geometry/se3.h"

namespace egowam::data::synthetic {

Scene make_scene(Rng& rng) {
  Scene scene;
  auto colour = [&](int lo, int hi) {
    return cv::Vec3b(static_cast<uint8_t>(rng.uniform(lo, hi)), static_cast<uint8_t>(rng.uniform(lo, hi)),
                     static_cast<uint8_t>(rng.uniform(lo, hi)));
  };
  scene.table_a = colour(150, 230);
  scene.table_b = colour(60, 140);
  scene.floor_rgb = colour(30, 80);
  scene.sky_rgb = colour(90, 160);
  int n_objects = 3 + static_cast<int>(rng.next() % 3);
  for (int i = 0; i < n_objects; ++i) {
    double r = rng.uniform(0.02, 0.05);
    Eigen::Vector3d c(rng.uniform(-0.35, 0.35), rng.uniform(-0.1, 0.3), r);
    scene.objects.push_back({c, r, cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255)), 1 + i});
  }
  return scene;
}

Frame render(const Scene& scene, const std::vector<Marker>& markers, const Pose& T_world_cam,
             const Eigen::Matrix3d& K, int height, int width, int skip_seg) {
  Frame frame{cv::Mat(height, width, CV_8UC3), cv::Mat(height, width, CV_32F), cv::Mat(height, width, CV_32S)};
  const Eigen::Matrix3d R_world_cam = T_world_cam.topLeftCorner<3, 3>();
  const Eigen::Vector3d o_world = T_world_cam.topRightCorner<3, 1>();
  const Eigen::Matrix3d K_inv = K.inverse();

  // Background: table and floor by ray-plane intersection per pixel.
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      Eigen::Vector3d d_cam = K_inv * Eigen::Vector3d(u + 0.5, v + 0.5, 1.0);  // z = 1
      Eigen::Vector3d d_world = R_world_cam * d_cam;
      cv::Vec3b colour = scene.sky_rgb;
      float depth = 0.0f;
      int seg = -1;
      if (d_world.z() < -1e-9) {
        double s_table = -o_world.z() / d_world.z();
        Eigen::Vector3d p = o_world + s_table * d_world;
        if (s_table > 0 && std::abs(p.x()) <= scene.half_x && std::abs(p.y()) <= scene.half_y) {
          long cell = static_cast<long>(std::floor(p.x() / scene.check)) + static_cast<long>(std::floor(p.y() / scene.check));
          colour = (cell % 2 == 0) ? scene.table_a : scene.table_b;
          depth = static_cast<float>(s_table);
          seg = 0;
        } else {
          double s_floor = (scene.floor_z - o_world.z()) / d_world.z();
          if (s_floor > 0) {
            double shade = std::clamp(1.5 / s_floor, 0.4, 1.0);
            colour = cv::Vec3b(static_cast<uint8_t>(scene.floor_rgb[0] * shade),
                               static_cast<uint8_t>(scene.floor_rgb[1] * shade),
                               static_cast<uint8_t>(scene.floor_rgb[2] * shade));
            depth = static_cast<float>(s_floor);
          }
        }
      } else {
        // Above the horizon: a vertical gradient.
        double g = 0.6 + 0.4 * static_cast<double>(v) / height;
        colour = cv::Vec3b(static_cast<uint8_t>(scene.sky_rgb[0] * g), static_cast<uint8_t>(scene.sky_rgb[1] * g),
                           static_cast<uint8_t>(scene.sky_rgb[2] * g));
      }
      frame.rgb.at<cv::Vec3b>(v, u) = colour;
      frame.depth.at<float>(v, u) = depth;
      frame.seg.at<int32_t>(v, u) = seg;
    }
  }

  // Spheres and markers, far to near (painter's order).
  struct Item {
    Eigen::Vector3d c_cam;
    double radius;
    cv::Scalar rgb;
    int seg_id;
    const Marker* marker;
  };
  const Pose T_cam_world = geo::inverse_rigid(T_world_cam);
  std::vector<Item> items;
  for (const Sphere& s : scene.objects)
    items.push_back({(T_cam_world * s.c_world.homogeneous()).head<3>(), s.radius, s.rgb, s.seg_id, nullptr});
  for (const Marker& m : markers) {
    if (m.seg_id == skip_seg) continue;
    cv::Scalar rgb = m.human ? cv::Scalar(225, 180 - 80 * m.grip, 150) : cv::Scalar(40 + 200 * m.grip, 220 - 180 * m.grip, 60);
    items.push_back({(T_cam_world * m.T_world_ee.col(3)).head<3>(), m.human ? 0.035 : 0.025, rgb, m.seg_id, &m});
  }
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.c_cam.z() > b.c_cam.z(); });
  auto project = [&](const Eigen::Vector3d& p_cam) {
    Eigen::Vector3d uv = K * p_cam;
    return cv::Point2d(uv.x() / uv.z(), uv.y() / uv.z());
  };
  constexpr int kShift = 4;  // sub-pixel drawing
  auto fixed = [](const cv::Point2d& p) { return cv::Point(cvRound(p.x * (1 << kShift)), cvRound(p.y * (1 << kShift))); };
  for (const Item& item : items) {
    double z = item.c_cam.z();
    if (z < 0.05) continue;
    cv::Point2d centre = project(item.c_cam);
    double radius_px = K(0, 0) * item.radius / z;
    if (radius_px > 4 * (width + height)) continue;
    int r_fixed = std::max(1, cvRound(radius_px * (1 << kShift)));
    cv::circle(frame.rgb, fixed(centre), r_fixed, item.rgb, cv::FILLED, cv::LINE_AA, kShift);
    cv::circle(frame.depth, fixed(centre), r_fixed, cv::Scalar(z - item.radius), cv::FILLED, cv::LINE_8, kShift);
    cv::circle(frame.seg, fixed(centre), r_fixed, cv::Scalar(item.seg_id), cv::FILLED, cv::LINE_8, kShift);
    if (item.marker) {
      // Approach axis (end-effector z) as a short dark line.
      Eigen::Vector3d tip_world = (item.marker->T_world_ee * Eigen::Vector4d(0, 0, 0.07, 1)).head<3>();
      Eigen::Vector3d tip_cam = (T_cam_world * tip_world.homogeneous()).head<3>();
      if (tip_cam.z() > 0.05)
        cv::line(frame.rgb, fixed(centre), fixed(project(tip_cam)), cv::Scalar(20, 20, 20), 1, cv::LINE_AA, kShift);
    }
  }
  return frame;
}

}  // namespace egowam::data::synthetic
