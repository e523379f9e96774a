#include "egowam/io/import/aria_mps.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

#include "egowam/core/attributes.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/geometry/quaternion.h"
#include "egowam/io/import/csv.h"

namespace egowam::io::import {
namespace {

constexpr const char* kTimeColumn = "tracking_timestamp_us";

// Reads the timestamp of the current row (us -> ns) and checks it increases.
int64_t read_time_ns(const CsvReader& csv, int col, int64_t prev_ns, int64_t prev_line) {
  const int64_t t_us = csv.integer(col);
  const int64_t t_ns = t_us * 1000;
  if (prev_line > 0 && t_ns <= prev_ns)
    fail(csv.where(col), ": timestamp ", t_us, " us is not after ", prev_ns / 1000, " us of line ", prev_line,
         " (timestamps must increase)");
  return t_ns;
}

Eigen::Vector3d read_vec3(const CsvReader& csv, const std::array<int, 3>& cols) {
  return Eigen::Vector3d(csv.number(cols[0]), csv.number(cols[1]), csv.number(cols[2]));
}

std::array<int, 3> vec3_columns(const CsvReader& csv, const std::string& prefix_x, const std::string& prefix_y,
                                const std::string& prefix_z, const std::string& name) {
  return {csv.column(prefix_x + name), csv.column(prefix_y + name), csv.column(prefix_z + name)};
}
std::array<int, 3> txyz_columns(const CsvReader& csv, const std::string& name) {
  return vec3_columns(csv, "tx_", "ty_", "tz_", name);
}
std::array<int, 3> nxyz_columns(const CsvReader& csv, const std::string& name) {
  return vec3_columns(csv, "nx_", "ny_", "nz_", name);
}
bool has_nxyz(const CsvReader& csv, const std::string& name) {
  return csv.has_column("nx_" + name) && csv.has_column("ny_" + name) && csv.has_column("nz_" + name);
}

// Quaternion from four columns in x, y, z, w order, validated as unit.
Eigen::Quaterniond read_quat_xyzw(const CsvReader& csv, const std::array<int, 4>& cols) {
  const Eigen::Vector4d xyzw(csv.number(cols[0]), csv.number(cols[1]), csv.number(cols[2]), csv.number(cols[3]));
  const std::string context = csv.where() + ", columns '" + csv.header()[cols[0]] + "'..'" + csv.header()[cols[3]] +
                              "' (quaternion xyzw)";
  return geo::quat_from_xyzw(xyzw, context);
}

}  // namespace

PoseTrack read_mps_trajectory(const std::string& path, const std::string& suffix) {
  CsvReader csv(path);
  const std::string s = "_" + suffix + "_device";
  const int c_t = csv.column(kTimeColumn);
  const std::array<int, 3> c_p = {csv.column("tx" + s), csv.column("ty" + s), csv.column("tz" + s)};
  const std::array<int, 4> c_q = {csv.column("qx" + s), csv.column("qy" + s), csv.column("qz" + s),
                                  csv.column("qw" + s)};
  PoseTrack track;
  track.source = path;
  int64_t prev_ns = 0, prev_line = 0;
  while (csv.next()) {
    const int64_t t_ns = read_time_ns(csv, c_t, prev_ns, prev_line);
    const Eigen::Vector3d p = read_vec3(csv, c_p);
    const Eigen::Quaterniond q = read_quat_xyzw(csv, c_q);
    track.t_ns.push_back(t_ns);
    track.poses.emplace_back(q, p);
    prev_ns = t_ns;
    prev_line = csv.line();
  }
  if (track.empty()) fail(path, ": no trajectory rows after the header");
  return track;
}

namespace {

// Columns of one hand in either hand-tracking file.
struct HandColumns {
  int confidence = -1;
  std::array<int, 3> wrist{}, palm{}, normal{};
  bool has_normal = false;
  std::vector<std::array<int, 3>> landmarks;  // hand_tracking_results
  bool has_wrist_pose = false;
  std::array<int, 3> wrist_t{};
  std::array<int, 4> wrist_q{};
};

HandObservation read_hand(const CsvReader& csv, const HandColumns& c, bool from_landmarks) {
  HandObservation h;
  h.line = csv.line();
  h.confidence = csv.number(c.confidence);
  if (!h.valid()) return h;  // missing hand: the other fields may hold anything
  if (from_landmarks) {
    h.landmarks_device.reserve(c.landmarks.size());
    for (const auto& cols : c.landmarks) h.landmarks_device.push_back(read_vec3(csv, cols));
    h.wrist_device = h.landmarks_device[kLandmarkWrist];
    h.palm_device = h.landmarks_device[kLandmarkPalmCentre];
  } else {
    h.wrist_device = read_vec3(csv, c.wrist);
    h.palm_device = read_vec3(csv, c.palm);
  }
  if (c.has_normal) h.palm_normal_device = read_vec3(csv, c.normal);
  if (c.has_wrist_pose) h.T_device_wrist = geo::SE3(read_quat_xyzw(csv, c.wrist_q), read_vec3(csv, c.wrist_t));
  return h;
}

HandTracking read_hands(const std::string& path, bool landmarks_file) {
  CsvReader csv(path);
  const int c_t = csv.column(kTimeColumn);
  HandColumns cols[2];
  const char* sides[2] = {"left", "right"};
  for (int k = 0; k < 2; ++k) {
    const std::string side = sides[k];
    HandColumns& c = cols[k];
    c.confidence = csv.column(side + "_tracking_confidence");
    if (landmarks_file) {
      for (int i = 0; i < kNumHandLandmarks; ++i)
        c.landmarks.push_back(txyz_columns(csv, side + "_landmark_" + std::to_string(i) + "_device"));
      const std::string w = "_" + side + "_device_wrist";
      c.has_wrist_pose = csv.has_column("tx" + w);
      if (c.has_wrist_pose) {
        c.wrist_t = {csv.column("tx" + w), csv.column("ty" + w), csv.column("tz" + w)};
        c.wrist_q = {csv.column("qx" + w), csv.column("qy" + w), csv.column("qz" + w), csv.column("qw" + w)};
      }
      c.has_normal = has_nxyz(csv, side + "_palm_device");
    } else {
      c.wrist = txyz_columns(csv, side + "_wrist_device");
      c.palm = txyz_columns(csv, side + "_palm_device");
      c.has_normal = true;
    }
    if (c.has_normal) c.normal = nxyz_columns(csv, side + "_palm_device");
  }
  HandTracking out;
  out.source = path;
  out.has_landmarks = landmarks_file;
  out.has_normals = cols[0].has_normal && cols[1].has_normal;
  out.has_wrist_pose = cols[0].has_wrist_pose && cols[1].has_wrist_pose;
  int64_t prev_ns = 0, prev_line = 0;
  while (csv.next()) {
    const int64_t t_ns = read_time_ns(csv, c_t, prev_ns, prev_line);
    out.t_ns.push_back(t_ns);
    out.left.push_back(read_hand(csv, cols[0], landmarks_file));
    out.right.push_back(read_hand(csv, cols[1], landmarks_file));
    prev_ns = t_ns;
    prev_line = csv.line();
  }
  if (out.t_ns.empty()) fail(path, ": no hand-tracking rows after the header");
  return out;
}

}  // namespace

HandTracking read_wrist_and_palm_poses(const std::string& path) { return read_hands(path, false); }
HandTracking read_hand_tracking_results(const std::string& path) { return read_hands(path, true); }

std::string find_mps_file(const std::string& dir, const std::vector<std::string>& candidates,
                          const std::vector<std::string>& subdirs) {
  for (const auto& name : candidates) {
    if (fs::exists(fs::join(dir, name))) return fs::join(dir, name);
    for (const auto& sub : subdirs)
      if (fs::exists(fs::join(fs::join(dir, sub), name))) return fs::join(fs::join(dir, sub), name);
  }
  return "";
}

HandTracking read_mps_hands(const std::string& mps_dir) {
  const std::string results = find_mps_file(mps_dir, {"hand_tracking_results.csv"}, {"hand_tracking"});
  if (!results.empty()) return read_hand_tracking_results(results);
  const std::string wrist = find_mps_file(mps_dir, {"wrist_and_palm_poses.csv"}, {"hand_tracking"});
  if (!wrist.empty()) return read_wrist_and_palm_poses(wrist);
  fail(mps_dir, ": no hand_tracking_results.csv or wrist_and_palm_poses.csv (looked in the folder and hand_tracking/)");
}

const CameraCalibration& CalibrationSeries::nearest(int64_t t_ns) const {
  check(!entries.empty(), source, ": no calibration entries");
  size_t best = 0;
  for (size_t i = 1; i < entries.size(); ++i)
    if (std::llabs(entries[i].t_ns - t_ns) < std::llabs(entries[best].t_ns - t_ns)) best = i;
  return entries[best];
}

namespace {

using nlohmann::json;

EGOWAM_NO_DANGLING const json& require_key(const json& obj, const std::string& key, const std::string& where) {
  if (!obj.is_object() || !obj.contains(key)) fail(where, ": missing key '", key, "'");
  return obj.at(key);
}

double require_number(const json& v, const std::string& where) {
  if (!v.is_number()) fail(where, ": '", v.dump(), "' is not a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(where, ": ", d, " is not finite");
  return d;
}

CameraCalibration parse_camera(const json& cam, const std::string& where) {
  CameraCalibration c;
  c.label = require_key(cam, "Label", where).get<std::string>();
  const json& proj = require_key(cam, "Projection", where);
  c.model = require_key(proj, "Name", where + ".Projection").get<std::string>();
  const json& params = require_key(proj, "Params", where + ".Projection");
  if (!params.is_array()) fail(where, ".Projection.Params: expected an array, got '", params.dump(), "'");
  for (size_t i = 0; i < params.size(); ++i)
    c.params.push_back(require_number(params[i], where + ".Projection.Params[" + std::to_string(i) + "]"));
  const std::string wt = where + ".T_Device_Camera";
  const json& T = require_key(cam, "T_Device_Camera", where);
  const json& tr = require_key(T, "Translation", wt);
  if (!tr.is_array() || tr.size() != 3) fail(wt, ".Translation: expected [x, y, z], got '", tr.dump(), "'");
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) t[i] = require_number(tr[i], wt + ".Translation[" + std::to_string(i) + "]");
  // UnitQuaternion is [w, [x, y, z]] (scalar first).
  const json& uq = require_key(T, "UnitQuaternion", wt);
  if (!uq.is_array() || uq.size() != 2 || !uq[1].is_array() || uq[1].size() != 3)
    fail(wt, ".UnitQuaternion: expected [w, [x, y, z]], got '", uq.dump(), "'");
  Eigen::Vector4d wxyz(require_number(uq[0], wt + ".UnitQuaternion[0]"),
                       require_number(uq[1][0], wt + ".UnitQuaternion[1][0]"),
                       require_number(uq[1][1], wt + ".UnitQuaternion[1][1]"),
                       require_number(uq[1][2], wt + ".UnitQuaternion[1][2]"));
  c.T_device_camera = geo::SE3(geo::quat_from_wxyz(wxyz, wt + ".UnitQuaternion (wxyz)"), t);
  return c;
}

}  // namespace

CalibrationSeries read_online_calibration(const std::string& path, const std::string& label) {
  if (!fs::exists(path)) fail(path, ": no such file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, ": cannot open for reading");
  CalibrationSeries series;
  series.source = path;
  std::string line;
  int64_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path + ": line " + std::to_string(line_no);
    json obj;
    try {
      obj = json::parse(line);
    } catch (const json::exception& e) {
      fail(where, ": not valid JSON (", e.what(), ")");
    }
    const json& t = require_key(obj, kTimeColumn, where);
    if (!t.is_number()) fail(where, ", key '", kTimeColumn, "': '", t.dump(), "' is not a number");
    const int64_t t_ns = static_cast<int64_t>(std::llround(t.get<double>() * 1000.0));
    const json& cams = require_key(obj, "CameraCalibrations", where);
    if (!cams.is_array()) fail(where, ", key 'CameraCalibrations': expected an array");
    for (size_t i = 0; i < cams.size(); ++i) {
      const std::string wc = where + ", CameraCalibrations[" + std::to_string(i) + "]";
      if (!cams[i].is_object() || !cams[i].contains("Label") || cams[i]["Label"] != label) continue;
      CameraCalibration c = parse_camera(cams[i], wc);
      c.t_ns = t_ns;
      c.line = line_no;
      if (!series.entries.empty() && t_ns <= series.entries.back().t_ns)
        fail(where, ", key '", kTimeColumn, "': timestamp ", t_ns / 1000, " us is not after line ",
             series.entries.back().line, "'s (timestamps must increase)");
      series.entries.push_back(std::move(c));
    }
  }
  if (series.entries.empty()) fail(path, ": no calibration of camera '", label, "' on any line");
  return series;
}

}  // namespace egowam::io::import
