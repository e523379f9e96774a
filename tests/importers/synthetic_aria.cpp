#include "importers/synthetic_aria.h"

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "egowam/geometry/quaternion.h"
#include "egowam/geometry/rotation.h"

namespace egowam::importers::testing {
namespace stdfs = std::filesystem;

geo::SE3 SyntheticAria::T_world_device(double t) const {
  const Eigen::Vector3d p(0.2 * std::sin(0.9 * t), 0.05 * t, 1.5 + 0.03 * std::cos(1.3 * t));
  const Eigen::Vector3d rv(0.3 * std::sin(0.7 * t), 0.4 * t - 0.5, 0.2 * std::cos(0.8 * t));
  return geo::SE3(geo::rotation_from_axis_angle(rv), p);
}

geo::SE3 SyntheticAria::T_device_camera() const {
  // Large rotation and offset: composing in the wrong order moves the camera by decimetres.
  return geo::SE3(geo::rotation_from_axis_angle(Eigen::Vector3d(0.4, -1.1, 0.7)), Eigen::Vector3d(0.06, -0.03, 0.12));
}

geo::SE3 SyntheticAria::T_world_hand(const std::string& side, double t) const {
  const double s = side == "left" ? 1.0 : -1.0;
  const Eigen::Vector3d p0(0.4, 0.2 * s, 1.1), v(0.05, -0.08 * s, 0.06);  // 0.11 m/s
  const Eigen::Matrix3d R0 = geo::rotation_from_axis_angle(Eigen::Vector3d(0.3 * s, 1.2, -0.4));
  const Eigen::Vector3d w(0.2 * s, -0.3, 0.35);  // rad/s, body frame
  return geo::SE3(R0 * geo::rotation_from_axis_angle(w * t), p0 + v * t);
}

geo::SE3 SyntheticAria::T_world_grasp(const std::string& side, double t) const {
  const geo::SE3 palm = T_world_hand(side, t);
  const Eigen::Vector3d x = palm.R.col(0), y = palm.R.col(1), z = palm.R.col(2);
  const Eigen::Vector3d n = (z + 0.2 * x).normalized();  // the normal written to the file
  Eigen::Matrix3d R;
  // Right: thumb (+y) -> fingertips (-y); left: the reverse. Already orthogonal to n.
  const Eigen::Vector3d closing = side == "left" ? y : Eigen::Vector3d(-y);
  R.col(0) = n;
  R.col(1) = closing;
  R.col(2) = n.cross(closing);
  return geo::SE3(R, palm.t + 0.042 * n);
}

double SyntheticAria::tip_distance(const std::string& side, double t) const {
  return 0.05 + 0.035 * std::sin(1.5 * t + (side == "left" ? 0.0 : 1.0));
}

std::vector<double> SyntheticAria::fisheye_params() const {
  const double f = 0.6 * image_w;
  return {f, (image_w - 1) / 2.0 + 0.7, (image_h - 1) / 2.0 - 0.4, 0.35, -0.12, 0.03, -0.004, 0.0005, 0.0,
          1e-3, -6e-4, 8e-4, -2e-4, -5e-4, 1e-4};
}

std::vector<int64_t> SyntheticAria::frame_times_ns() const {
  std::vector<int64_t> out;
  const int64_t start = t0_us * 1000 + static_cast<int64_t>(std::llround(frames_start_s * 1e9)) + frame_offset_ns;
  const int64_t end = t0_us * 1000 + static_cast<int64_t>(std::llround(frames_end_s * 1e9));
  const double dt = 1e9 / fps;
  for (int k = 0;; ++k) {
    const int64_t t = start + static_cast<int64_t>(std::llround(k * dt));
    if (t > end) break;
    out.push_back(t);
  }
  return out;
}

namespace {

bool in_gap(const std::vector<std::pair<double, double>>& gaps, double t) {
  for (const auto& g : gaps)
    if (t >= g.first && t < g.second) return true;
  return false;
}

void write_vec(std::ostream& out, const Eigen::Vector3d& v) { out << "," << v.x() << "," << v.y() << "," << v.z(); }

}  // namespace

void SyntheticAria::write(const std::string& dir) const {
  const std::string mps = dir + "/mps";
  stdfs::create_directories(mps + "/slam");
  stdfs::create_directories(mps + "/hand_tracking");
  stdfs::create_directories(dir + "/frames");

  // closed_loop_trajectory.csv: the documented columns in order.
  {
    std::ofstream out(mps + "/slam/closed_loop_trajectory.csv");
    out << std::setprecision(17);
    out << "graph_uid,tracking_timestamp_us,utc_timestamp_ns,tx_world_device,ty_world_device,tz_world_device,"
           "qx_world_device,qy_world_device,qz_world_device,qw_world_device,device_linear_velocity_x_device,"
           "device_linear_velocity_y_device,device_linear_velocity_z_device,angular_velocity_x_device,"
           "angular_velocity_y_device,angular_velocity_z_device,gravity_x_world,gravity_y_world,gravity_z_world,"
           "quality_score\n";
    const int n = static_cast<int>(std::lround(duration_s * traj_hz)) + 1;
    for (int i = 0; i < n; ++i) {
      const int64_t t_us = t0_us + static_cast<int64_t>(std::llround(i * 1e6 / traj_hz));
      const geo::SE3 T = T_world_device(static_cast<double>(t_us - t0_us) * 1e-6);
      const Eigen::Vector4d q = geo::quat_to_xyzw(T.quat());
      out << "graph-0," << t_us << ",-1," << T.t.x() << "," << T.t.y() << "," << T.t.z() << "," << q[0] << ","
          << q[1] << "," << q[2] << "," << q[3] << ",0,0,0,0,0,0,0,0,-9.81,1.0\n";
    }
  }

  // online_calibration.jsonl: two lines with the same camera-rgb calibration.
  {
    std::ofstream out(mps + "/slam/online_calibration.jsonl");
    out << std::setprecision(17);
    const geo::SE3 T = T_device_camera();
    const Eigen::Vector4d q = geo::quat_to_wxyz(T.quat());
    const auto params = fisheye_params();
    for (int line = 0; line < 2; ++line) {
      out << "{\"tracking_timestamp_us\": " << t0_us + line * 2'000'000
          << ", \"CameraCalibrations\": [{\"Label\": \"camera-slam-left\", \"Projection\": {\"Name\": "
             "\"FisheyeRadTanThinPrism\", \"Params\": [1,2,3,0,0,0,0,0,0,0,0,0,0,0,0]}, \"T_Device_Camera\": "
             "{\"Translation\": [0,0,0], \"UnitQuaternion\": [1, [0,0,0]]}}, {\"Label\": \"camera-rgb\", "
             "\"Projection\": {\"Name\": \"FisheyeRadTanThinPrism\", \"Params\": [";
      for (size_t i = 0; i < params.size(); ++i) out << (i ? ", " : "") << params[i];
      out << "]}, \"T_Device_Camera\": {\"Translation\": [" << T.t.x() << ", " << T.t.y() << ", " << T.t.z()
          << "], \"UnitQuaternion\": [" << q[0] << ", [" << q[1] << ", " << q[2] << ", " << q[3]
          << "]]}}], \"ImuCalibrations\": []}\n";
    }
  }

  // Hand tracking: rows at hand_row_hz; new values every hand_update_every rows.
  {
    const std::string file = landmarks ? "hand_tracking_results.csv" : "wrist_and_palm_poses.csv";
    std::ofstream out(mps + "/hand_tracking/" + file);
    out << std::setprecision(17);
    const char* sides[2] = {"left", "right"};
    out << "tracking_timestamp_us";
    for (const char* side : sides) {
      out << "," << side << "_tracking_confidence";
      if (landmarks) {
        for (int i = 0; i < 21; ++i)
          for (const char* a : {"tx", "ty", "tz"}) out << "," << a << "_" << side << "_landmark_" << i << "_device";
      } else {
        for (const char* pt : {"wrist", "palm"})
          for (const char* a : {"tx", "ty", "tz"}) out << "," << a << "_" << side << "_" << pt << "_device";
      }
    }
    if (landmarks)
      for (const char* side : sides)
        for (const char* a : {"tx", "ty", "tz", "qx", "qy", "qz", "qw"}) out << "," << a << "_" << side << "_device_wrist";
    for (const char* side : sides)
      for (const char* pt : {"palm", "wrist"})
        for (const char* a : {"nx", "ny", "nz"}) out << "," << a << "_" << side << "_" << pt << "_device";
    out << ",extra_column\n";

    const int n = static_cast<int>(duration_s * hand_row_hz);
    for (int i = 0; i < n; ++i) {
      const int64_t t_us = t0_us + static_cast<int64_t>(std::llround(i * 1e6 / hand_row_hz));
      // The value shown at row i was measured at the last update row (stale in between).
      const int src = i - i % hand_update_every;
      const int64_t ts_us = t0_us + static_cast<int64_t>(std::llround(src * 1e6 / hand_row_hz));
      const double ts = static_cast<double>(ts_us - t0_us) * 1e-6;
      const geo::SE3 T_device_world = T_world_device(ts).inverse();
      struct HandRow {
        bool ok;
        Eigen::Vector3d wrist, palm, normal, wrist_normal;
        std::vector<Eigen::Vector3d> lm;
        geo::SE3 T_device_wrist;
      } rows[2];
      for (int k = 0; k < 2; ++k) {
        const std::string side = sides[k];
        HandRow& r = rows[k];
        r.ok = !in_gap(k == 0 ? left_gaps : right_gaps, ts) && !in_gap(k == 0 ? left_gaps : right_gaps,
                                                                         static_cast<double>(t_us - t0_us) * 1e-6);
        const geo::SE3 T_dh = T_device_world * T_world_hand(side, ts);
        const Eigen::Vector3d x = T_dh.R.col(0), y = T_dh.R.col(1), z = T_dh.R.col(2);
        r.palm = T_dh.t;
        r.wrist = T_dh.t + 0.08 * x;  // x = wrist - palm
        // A normal tilted towards x: the importer must re-orthonormalise.
        r.normal = (z + 0.2 * x).normalized();
        r.wrist_normal = z;
        r.T_device_wrist = geo::SE3(T_dh.R, r.wrist);
        const double d = tip_distance(side, ts);
        r.lm.assign(21, Eigen::Vector3d::Zero());
        for (int j = 0; j < 21; ++j) r.lm[j] = r.palm - 0.01 * j * x + 0.002 * j * y;
        r.lm[0] = r.palm - 0.09 * x + 0.5 * d * y;  // thumb tip
        r.lm[1] = r.palm - 0.085 * x - 0.5 * d * y;  // index tip
        r.lm[2] = r.palm - 0.095 * x - 0.5 * d * y;  // middle tip: the tips' mean is d from the thumb
        r.lm[5] = r.wrist;
        r.lm[20] = r.palm;
      }
      out << t_us;
      for (int k = 0; k < 2; ++k) {
        const HandRow& r = rows[k];
        out << "," << (r.ok ? 0.9 : -1.0);
        if (landmarks) {
          for (int j = 0; j < 21; ++j) write_vec(out, r.ok ? r.lm[j] : Eigen::Vector3d::Zero());
        } else {
          write_vec(out, r.ok ? r.wrist : Eigen::Vector3d::Zero());
          write_vec(out, r.ok ? r.palm : Eigen::Vector3d::Zero());
        }
      }
      if (landmarks)
        for (int k = 0; k < 2; ++k) {
          const HandRow& r = rows[k];
          write_vec(out, r.T_device_wrist.t);
          const Eigen::Vector4d q = geo::quat_to_xyzw(r.T_device_wrist.quat());
          out << "," << q[0] << "," << q[1] << "," << q[2] << "," << q[3];
        }
      for (int k = 0; k < 2; ++k) {
        write_vec(out, rows[k].normal);
        write_vec(out, rows[k].wrist_normal);
      }
      out << ",7\n";
    }
  }

  // Frames: PNG images named by device time in ns.
  int k = 0;
  for (int64_t t : frame_times_ns()) {
    cv::Mat img(image_h, image_w, CV_8UC3);
    for (int v = 0; v < image_h; ++v)
      for (int u = 0; u < image_w; ++u)
        img.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uint8_t>(u * 4), static_cast<uint8_t>(v * 5),
                                            static_cast<uint8_t>((k * 7) % 256));
    cv::imwrite(dir + "/frames/" + std::to_string(t) + ".png", img);
    ++k;
  }
}

double position_error_m(const geo::SE3& a, const geo::SE3& b) { return (a.t - b.t).norm(); }
double rotation_error_deg(const geo::SE3& a, const geo::SE3& b) {
  return geo::rotation_distance(a, b) * 180.0 / M_PI;
}

std::vector<std::string> read_lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  return lines;
}

void write_lines(const std::string& path, const std::vector<std::string>& lines) {
  std::ofstream out(path);
  for (const auto& l : lines) out << l << "\n";
}

}  // namespace egowam::importers::testing
