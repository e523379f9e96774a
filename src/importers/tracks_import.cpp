#include "egowam/importers/tracks_import.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/geometry/se3.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/temporaries.h"
#include "egowam/io/npy.h"
#include "egowam/io/import/point_tracks.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes
using namespace io::import;  // the formats it reads

namespace stdfs = std::filesystem;

TracksImportOptions TracksImportOptions::from_config(const Config& config) {
  TracksImportOptions o;
  const Config c = config.sub("import.tracks");
  o.align = c.get<std::string>("align", o.align);
  o.offset = c.get<int64_t>("offset", o.offset);
  o.stride = c.get<int64_t>("stride", o.stride);
  o.time_tolerance_s = c.get<double>("time_tolerance_s", o.time_tolerance_s);
  o.world = c.get<std::string>("world", o.world);
  o.max_position_error_m = c.get<double>("max_position_error_m", o.max_position_error_m);
  o.max_rotation_error_deg = c.get<double>("max_rotation_error_deg", o.max_rotation_error_deg);
  return o;
}

std::string TracksImportSummary::to_string() const {
  std::ostringstream s;
  s << "tracks: " << points << " points over " << tracker_frames << " tracker frames; episode frames "
    << episode_frames_covered << "/" << episode_frames << " covered, visible " << 100.0 * visible_fraction << "%\n"
    << "camera check: max " << max_position_error_m * 1000.0 << " mm, " << max_rotation_error_deg << " deg\n";
  return s.str();
}

namespace {

// Tracker output in the tracker's own world frame (readers of io/import/point_tracks.h).
struct TrackerOutput {
  std::string file;        // for messages (the file holding the cameras)
  std::string camera_key;  // "extrinsics" / "c2w"
  int64_t T = 0, N = 0;
  PointTracks tracks;      // xyz [T, N, 3] tracker world, visible [T, N], T_world_cam [T]
  std::vector<geo::SE3> T_trk_cam;  // [T]
  std::vector<int64_t> query_t;     // [N] tracker frame, or empty
};

TrackerOutput finish(PointTracks tracks, std::string file, std::string key) {
  TrackerOutput out;
  out.file = std::move(file);
  out.camera_key = std::move(key);
  out.T = tracks.num_frames;
  out.N = tracks.num_points;
  for (int64_t t = 0; t < out.T; ++t)
    out.T_trk_cam.push_back(
        geo::SE3::from_matrix(tracks.T_world_cam[t], out.file + ": key '" + out.camera_key + "' frame " + std::to_string(t),
                              1e-3));
  out.tracks = std::move(tracks);
  return out;
}

TrackerOutput read_spatracker2(const std::vector<std::string>& files) {
  if (files.size() != 1) fail_usage("import-tracks: spatracker2 takes one .npz file, got ", files.size());
  const std::string& f = files[0];
  TrackerOutput out = finish(load_spatracker_npz(f), f, "extrinsics");
  // Optional queries [N, 3], rows [t, x, y].
  const auto arrays = read_npz(f);
  auto q = arrays.find("queries");
  if (q != arrays.end()) {
    if (q->second.shape.size() != 2 || q->second.shape[0] != out.N || q->second.shape[1] != 3)
      fail(f, ": key 'queries' must be [", out.N, ", 3] rows [t, x, y]");
    const auto qv = q->second.to_double();
    for (int64_t n = 0; n < out.N; ++n) out.query_t.push_back(static_cast<int64_t>(std::llround(qv[n * 3])));
  }
  return out;
}

TrackerOutput read_track4world(const std::vector<std::string>& files, const Episode& ep) {
  std::string points, c2w;
  for (const auto& f : files) {
    if (fs::is_directory(f)) {
      points = fs::join(f, "trajectory_all_pointmap.npy");
      c2w = fs::join(f, "c2w.npy");
    } else if (stdfs::path(f).filename() == "c2w.npy") {
      c2w = f;
    } else if (stdfs::path(f).filename() == "trajectory_all_pointmap.npy") {
      points = f;
    }
  }
  if (points.empty()) fail_usage("import-tracks: track4world needs trajectory_all_pointmap.npy (or its folder)");
  if (c2w.empty()) fail_usage("import-tracks: track4world needs c2w.npy (or its folder)");
  const CameraStream& cam = ep.cameras.at("ego");
  return finish(load_track4world(points, c2w, cam.K, cam.width, cam.height), c2w, "c2w");
}

// Episode frame of each tracker frame.
std::vector<int64_t> align_frames(const TracksImportOptions& o, const TrackerOutput& trk, const Episode& ep) {
  std::vector<int64_t> e(trk.T);
  const int64_t T_ep = ep.length();
  if (o.align == "index") {
    if (o.stride < 1) fail("import.tracks.stride = ", o.stride, ", expected >= 1");
    for (int64_t i = 0; i < trk.T; ++i) {
      e[i] = o.offset + i * o.stride;
      if (e[i] < 0 || e[i] >= T_ep)
        fail(trk.file, ": tracker frame ", i, " maps to episode frame ", e[i], " (offset ", o.offset, ", stride ",
             o.stride, ") but ", o.episode, " has ", T_ep, " frames");
    }
    return e;
  }
  if (o.align != "timestamps") fail("import.tracks.align = '", o.align, "', expected 'index' or 'timestamps'");
  if (o.timestamps.empty()) fail_usage("import-tracks: --align timestamps needs --timestamps FILE");
  std::ifstream in(o.timestamps);
  if (!in) fail(o.timestamps, ": cannot open");
  std::string line;
  int64_t line_no = 0, i = 0;
  const int64_t tol_ns = static_cast<int64_t>(std::llround(o.time_tolerance_s * 1e9));
  while (std::getline(in, line)) {
    ++line_no;
    const size_t b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') continue;
    char* end = nullptr;
    const long long t = std::strtoll(line.c_str() + b, &end, 10);
    if (end == line.c_str() + b) fail(o.timestamps, ": line ", line_no, ": '", line, "' is not a time in ns");
    if (i >= trk.T) fail(o.timestamps, ": line ", line_no, ": more timestamps than the ", trk.T, " tracker frames");
    auto it = std::lower_bound(ep.t_ns.begin(), ep.t_ns.end(), static_cast<int64_t>(t));
    int64_t best = -1;
    for (auto cand : {it, it == ep.t_ns.begin() ? it : it - 1})
      if (cand != ep.t_ns.end() && (best < 0 || std::llabs(*cand - t) < std::llabs(ep.t_ns[best] - t)))
        best = cand - ep.t_ns.begin();
    if (best < 0 || std::llabs(ep.t_ns[best] - t) > tol_ns)
      fail(o.timestamps, ": line ", line_no, ": tracker frame ", i, " at ", t, " ns has no episode frame within ",
           o.time_tolerance_s, " s");
    if (i > 0 && best <= e[i - 1])
      fail(o.timestamps, ": line ", line_no, ": tracker frame ", i, " maps to episode frame ", best,
           ", not after frame ", e[i - 1], " (timestamps must increase)");
    e[i++] = best;
  }
  if (i != trk.T) fail(o.timestamps, ": ", i, " timestamps for ", trk.T, " tracker frames");
  return e;
}

}  // namespace

TracksImportSummary import_tracks(const TracksImportOptions& o) {
  if (o.episode.empty()) fail_usage("import-tracks: --episode is required");
  if (o.files.empty()) fail_usage("import-tracks: tracker output files are required");
  if (o.tracker != "spatracker2" && o.tracker != "track4world")
    fail_usage("import-tracks: --tracker '", o.tracker, "', expected spatracker2 or track4world");
  Episode ep = read_episode(o.episode);
  const TrackerOutput trk = o.tracker == "spatracker2" ? read_spatracker2(o.files) : read_track4world(o.files, ep);
  if (trk.T < 1 || trk.N < 1) fail(trk.file, ": no tracks (", trk.T, " frames, ", trk.N, " points)");

  const auto& cams = ep.cameras.at("ego").T_world_cam;
  const std::vector<int64_t> e = align_frames(o, trk, ep);

  // Tie the tracker's world to the episode's, then check every camera.
  geo::SE3 T_ep_trk;
  if (o.world == "first_frame")
    T_ep_trk = geo::SE3::from_matrix_unchecked(cams[e[0]]) * trk.T_trk_cam[0].inverse();
  else if (o.world != "identity")
    fail("import.tracks.world = '", o.world, "', expected 'first_frame' or 'identity'");
  TracksImportSummary s;
  s.tracker_frames = trk.T;
  s.points = trk.N;
  s.episode_frames = ep.length();
  for (int64_t i = 0; i < trk.T; ++i) {
    const geo::SE3 predicted = T_ep_trk * trk.T_trk_cam[i];
    const geo::SE3 actual = geo::SE3::from_matrix_unchecked(cams[e[i]]);
    const double dp = geo::translation_distance(predicted, actual);
    const double dr = geo::rotation_distance(predicted, actual) * 180.0 / M_PI;
    if (dp > o.max_position_error_m || dr > o.max_rotation_error_deg)
      fail(trk.file, ": key '", trk.camera_key, "' frame ", i, ": camera differs from ", o.episode, " frame ", e[i],
           " by ", dp * 1000.0, " mm and ", dr, " deg (tolerance ", o.max_position_error_m * 1000.0, " mm, ",
           o.max_rotation_error_deg, " deg)");
    s.max_position_error_m = std::max(s.max_position_error_m, dp);
    s.max_rotation_error_deg = std::max(s.max_rotation_error_deg, dr);
  }

  // Tracks at every episode frame, in the episode's world frame.
  const int64_t T_ep = ep.length(), N = trk.N;
  Tracks tracks;
  tracks.num_points = static_cast<int>(N);
  tracks.xyz_world.assign(T_ep * N * 3, 0.f);  // [T, N, 3]
  tracks.visible.assign(T_ep * N, 0);          // [T, N]
  auto point = [&](int64_t i, int64_t n) { return T_ep_trk * trk.tracks.point(i, n); };
  auto vis = [&](int64_t i, int64_t n) { return trk.tracks.usable(i, n); };
  int64_t visible_count = 0;
  for (int64_t i = 0; i < trk.T; ++i) {
    const int64_t next = i + 1 < trk.T ? e[i + 1] : e[i] + 1;
    for (int64_t f = e[i]; f < next && f < T_ep; ++f) {
      const double alpha = i + 1 < trk.T ? static_cast<double>(f - e[i]) / static_cast<double>(e[i + 1] - e[i]) : 0.0;
      for (int64_t n = 0; n < N; ++n) {
        const bool here = vis(i, n) && (alpha == 0.0 || vis(i + 1, n));
        if (!here) continue;
        Eigen::Vector3d p = point(i, n);
        if (alpha > 0) p = (1 - alpha) * p + alpha * point(i + 1, n);
        for (int k = 0; k < 3; ++k) tracks.xyz_world[(f * N + n) * 3 + k] = static_cast<float>(p[k]);
        tracks.visible[f * N + n] = 1;
        ++visible_count;
      }
      ++s.episode_frames_covered;
    }
  }
  s.visible_fraction = static_cast<double>(visible_count) / static_cast<double>(T_ep * N);
  tracks.query_t.assign(N, 0);
  for (int64_t n = 0; n < N; ++n) {
    if (!trk.query_t.empty()) {
      const int64_t qi = std::clamp<int64_t>(trk.query_t[n], 0, trk.T - 1);
      tracks.query_t[n] = static_cast<int32_t>(e[qi]);
      continue;
    }
    for (int64_t f = 0; f < T_ep; ++f)
      if (tracks.visible[f * N + n]) {
        tracks.query_t[n] = static_cast<int32_t>(f);
        break;
      }
  }
  ep.tracks = std::move(tracks);
  remove_stale_siblings(o.episode);  // what a killed import-tracks left (io/temporaries.h)
  write_episode(o.episode, ep);
  return s;
}

}  // namespace egowam::importers
