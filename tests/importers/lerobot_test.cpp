// LeRobot datasets in and out (issue 20): egowam episodes exported as LeRobot v3.0 and v2.1
// import back to the same poses, grippers, masks, joints and metadata, and to the same images
// within video tolerance; the tables read the same in hyparquet; malformed datasets are one-line
// errors that leave no dataset behind.
#include "egowam/importers/lerobot.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/parquet.h"
#include "error_message.h"
#include "shell.h"

namespace egowam::importers {

using namespace io;          // the episode store and datasets the imports write
namespace {
namespace stdfs = std::filesystem;
using json = nlohmann::json;
using egowam::testing::error_of;
using egowam::testing::run_command;
using egowam::testing::source_path;

constexpr int kSize = 32;

Pose pose(double a, double b, double c, Eigen::Vector3d t) {
  Eigen::Matrix3d R = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(c, Eigen::Vector3d::UnitX())).toRotationMatrix();
  Pose p = Pose::Identity();
  p.topLeftCorner<3, 3>() = R;
  p.topRightCorner<3, 1>() = t;
  return p;
}

// A moving square on a gradient: smooth enough for a video codec, different in every frame.
std::vector<uint8_t> image(int t, int seed) {
  std::vector<uint8_t> rgb(kSize * kSize * 3);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      const bool square = std::abs(x - (4 + (t + seed) % 24)) < 4 && std::abs(y - 16) < 4;
      uint8_t* p = &rgb[static_cast<size_t>((y * kSize + x) * 3)];
      p[0] = square ? 230 : static_cast<uint8_t>(40 + 4 * x);
      p[1] = square ? 30 : static_cast<uint8_t>(60 + 3 * y);
      p[2] = static_cast<uint8_t>(100 + 20 * seed);
    }
  return rgb;
}

Episode make_episode(int seed, int T, bool robot) {
  Episode ep;
  ep.meta.embodiment = robot ? "robot" : "human";
  ep.meta.task = seed % 2 ? "put the cup on the saucer" : "pack the bag";
  ep.meta.scene = "lab-" + std::to_string(seed);
  ep.meta.fps = 30;
  ep.meta.success = seed % 3 != 0;
  ep.meta.seed = 100 + seed;
  ep.meta.source = "test";
  CameraStream ego;
  ego.height = ego.width = kSize;
  ego.K << 28, 0, 16, 0, 29, 15.5, 0, 0, 1;
  for (int t = 0; t < T; ++t) {
    ep.t_ns.push_back(std::llround(t * 1e9 / 30));
    const double s = 0.05 * t + seed;
    ego.T_world_cam.push_back(pose(0.3 * std::sin(s), 0.1, -0.2, {0.1 * s, 0.2, 1.4}));
    const auto im = image(t, seed);
    ego.rgb.insert(ego.rgb.end(), im.begin(), im.end());
    ep.T_world_ee_left.push_back(pose(0.5 + 0.1 * s, -0.4, 0.2 * s, {0.3, 0.1 * std::cos(s), 0.8}));
    ep.T_world_ee_right.push_back(pose(-0.2 * s, 0.3, 1.0, {0.5 + 0.02 * t, -0.2, 0.75}));
    ep.gripper.push_back(static_cast<float>(0.5 + 0.5 * std::sin(s)));
    ep.gripper.push_back(static_cast<float>(t) / static_cast<float>(T));
    ep.tracked.push_back(robot || t % 5 != 0);
    ep.tracked.push_back(1);
  }
  ep.cameras["ego"] = ego;
  if (robot) {
    CameraStream wrist = ego;
    wrist.T_world_cam.clear();
    wrist.K << 20, 0, 16, 0, 20, 16, 0, 0, 1;
    ep.cameras["wrist_left"] = wrist;
    ep.cameras["wrist_right"] = wrist;
    ep.num_joints = 4;
    for (int t = 0; t < T; ++t)
      for (int j = 0; j < 4; ++j) ep.joints_q.push_back(0.1 * j + 0.01 * t);
  }
  return ep;
}

std::string scratch(const std::string& name) {
  const auto dir = stdfs::temp_directory_path() / "lerobot_test" / name;
  stdfs::remove_all(dir);
  stdfs::create_directories(dir.parent_path());
  return dir.string();
}

std::string make_dataset(const std::string& name, bool robot, int episodes) {
  const std::string dir = scratch(name);
  DatasetWriterOptions o;
  o.source = "test";
  DatasetWriter writer(dir, o);
  for (int e = 0; e < episodes; ++e) writer.add(make_episode(e, 20 + 7 * e, robot));
  writer.finish();
  return dir;
}

double max_pose_error(const PoseList& a, const PoseList& b) {
  double err = 0;
  for (size_t i = 0; i < a.size(); ++i) err = std::max(err, (a[i] - b[i]).cwiseAbs().maxCoeff());
  return err;
}

class RoundTrip : public ::testing::TestWithParam<const char*> {};

// A robot dataset of `episodes` episodes made under scratch `source`, exported as LeRobot `version` to scratch `out`.
LerobotExportOptions exported(const std::string& source, int episodes, const std::string& out,
                              const std::string& version = "v3.0") {
  LerobotExportOptions eo;
  eo.dataset = make_dataset(source, true, episodes);
  eo.out = scratch(out);
  eo.version = version;
  export_lerobot(eo);
  return eo;
}

// Imports `root` through the map file `map` into a fresh scratch folder `out`; returns the options used.
LerobotImportOptions import_with_map(const std::string& root, const std::string& out, const std::string& map) {
  LerobotImportOptions o;
  o.root = root;
  o.out = scratch(out);
  o.map = map;
  import_lerobot(o);
  return o;
}

// Parameters: "v3.0" / "v2.1" (cameras as videos), with "+images" cameras as PNG bytes in the tables.
TEST_P(RoundTrip, ExportThenImportGivesBackTheEpisodes) {
  const std::string param = GetParam(), version = param.substr(0, 4);
  const bool images = param.size() > 4;
  for (const bool robot : {true, false}) {
    const std::string tag = param + (robot ? "_robot" : "_human");
    const std::string source = make_dataset("source_" + tag, robot, 3);
    LerobotExportOptions eo;
    eo.dataset = source;
    eo.out = scratch("lerobot_" + tag);
    eo.version = version;
    eo.episodes_per_file = 2;  // v3.0: episodes 0-1 share files; episode 1 starts mid-video
    if (images) eo.images = "parquet";
    const LerobotSummary exported = export_lerobot(eo);
    EXPECT_EQ(exported.episodes, 3);
    EXPECT_EQ(exported.videos, images ? 0 : (robot ? 3 : 1) * (version == "v3.0" ? 2 : 3));
    EXPECT_EQ(exported.frames, 20 + 27 + 34);

    const json info = json::parse(fs::read_text(fs::join(eo.out, "meta/info.json")));
    EXPECT_EQ(info["codebase_version"], version);
    EXPECT_EQ(info["total_frames"], 81);
    const json stats = json::parse(fs::read_text(fs::join(eo.out, "meta/stats.json")));
    for (const char* q : {"min", "max", "mean", "std", "q01", "q10", "q50", "q90", "q99"})
      EXPECT_EQ(stats["observation.state"][q].size(), 16u) << q;
    EXPECT_EQ(stats["action"]["count"][0], 81);
    EXPECT_EQ(info["features"]["observation.images.ego"]["dtype"], images ? "image" : "video");
    EXPECT_EQ(fs::exists(fs::join(eo.out, "videos")), !images);
    if (images) {
      EXPECT_TRUE(info["video_path"].is_null());
    } else if (version == "v3.0") {
      EXPECT_TRUE(fs::exists(fs::join(eo.out, "data/chunk-000/file-001.parquet")));
      EXPECT_TRUE(fs::exists(fs::join(eo.out, "videos/observation.images.ego/chunk-000/file-000.mp4")));
      EXPECT_TRUE(fs::exists(fs::join(eo.out, "meta/episodes/chunk-000/file-000.parquet")));
    } else {
      EXPECT_TRUE(fs::exists(fs::join(eo.out, "data/chunk-000/episode_000002.parquet")));
      EXPECT_TRUE(fs::exists(fs::join(eo.out, "videos/chunk-000/observation.images.ego/episode_000002.mp4")));
      EXPECT_TRUE(fs::exists(fs::join(eo.out, "meta/episodes.jsonl")));
    }

    LerobotImportOptions io_;
    io_.root = eo.out;
    io_.out = scratch("imported_" + tag);
    io_.embodiment = robot ? "robot" : "human";
    const LerobotSummary imported = import_lerobot(io_);
    EXPECT_EQ(imported.episodes, 3);
    EXPECT_EQ(imported.videos, exported.videos);  // the files, counted alike both ways
    const Dataset a = Dataset::open(source), b = Dataset::open(io_.out);
    ASSERT_EQ(b.episodes().size(), 3u);
    for (size_t e = 0; e < 3; ++e) {
      const Episode x = read_episode(a.episodes()[e].path), y = read_episode(b.episodes()[e].path);
      const std::string at = tag + " episode " + std::to_string(e);
      ASSERT_EQ(y.length(), x.length()) << at;
      EXPECT_EQ(y.meta.task, x.meta.task) << at;
      EXPECT_EQ(y.meta.scene, x.meta.scene) << at;
      EXPECT_EQ(y.meta.success, x.meta.success) << at;
      EXPECT_EQ(y.meta.seed, x.meta.seed) << at;
      EXPECT_EQ(y.meta.embodiment, x.meta.embodiment) << at;
      for (size_t t = 0; t < x.t_ns.size(); ++t) EXPECT_NEAR(double(y.t_ns[t]), double(x.t_ns[t]), 1e3) << at;
      // float32 storage: poses within a few micrometres.
      EXPECT_LT(max_pose_error(x.T_world_ee_left, y.T_world_ee_left), 1e-5) << at;
      EXPECT_LT(max_pose_error(x.T_world_ee_right, y.T_world_ee_right), 1e-5) << at;
      EXPECT_LT(max_pose_error(x.cameras.at("ego").T_world_cam, y.cameras.at("ego").T_world_cam), 1e-5) << at;
      for (size_t i = 0; i < x.gripper.size(); ++i) EXPECT_NEAR(y.gripper[i], x.gripper[i], 1e-6) << at;
      auto tracked = [](const Episode& ep) {  // empty means every arm tracked at every frame
        return ep.tracked.empty() ? std::vector<uint8_t>(2 * static_cast<size_t>(ep.length()), 1) : ep.tracked;
      };
      EXPECT_EQ(tracked(y), tracked(x)) << at;
      EXPECT_EQ(y.num_joints, x.num_joints) << at;
      for (size_t i = 0; i < x.joints_q.size(); ++i) EXPECT_NEAR(y.joints_q[i], x.joints_q[i], 1e-6) << at;
      EXPECT_EQ(y.cameras.size(), x.cameras.size()) << at;
      for (const auto& [name, cam] : x.cameras) {
        const CameraStream& got = y.cameras.at(name);
        EXPECT_EQ(got.K, cam.K) << at << " " << name;
        ASSERT_EQ(got.rgb.size(), cam.rgb.size()) << at << " " << name;
        if (images) {  // PNG is lossless
          EXPECT_TRUE(got.rgb == cam.rgb) << at << " " << name;
          continue;
        }
        // Video tolerance (H.264 at crf 18, yuv420p, 32x32 frames with hard-edged colour, so
        // chroma subsampling shows; measured 3.2-3.4): mean absolute error under 5 levels, and
        // each frame closer to its own original than to the next frame's.
        double sum = 0;
        for (size_t i = 0; i < cam.rgb.size(); ++i) sum += std::abs(double(got.rgb[i]) - double(cam.rgb[i]));
        EXPECT_LT(sum / static_cast<double>(cam.rgb.size()), 5.0) << at << " " << name;
        const size_t frame = static_cast<size_t>(kSize * kSize * 3);
        for (int64_t t = 0; t + 1 < x.length(); ++t) {
          double own = 0, next = 0;
          for (size_t i = 0; i < frame; ++i) {
            own += std::abs(double(got.rgb[t * frame + i]) - double(cam.rgb[t * frame + i]));
            next += std::abs(double(got.rgb[t * frame + i]) - double(cam.rgb[(t + 1) * frame + i]));
          }
          EXPECT_LT(own, next) << at << " " << name << " frame " << t;
        }
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Versions, RoundTrip, ::testing::Values("v3.0", "v2.1", "v3.0+images", "v2.1+images"),
                         [](const auto& info) {
                           const std::string p = info.param;
                           return std::string(p[1] == '3' ? "v3" : "v2_1") + (p.size() > 4 ? "_images" : "");
                         });

TEST(LerobotExport, TheDataTablesReadTheSameInHyparquet) {
  const LerobotExportOptions eo = exported("source_hyparquet", 1, "lerobot_hyparquet");
  const std::string path = fs::join(eo.out, "data/chunk-000/file-000.parquet");
  auto [rc, text] = run_command("node " + source_path("tests/io/parquet/js/read_parquet.mjs") + " " + path, false);
  ASSERT_EQ(rc, 0) << text;
  const json j = json::parse(text);
  const parquet::File f = parquet::File::open(path);
  std::vector<float> state;
  ASSERT_EQ(f.float_matrix("observation.state", state), 16);
  ASSERT_EQ(j["rows"], 20);
  for (size_t t = 0; t < 20; ++t) {
    EXPECT_EQ(j["columns"]["frame_index"][t].get<int64_t>(), static_cast<int64_t>(t));
    for (size_t k = 0; k < 16; ++k) EXPECT_EQ(j["columns"]["observation.state"][t][k].get<float>(), state[t * 16 + k]);
  }
  EXPECT_EQ(j["columns"]["observation.joints"][3].size(), 4u);
}

TEST(LerobotImport, MalformedDatasetsAreOneLineErrorsAndLeaveNoDataset) {
  const LerobotExportOptions eo = exported("source_broken", 2, "lerobot_broken", "v2.1");
  auto import_error = [&](const std::string& expect) {
    LerobotImportOptions o;
    o.root = eo.out;
    o.out = scratch("imported_broken");
    const std::string message = error_of([&] { import_lerobot(o); });
    EXPECT_NE(message.find(expect), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_FALSE(fs::exists(fs::join(o.out, "manifest.json"))) << message;
  };
  const std::string info_path = fs::join(eo.out, "meta/info.json");
  const std::string info = fs::read_text(info_path);
  fs::write_text_atomic(info_path, info.substr(0, info.size() / 2));
  import_error(info_path + ": not a JSON object");
  json j = json::parse(info);
  j["codebase_version"] = "v1.6";
  fs::write_text_atomic(info_path, j.dump());
  import_error("codebase_version = 'v1.6'");
  // Issue 46: chunks_size 0 was a SIGFPE; a string there a raw JSON type error naming nothing.
  j = json::parse(info);
  j["chunks_size"] = 0;
  fs::write_text_atomic(info_path, j.dump());
  import_error(info_path + ": chunks_size = 0 must be positive");
  j["chunks_size"] = "1000";
  fs::write_text_atomic(info_path, j.dump());
  import_error(info_path + ": key 'chunks_size' = \"1000\" has the wrong type");
  fs::write_text_atomic(info_path, info);
  // Issue 46 item 9: a length shorter than the rows, and an episode listed twice, were imported.
  const std::string episodes_path = fs::join(eo.out, "meta/episodes.jsonl");
  const std::string episodes = fs::read_text(episodes_path);
  const std::string first_line = episodes.substr(0, episodes.find('\n') + 1);
  json first = json::parse(first_line);
  const int64_t length = first["length"].get<int64_t>();
  json shorter = first;
  shorter["length"] = length - 3;
  fs::write_text_atomic(episodes_path, shorter.dump() + "\n" + episodes.substr(first_line.size()));
  import_error("the episode metadata says " + std::to_string(length - 3) + " frames, the data file holds " +
               std::to_string(length) + " rows of it");
  fs::write_text_atomic(episodes_path, episodes + first_line);
  import_error("episode " + std::to_string(first["episode_index"].get<int64_t>()) + " is listed twice");
  fs::write_text_atomic(episodes_path, episodes);
  const std::string video = fs::join(eo.out, "videos/chunk-000/observation.images.ego/episode_000001.mp4");
  stdfs::remove(video);
  import_error(video);
  // And through the command line: exit status 1, one line.
  fs::write_text_atomic(info_path, "{");
  auto [rc, text] = run_command(std::string(EGOWAM_BINARY) + " import-lerobot " + eo.out + " --out " + scratch("cli_out"));
  EXPECT_EQ(rc, 1) << text;
  EXPECT_NE(text.find(info_path), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(fs::join(scratch("cli_out"), "manifest.json")));
}

// Issue 46, item 2: `export-lerobot DS --out DS --overwrite` exited 0 after deleting its source,
// and `import-lerobot --overwrite` into a folder of other files deleted them. Both are refused now,
// the source and the files kept.
TEST(LerobotImport, NeitherVerbReplacesItsInputOrAFolderOfOtherFiles) {
  const LerobotExportOptions eo = exported("source_apart", 2, "lerobot_apart", "v2.1");
  LerobotExportOptions onto = eo;
  onto.out = eo.dataset;
  onto.overwrite = true;
  EXPECT_NE(error_of([&] { export_lerobot(onto); }).find("the output is the input"), std::string::npos);
  onto.out = std::filesystem::path(eo.dataset).parent_path().string();
  EXPECT_NE(error_of([&] { export_lerobot(onto); }).find("the output holds the input"), std::string::npos);
  EXPECT_EQ(Dataset::open(eo.dataset).size(), 2);

  const std::string mine = scratch("folder_of_mine");
  fs::write_text_atomic(fs::join(mine, "episodes/ep_000000.h5"), "someone else's");
  LerobotImportOptions o;
  o.root = eo.out;
  o.out = mine;
  o.overwrite = true;
  EXPECT_NE(error_of([&] { import_lerobot(o); }).find("holds files but no dataset"), std::string::npos);
  EXPECT_EQ(fs::read_text(fs::join(mine, "episodes/ep_000000.h5")), "someone else's");
  o.out = eo.out;  // onto the LeRobot root it reads
  EXPECT_NE(error_of([&] { import_lerobot(o); }).find("the output is the input"), std::string::npos);
}

TEST(LerobotImport, AMapReadsOtherLayouts) {
  // A dataset whose poses are in the world frame under other feature names, with rpy angles.
  const LerobotExportOptions eo = exported("source_map", 1, "lerobot_map");
  const std::string map = scratch("map.yaml");
  fs::write_text_atomic(map, R"(frame: camera
camera_pose: {feature: observation.camera_pose, format: xyz_quat_xyzw}
arms:
  right: {pose: {feature: observation.state, offset: 8, format: xyz_quat_xyzw}, gripper: {feature: observation.state, offset: 15}}
gripper: {open: 0, closed: 0.5}
cameras: {ego: observation.images.ego}
intrinsics: {ego: {fx: 10, fy: 11, cx: 12, cy: 13}}
)");
  LerobotImportOptions o = import_with_map(eo.out, "imported_map", map);
  const Episode x = read_episode(Dataset::open(eo.dataset).episodes()[0].path);
  const Episode y = read_episode(Dataset::open(o.out).episodes()[0].path);
  EXPECT_LT(max_pose_error(x.T_world_ee_right, y.T_world_ee_right), 1e-5);
  for (int64_t t = 0; t < x.length(); ++t) {
    EXPECT_NEAR(y.gripper[2 * t + 1], 2 * x.gripper[2 * t + 1], 2e-6);  // closed at 0.5
    EXPECT_EQ(y.tracked[2 * t], 0);  // the left arm is not in the map
  }
  EXPECT_EQ(y.cameras.size(), 1u);
  EXPECT_EQ(y.cameras.at("ego").K(0, 0), 10);
  EXPECT_EQ(y.cameras.at("ego").K(1, 2), 13);
  fs::write_text_atomic(map, "arms: {middle: {pose: {feature: x}}}\ncameras: {ego: observation.images.ego}\n");
  EXPECT_NE(error_of([&] { import_lerobot(o); }).find("arms.middle"), std::string::npos);
}

// EgoVerse's processed_v2: LeRobot v2.0 whose per-frame arrays are `prestacked_float32` chunks
// (Hugging Face Array2D: lists of lists in Parquet). The importer reads each frame's own value
// (offset 0) after checking the chunks are stacked from the frames that follow. The chunks are
// written by arrow-rs (tests/io/parquet/js/add_prestacked.mjs) from the exported state.
TEST(LerobotImport, ProcessedV2PrestackedArraysReadAsEachFramesValue) {
  const LerobotExportOptions eo = exported("source_prestacked", 2, "lerobot_prestacked", "v2.1");
  const std::string info_path = fs::join(eo.out, "meta/info.json");
  json info = json::parse(fs::read_text(info_path));
  info["codebase_version"] = "v2.0";
  info["features"]["actions_ee_pose_cam"] = {{"dtype", "prestacked_float32"}, {"shape", {4, 16}},
                                             {"names", {"chunk_size", "state"}}};
  fs::write_text_atomic(info_path, info.dump());
  auto prestack = [&](const std::string& mode) {
    for (int e = 0; e < 2; ++e) {
      const std::string data = fs::join(eo.out, "data/chunk-000/episode_00000" + std::to_string(e) + ".parquet");
      const std::string source = data + ".source";
      if (!fs::exists(source)) stdfs::copy_file(data, source);
      auto [rc, text] = run_command("node " + source_path("tests/io/parquet/js/add_prestacked.mjs") + " " + source + " " +
                                    data + " observation.state actions_ee_pose_cam 4 " + mode);
      ASSERT_EQ(rc, 0) << text;
    }
  };
  prestack("");
  {
    std::vector<float> chunks;
    const auto shape = parquet::File::open(fs::join(eo.out, "data/chunk-000/episode_000000.parquet"))
                           .float_tensor3("actions_ee_pose_cam", chunks);
    EXPECT_EQ(shape, (std::pair<int64_t, int64_t>{4, 16}));
  }
  const std::string map = scratch("map_prestacked.yaml");
  fs::write_text_atomic(map, R"(frame: camera
camera_pose: {feature: observation.camera_pose, format: xyz_quat_xyzw}
arms:
  right: {pose: {feature: actions_ee_pose_cam, offset: 8, format: xyz_quat_xyzw}, gripper: {feature: actions_ee_pose_cam, offset: 15}}
cameras: {ego: observation.images.ego}
)");
  LerobotImportOptions o = import_with_map(eo.out, "imported_prestacked", map);
  const auto source = Dataset::open(eo.dataset).episodes();
  const auto imported = Dataset::open(o.out).episodes();
  ASSERT_EQ(imported.size(), 2u);
  for (size_t e = 0; e < 2; ++e) {
    const Episode x = read_episode(source[e].path);
    const Episode y = read_episode(imported[e].path);
    ASSERT_EQ(y.length(), x.length());
    EXPECT_LT(max_pose_error(x.T_world_ee_right, y.T_world_ee_right), 1e-5);
    for (int64_t t = 0; t < x.length(); ++t) EXPECT_NEAR(y.gripper[2 * t + 1], x.gripper[2 * t + 1], 1e-6);
  }
  // Chunks stacked from the past frames instead: one line naming the file and feature, no dataset.
  prestack("--past");
  o.out = scratch("imported_prestacked_past");
  const std::string message = error_of([&] { import_lerobot(o); });
  EXPECT_NE(message.find("episode_000000.parquet: prestacked feature 'actions_ee_pose_cam' row 0 offset 1"),
            std::string::npos) << message;
  EXPECT_NE(message.find("not stacked from the following frames"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(fs::join(o.out, "manifest.json")));
}

// Datasets that store only joint angles: the map names a MuJoCo model (MJCF here; URDF too) and
// the arm's joints, and the import computes its pose by forward kinematics. A planar two-link arm
// (links 0.3 and 0.2 m about z) has a closed form to compare with.
TEST(LerobotImport, AMapComputesPosesByForwardKinematics) {
  const LerobotExportOptions eo = exported("source_fk", 1, "lerobot_fk");
  const std::string dir = scratch("fk_map");
  stdfs::create_directories(dir);
  fs::write_text_atomic(fs::join(dir, "planar.xml"), R"(<mujoco model="planar">
  <worldbody>
    <body name="link1" pos="0 0 0.5">
      <joint name="shoulder" type="hinge" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <body name="link2" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
        <site name="tip" pos="0.2 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
)");
  const std::string map = fs::join(dir, "map.yaml");
  auto write_map = [&](const std::string& joints) {
    fs::write_text_atomic(map, "frame: world\nmodel: planar.xml\narms:\n  right: {fk: {feature: observation.joints, offset: 1, joints: " +
                                   joints + ", ee: tip, ee_offset: [0.05, 0, 0]}}\ncameras: {ego: observation.images.ego}\n");
  };
  write_map("[shoulder, elbow]");
  LerobotImportOptions o = import_with_map(eo.out, "imported_fk", map);
  const Episode x = read_episode(Dataset::open(eo.dataset).episodes()[0].path);
  const Episode y = read_episode(Dataset::open(o.out).episodes()[0].path);
  ASSERT_EQ(y.length(), x.length());
  for (int64_t t = 0; t < x.length(); ++t) {
    const double q1 = x.joints_q[static_cast<size_t>(4 * t + 1)], q2 = x.joints_q[static_cast<size_t>(4 * t + 2)];
    const Eigen::Vector3d want(0.3 * std::cos(q1) + 0.25 * std::cos(q1 + q2), 0.3 * std::sin(q1) + 0.25 * std::sin(q1 + q2), 0.5);
    const Pose& p = y.T_world_ee_right[static_cast<size_t>(t)];
    EXPECT_LT((p.topRightCorner<3, 1>() - want).norm(), 1e-5) << "frame " << t;
    EXPECT_NEAR(std::atan2(p(1, 0), p(0, 0)), q1 + q2, 1e-5) << "frame " << t;
    EXPECT_EQ(y.tracked.empty() ? 1 : y.tracked[static_cast<size_t>(2 * t)], 0);  // no left arm in the map
  }
  write_map("[shoulder, wrist]");  // a joint the model lacks: one line naming it, no dataset
  o.out = scratch("imported_fk_bad");
  const std::string message = error_of([&] { import_lerobot(o); });
  EXPECT_NE(message.find("wrist"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(fs::join(o.out, "manifest.json")));
}

}  // namespace
}  // namespace egowam::importers
