// EgoVerse Zarr episodes in and out (io/zarr.h, io/import/egoverse.h), checked against an
// independent Python implementation of the format: tests/io/zarr/egoverse_fixture.py writes
// episodes by the spec (padding, an omitted inner chunk, out-of-order chunk bodies, frames
// without a content size, an unsharded array, irregular timestamps, vlen JPEGs, failed-hand
// markers) with its own arrays in truth.npz, and tests/io/zarr/read_egoverse.py reads what the
// exporter writes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "egowam/core/attributes.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/geometry/grasp_frame.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/importers/egoverse.h"
#include "egowam/io/npy.h"
#include "egowam/io/zarr.h"

#include <zstd.h>
#include "error_message.h"
#include "shell.h"

namespace egowam::importers {

using namespace io;          // the episode store and datasets the imports write
namespace {
namespace stdfs = std::filesystem;
using json = nlohmann::json;

constexpr int64_t kFrames = 130;
const std::string kPython = "/usr/bin/python3";

using egowam::testing::source_path;
std::pair<int, std::string> run(const std::string& command) { return egowam::testing::run_command(command); }

class Egoverse : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = (stdfs::temp_directory_path() / "egoverse_fixture").string();
    stdfs::remove_all(root_);
    auto [rc, text] = run(kPython + " " + source_path("tests/io/zarr/egoverse_fixture.py") + " " + root_ +
                          " --frames " + std::to_string(kFrames) + " --image-hw 48 64");
    ASSERT_EQ(rc, 0) << "fixture generator failed (needs Debian's python3-numpy, -numcodecs, -zstandard, -crc32c, "
                        "-pil: scripts/setup.sh): "
                     << text;
    truth_ = new std::map<std::string, NpyArray>(read_npz(fs::join(root_, "truth.npz")));
  }
  static void TearDownTestSuite() {
    delete truth_;
    truth_ = nullptr;
  }
  void SetUp() override {
    if (!truth_) GTEST_FAIL() << "no fixture";
    dir_ = (stdfs::temp_directory_path() / ::testing::UnitTest::GetInstance()->current_test_info()->name()).string();
    stdfs::remove_all(dir_);
    stdfs::create_directories(dir_);
  }
  void TearDown() override { stdfs::remove_all(dir_); }

  EGOWAM_NO_DANGLING static const NpyArray& truth(const std::string& key) {
    auto it = truth_->find(key);
    if (it == truth_->end()) throw Error("truth.npz has no " + key);
    return it->second;
  }
  static std::string aria() { return fs::join(root_, "aria_ep.zarr"); }
  static std::string eva() { return fs::join(root_, "eva_ep.zarr"); }
  std::string path(const std::string& name) const { return fs::join(dir_, name); }

  // A copy of a fixture episode to damage.
  std::string copy_of(const std::string& episode, const std::string& name) const {
    const std::string to = path(name);
    stdfs::copy(episode, to, stdfs::copy_options::recursive);
    return to;
  }

  static EgoverseImportOptions options(const std::vector<std::string>& inputs, const std::string& out) {
    EgoverseImportOptions o;
    o.inputs = inputs;
    o.out = out;
    o.jobs = 2;
    return o;
  }

  static std::string root_;
  static std::map<std::string, NpyArray>* truth_;
  std::string dir_;
};
std::string Egoverse::root_;
std::map<std::string, NpyArray>* Egoverse::truth_ = nullptr;

Eigen::Matrix4d pose7(const std::vector<double>& v, int64_t t) {
  const double* p = &v[static_cast<size_t>(7 * t)];
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::Quaterniond(p[3], p[4], p[5], p[6]).normalized().toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(p[0], p[1], p[2]);
  return T;
}

double mean_abs_diff(const uint8_t* a, const uint8_t* b, size_t n) {
  double sum = 0;
  for (size_t i = 0; i < n; ++i) sum += std::abs(static_cast<int>(a[i]) - static_cast<int>(b[i]));
  return sum / static_cast<double>(n);
}

TEST(Zarr, ZstdRoundTripsAndIsBounded) {
  std::vector<uint8_t> data(100000);
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint8_t>((i * 7) % 251);
  const std::vector<uint8_t> packed = zarr::zstd_compress(data.data(), data.size(), 3);
  EXPECT_LT(packed.size(), data.size() / 10);
  EXPECT_EQ(zarr::zstd_decompress(packed.data(), packed.size(), data.size(), "t"), data);
  EXPECT_THROW(zarr::zstd_decompress(packed.data(), packed.size(), data.size() - 1, "t"), Error);  // bounded
  EXPECT_THROW(zarr::zstd_decompress(packed.data(), packed.size() / 2, data.size(), "t"), Error);  // truncated
}

// A frame whose output ends exactly at a full decoder output buffer (here 1, 2 and 3 times
// its size) used to be called again, start a next frame and read as "truncated" (issue 46
// item 9: valid 262,144,000-byte frames were refused).
TEST(Zarr, AFrameEndingAtAFullOutputBufferIsNotTruncated) {
  for (size_t multiple : {1, 2, 3}) {
    std::vector<uint8_t> data(multiple * ZSTD_DStreamOutSize());
    for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint8_t>((i * 31) % 253);
    const std::vector<uint8_t> packed = zarr::zstd_compress(data.data(), data.size(), 3);
    EXPECT_EQ(zarr::zstd_decompress(packed.data(), packed.size(), data.size(), "t"), data) << multiple;
  }
}

// Issue 46 item 6: inner chunks of a few bytes that each decompress to much more used to stay
// in memory together; now the array's decoded items count against its cap as they decode, and
// no chunk may decompress past the chunk cap, so the cap, not the files' sizes, bounds a read.
TEST(Zarr, VariableLengthItemsAreBoundByTheArrayCapAsTheyDecode) {
  const std::string dir = (stdfs::temp_directory_path() / "zarr_vlen_cap").string();
  stdfs::remove_all(dir);
  zarr::write_group(dir, json::object());
  const std::vector<std::string> items(8, std::string(300000, 'x'));  // 2.4 MB that pack to ~100 bytes each
  zarr::WriteSpec spec;
  spec.inner_chunk = {1};
  zarr::write_bytes_array(dir, "frames", items, spec);
  const std::string array = fs::join(dir, "frames");
  EXPECT_LT(stdfs::file_size(fs::join(array, "c/0")), 20000u);
  EXPECT_EQ(zarr::Array::open(array).read_bytes(), items);  // the default caps hold it
  zarr::ReadLimits small;
  small.array_bytes = 1 << 20;
  small.chunk_bytes = 1 << 20;
  const std::string message = egowam::testing::error_of([&] { zarr::Array::open(array, small).read_bytes(); });
  EXPECT_NE(message.find("what is left of the 1 MiB an array may have here once decoded"), std::string::npos) << message;
  EXPECT_NE(message.find(array), std::string::npos) << message;
  small.array_bytes = 64 << 20;
  small.chunk_bytes = 200000;  // one item decodes to 300 KB
  const std::string chunk = egowam::testing::error_of([&] { zarr::Array::open(array, small).read_bytes(); });
  EXPECT_NE(chunk.find("decompresses past 200000 bytes, the most a chunk may decode to here"), std::string::npos) << chunk;
  stdfs::remove_all(dir);
}

// Every numeric array of both fixture episodes reads back exactly: padded shards with an
// omitted inner chunk (pad_test), reversed bodies (Aria), zstd frames without a content size
// (Aria obs_head_pose), the unsharded float32 obs_eye_gaze with its stored-full edge chunk.
TEST_F(Egoverse, ZarrReaderReadsEveryFixtureArrayExactly) {
  int checked = 0;
  for (const auto& [key, want] : *truth_) {
    const auto slash = key.find('/');
    const std::string episode = key.substr(0, slash), name = key.substr(slash + 1);
    if (name.rfind("images.", 0) == 0 || name.rfind("jpeg_len.", 0) == 0 || name == "left_untracked") continue;
    const zarr::Array a = zarr::Group::open(fs::join(root_, episode + "_ep.zarr")).array(name);
    const std::vector<double> got = a.read_double();
    const std::vector<double> expected = want.to_double();
    ASSERT_GE(got.size(), expected.size()) << key;
    for (size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(got[i], expected[i]) << key << " element " << i;
    ++checked;
  }
  EXPECT_GE(checked, 20);
  const zarr::Array pad = zarr::Group::open(aria()).array("pad_test");
  EXPECT_EQ(pad.shape(), (std::vector<int64_t>{200, 1}));
  const std::vector<double> v = pad.read_double();
  EXPECT_EQ(v[99], 100.0);
  EXPECT_EQ(v[150], 0.0);  // from the omitted chunk
  const zarr::Array jpeg = zarr::Group::open(aria()).array("images.front_1");
  const std::vector<std::string> frames = jpeg.read_bytes();
  const std::vector<double> lengths = truth("aria/jpeg_len.images.front_1").to_double();
  for (int64_t t = 0; t < kFrames; ++t) EXPECT_EQ(frames[static_cast<size_t>(t)].size(), lengths[static_cast<size_t>(t)]);
}

TEST_F(Egoverse, AriaEpisodeImportsHeadHandsGripAndImagesFromTheGeneratorsArrays) {
  const std::string out = path("ds");
  const EgoverseImportSummary s = import_egoverse(options({aria()}, out));
  EXPECT_EQ(s.episodes, 1);
  EXPECT_EQ(s.human, 1);
  const Dataset ds = Dataset::open(out);
  ASSERT_EQ(ds.size(), 1);
  const Episode ep = read_episode(ds.episodes()[0].path);
  ASSERT_EQ(ep.length(), kFrames);
  EXPECT_EQ(ep.meta.embodiment, "human");
  EXPECT_DOUBLE_EQ(ep.meta.fps, 30);
  const std::vector<double> t_ns = truth("aria/obs_rgb_timestamps_ns").to_double();
  const std::vector<double> head = truth("aria/obs_head_pose").to_double();
  const CameraStream& ego = ep.cameras.at("ego");
  for (int64_t t = 0; t < kFrames; ++t) {
    EXPECT_EQ(static_cast<double>(ep.t_ns[static_cast<size_t>(t)]), t_ns[static_cast<size_t>(t)]);
    EXPECT_LT((ego.T_world_cam[static_cast<size_t>(t)] - pose7(head, t)).cwiseAbs().maxCoeff(), 1e-12) << t;
  }
  // K: EgoVerse's Aria constant (640 x 480) scaled to the fixture's 64 x 48 frames.
  EXPECT_NEAR(ego.K(0, 0), 266.50860444 / 10, 1e-9);
  EXPECT_NEAR(ego.K(0, 2), 32, 1e-9);
  EXPECT_NEAR(ego.K(1, 2), 24, 1e-9);
  // Images: the generator's pixels through JPEG (quality 85) and back.
  const NpyArray& pixels = truth("aria/images.front_1");
  ASSERT_EQ(ego.height, 48);
  ASSERT_EQ(ego.width, 64);
  const size_t frame = 48 * 64 * 3;
  for (int64_t t = 0; t < kFrames; t += 13)
    EXPECT_LT(mean_abs_diff(ego.rgb.data() + t * frame, pixels.data.data() + t * frame, frame), 5.0) << t;
  // Hands, re-derived here from the keypoints: the grasp origin is 4.2 cm out of the palm centre
  // (mean of the wrist and the four knuckles) along the palm normal, x is that normal.
  const std::vector<double> untracked = truth("aria/left_untracked").to_double();
  ASSERT_FALSE(ep.tracked.empty());
  for (int side = 0; side < 2; ++side) {
    const std::vector<double> kp = truth(side == 0 ? "aria/left.obs_keypoints" : "aria/right.obs_keypoints").to_double();
    const PoseList& ee = side == 0 ? ep.T_world_ee_left : ep.T_world_ee_right;
    for (int64_t t = 0; t < kFrames; ++t) {
      const bool lost = side == 0 && std::find(untracked.begin(), untracked.end(), static_cast<double>(t)) != untracked.end();
      ASSERT_EQ(ep.tracked[static_cast<size_t>(2 * t + side)], lost ? 0 : 1) << side << " " << t;
      if (lost) continue;
      auto p = [&](int slot) { return Eigen::Vector3d(&kp[static_cast<size_t>(t * 63 + 3 * slot)]); };
      const Eigen::Vector3d palm = (p(0) + p(5) + p(9) + p(13) + p(17)) / 5;
      Eigen::Vector3d n = side == 0 ? (p(17) - p(0)).cross(p(5) - p(0)) : (p(5) - p(0)).cross(p(17) - p(0));
      n.normalize();
      const Eigen::Matrix4d& T = ee[static_cast<size_t>(t)];
      EXPECT_LT((T.topRightCorner<3, 1>() - (palm + 0.042 * n)).norm(), 1e-9) << side << " " << t;
      const Eigen::Vector3d x = T.topLeftCorner<3, 3>().col(0);
      EXPECT_GT(x.dot(n), 1 - 1e-9);
      const double d = ((p(8) + p(12)) / 2 - p(4)).norm();
      const double grip = std::clamp((0.08 - d) / 0.06, 0.0, 1.0);
      EXPECT_NEAR(ep.gripper[static_cast<size_t>(2 * t + side)], grip, 1e-6);
    }
  }
  // The generator's thumb-index distance runs from 1.5 cm to 9 cm (the middle tip trails a
  // little): the closure spans nearly all of [0, 1].
  const auto [lo, hi] = std::minmax_element(ep.gripper.begin(), ep.gripper.end());
  EXPECT_EQ(*lo, 0.f);
  EXPECT_GT(*hi, 0.9f);
  EXPECT_EQ(s.untracked_left, static_cast<int64_t>(untracked.size()));
}

TEST_F(Egoverse, EvaEpisodeImportsThroughTheExtrinsicsIntoTheCameraFrame) {
  // Arm bases 30 cm left and right of the camera, turned about z.
  const std::string extrinsics = path("extrinsics.yaml");
  fs::write_text_atomic(extrinsics,
                        "T_base_cam_left: [[0, -1, 0, 0.3], [1, 0, 0, 0.0], [0, 0, 1, 0.5], [0, 0, 0, 1]]\n"
                        "T_base_cam_right: [[1, 0, 0, -0.3], [0, 1, 0, 0.1], [0, 0, 1, 0.5], [0, 0, 0, 1]]\n");
  EgoverseImportOptions o = options({eva()}, path("ds"));
  o.extrinsics = extrinsics;
  ASSERT_EQ(import_egoverse(o).robot, 1);
  const Episode ep = read_episode(Dataset::open(path("ds")).episodes()[0].path);
  EXPECT_EQ(ep.meta.embodiment, "robot");
  ASSERT_EQ(ep.length(), kFrames);
  Eigen::Matrix4d base_cam[2];
  base_cam[0] << 0, -1, 0, 0.3, 1, 0, 0, 0.0, 0, 0, 1, 0.5, 0, 0, 0, 1;
  base_cam[1] << 1, 0, 0, -0.3, 0, 1, 0, 0.1, 0, 0, 1, 0.5, 0, 0, 0, 1;
  for (int side = 0; side < 2; ++side) {
    const std::string prefix = side == 0 ? "eva/left." : "eva/right.";
    const std::vector<double> base_ee = truth(prefix + "obs_ee_pose").to_double();
    const std::vector<double> grip = truth(prefix + "gripper").to_double();
    const PoseList& ee = side == 0 ? ep.T_world_ee_left : ep.T_world_ee_right;
    for (int64_t t = 0; t < kFrames; ++t) {
      EXPECT_LT((ee[static_cast<size_t>(t)] - base_cam[side].inverse() * pose7(base_ee, t)).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_NEAR(ep.gripper[static_cast<size_t>(2 * t + side)], grip[static_cast<size_t>(t)], 1e-6);
    }
  }
  ASSERT_EQ(ep.num_joints, 12);
  const std::vector<double> ql = truth("eva/left.obs_joints").to_double(), qr = truth("eva/right.obs_joints").to_double();
  EXPECT_EQ(ep.joints_q[12 * 5 + 2], ql[6 * 5 + 2]);
  EXPECT_EQ(ep.joints_q[12 * 7 + 9], qr[6 * 7 + 3]);
  ASSERT_TRUE(ep.cameras.count("wrist_left") && ep.cameras.count("wrist_right"));
  const NpyArray& wrist = truth("eva/images.left_wrist");
  const size_t frame = 48 * 64 * 3;
  EXPECT_LT(mean_abs_diff(ep.cameras.at("wrist_left").rgb.data() + 40 * frame, wrist.data.data() + 40 * frame, frame), 5.0);
  EXPECT_TRUE(ep.tracked.empty());
}

TEST_F(Egoverse, RerunKeepsUnchangedEpisodesAndChangedOptionsRedoThem) {
  const std::string out = path("ds");
  EXPECT_EQ(import_egoverse(options({root_}, out)).episodes, 2);  // the folder holding both
  const auto stamp = stdfs::last_write_time(fs::join(out, "episodes/aria_ep.h5"));
  const EgoverseImportSummary again = import_egoverse(options({root_}, out));
  EXPECT_EQ(again.episodes, 0);
  EXPECT_EQ(again.skipped, 2);
  EXPECT_EQ(stdfs::last_write_time(fs::join(out, "episodes/aria_ep.h5")), stamp);
  EXPECT_EQ(Dataset::open(out).size(), 2);
  EgoverseImportOptions resized = options({root_}, out);
  resized.width = 32;
  resized.height = 24;
  EXPECT_EQ(import_egoverse(resized).episodes, 2);
  const Episode ep = read_episode(fs::join(out, "episodes/eva_ep.h5"));
  EXPECT_EQ(ep.cameras.at("ego").width, 32);
  EXPECT_NEAR(ep.cameras.at("ego").K(0, 0), 266.50860444 / 20, 1e-9);
  // A folder holding something else is refused, not mixed into.
  fs::write_text_atomic(path("other/file.txt"), "x");
  EXPECT_THROW(import_egoverse(options({root_}, path("other"))), Error);
}

// Issue 46: the input fingerprint saw each chunk's name and size, so a same-size edit of an array
// was "unchanged ... kept". One changed byte in a chunk now redoes the episode (or, where the
// byte breaks the chunk, fails naming it): never the old episode kept.
TEST_F(Egoverse, ASameSizeEditOfAChunkIsNotKept) {
  const std::string input = path("in/aria_ep.zarr"), out = path("ds");
  stdfs::create_directories(path("in"));
  stdfs::copy(aria(), input, stdfs::copy_options::recursive);
  EXPECT_EQ(import_egoverse(options({path("in")}, out)).episodes, 1);
  std::string chunk;
  for (const auto& item : stdfs::recursive_directory_iterator(input))
    if (item.is_regular_file() && item.path().filename() != "zarr.json" &&
        item.path().string().find("timestamp") != std::string::npos)
      chunk = item.path().string();
  ASSERT_FALSE(chunk.empty()) << "no timestamp chunk in " << input;
  std::string bytes = fs::read_text(chunk);
  const auto size = bytes.size();
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x01);
  fs::write_text_atomic(chunk, bytes);
  ASSERT_EQ(stdfs::file_size(chunk), size);
  try {
    const EgoverseImportSummary again = import_egoverse(options({path("in")}, out));
    EXPECT_EQ(again.skipped, 0);
    EXPECT_EQ(again.episodes, 1);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("aria_ep"), std::string::npos) << e.what();
  }
}

// Issue 46, items 1, 2 and 7: --overwrite deleted --out before reading any input (a corrupt
// input then left an empty dataset), --out equal to the input deleted the input, an export onto
// its source or the folder holding it deleted the source, and a failed first episode left a
// folder its plain rerun refused.
TEST_F(Egoverse, NoImportOrExportDeletesWhatItReadsOrKeeps) {
  stdfs::create_directories(path("in"));
  stdfs::create_directories(path("bad"));
  const std::string good = copy_of(aria(), "in/aria_ep.zarr"), out = path("ds");
  ASSERT_EQ(import_egoverse(options({good}, out)).episodes, 1);
  const std::string kept = fs::read_text(fs::join(out, "episodes/aria_ep.h5"));
  // A corrupt input with --overwrite: an error, and the old dataset whole.
  const std::string bad = copy_of(aria(), "bad/aria_ep.zarr");
  stdfs::remove_all(fs::join(bad, "right.obs_keypoints"));
  EgoverseImportOptions over = options({bad}, out);
  over.overwrite = true;
  EXPECT_THROW(import_egoverse(over), Error);
  EXPECT_EQ(Dataset::open(out).size(), 1);
  EXPECT_EQ(fs::read_text(fs::join(out, "episodes/aria_ep.h5")), kept);
  // --overwrite with good input replaces it.
  over.inputs = {good};
  EXPECT_EQ(import_egoverse(over).episodes, 1);
  EXPECT_EQ(Dataset::open(out).size(), 1);
  // --out is the input, or holds it: refused, the input untouched.
  EgoverseImportOptions onto = options({good}, good);
  onto.overwrite = true;
  EXPECT_NE(egowam::testing::error_of([&] { import_egoverse(onto); }).find("the output is the input"), std::string::npos);
  onto.out = path("in");
  EXPECT_NE(egowam::testing::error_of([&] { import_egoverse(onto); }).find("the output holds the input"), std::string::npos);
  EXPECT_TRUE(stdfs::exists(fs::join(good, "zarr.json")));
  // Exports onto their source or the folder holding it: refused, the source whole.
  EgoverseExportOptions export_onto;
  export_onto.dataset = out;
  export_onto.out = out;
  export_onto.overwrite = true;
  EXPECT_NE(egowam::testing::error_of([&] { export_egoverse(export_onto); }).find("the output is the input"), std::string::npos);
  export_onto.out = dir_;
  EXPECT_NE(egowam::testing::error_of([&] { export_egoverse(export_onto); }).find("the output holds the input"),
            std::string::npos);
  EXPECT_EQ(Dataset::open(out).size(), 1);
  // A fresh import failing in its first episode leaves a folder the plain rerun takes up.
  const std::string fresh = path("fresh");
  EXPECT_THROW(import_egoverse(options({bad}, fresh)), Error);
  EXPECT_EQ(import_egoverse(options({good}, fresh)).episodes, 1);
}

// export -> an independent reader, and export -> import reproduces the episodes.
TEST_F(Egoverse, ExportRoundTripsAndTheIndependentReaderAgrees) {
  const std::string first = path("first");
  import_egoverse(options({root_}, first));
  {  // a recorded outcome and seed, as a simulated episode has: EgoVerse has no key for them
    const std::string eva = fs::join(first, "episodes/eva_ep.h5");
    Episode ep = read_episode(eva);
    ep.meta.success = 1;
    ep.meta.seed = 4242;
    write_episode(eva, ep);
  }
  EgoverseExportOptions ex;
  ex.dataset = first;
  ex.out = path("exported");
  ex.jobs = 2;
  EXPECT_EQ(export_egoverse(ex).episodes, 2);
  for (const char* name : {"aria_ep", "eva_ep"}) {
    const std::string episode = fs::join(ex.out, std::string(name) + ".zarr");
    const std::string npz = path(std::string(name) + ".npz");
    auto [rc, text] = run(kPython + " " + source_path("tests/io/zarr/read_egoverse.py") + " " + episode + " " + npz);
    ASSERT_EQ(rc, 0) << text;
    const auto arrays = read_npz(npz);
    const Episode ep = read_episode(fs::join(first, std::string("episodes/") + name + ".h5"));
    const std::vector<uint8_t>& attr_bytes = arrays.at("attributes_json").data;
    const json attrs = json::parse(std::string(attr_bytes.begin(), attr_bytes.end()));
    EXPECT_EQ(attrs.at("embodiment"), std::string(name) == "aria_ep" ? "aria_bimanual" : "eva_bimanual");
    EXPECT_EQ(attrs.at("total_frames"), kFrames);
    EXPECT_EQ(attrs.at("fps"), 30);
    const std::vector<double> head = arrays.at("obs_head_pose").to_double();
    ASSERT_EQ(arrays.at("obs_head_pose").shape, (std::vector<int64_t>{kFrames, 7}));
    for (int64_t t = 0; t < kFrames; ++t)
      EXPECT_LT((pose7(head, t) - ep.cameras.at("ego").T_world_cam[static_cast<size_t>(t)]).cwiseAbs().maxCoeff(), 1e-12);
    const std::vector<double> t_ns = arrays.at("obs_rgb_timestamps_ns").to_double();
    EXPECT_EQ(t_ns[kFrames - 1], static_cast<double>(ep.t_ns.back()));
    const NpyArray& img = arrays.at("images.front_1");
    ASSERT_EQ(img.shape, (std::vector<int64_t>{kFrames, 48, 64, 3}));
    EXPECT_LT(mean_abs_diff(img.data.data(), ep.cameras.at("ego").rgb.data(), img.data.size()), 3.0);
  }
  const std::string second = path("second");
  import_egoverse(options({ex.out}, second));
  for (const char* name : {"aria_ep", "eva_ep"}) {
    const Episode a = read_episode(fs::join(first, std::string("episodes/") + name + ".h5"));
    const Episode b = read_episode(fs::join(second, std::string("episodes/") + name + ".h5"));
    ASSERT_EQ(a.length(), b.length());
    EXPECT_EQ(a.t_ns, b.t_ns);
    EXPECT_EQ(a.tracked, b.tracked);
    EXPECT_EQ(a.meta.embodiment, b.meta.embodiment);
    EXPECT_EQ(a.meta.task, b.meta.task);
    EXPECT_EQ(a.meta.success, b.meta.success) << name;
    EXPECT_EQ(a.meta.seed, b.meta.seed) << name;
    EXPECT_EQ(a.num_joints, b.num_joints);
    EXPECT_EQ(a.joints_q, b.joints_q);
    EXPECT_EQ(a.cameras.size(), b.cameras.size());
    EXPECT_LT((a.cameras.at("ego").K - b.cameras.at("ego").K).cwiseAbs().maxCoeff(), 1e-12);
    double pose_err = 0, grip_err = 0;
    for (size_t t = 0; t < static_cast<size_t>(a.length()); ++t) {
      for (int side = 0; side < 2; ++side) {
        if (!a.tracked.empty() && !a.tracked[2 * t + static_cast<size_t>(side)]) continue;
        const PoseList& pa = side == 0 ? a.T_world_ee_left : a.T_world_ee_right;
        const PoseList& pb = side == 0 ? b.T_world_ee_left : b.T_world_ee_right;
        pose_err = std::max(pose_err, (pa[t] - pb[t]).cwiseAbs().maxCoeff());
        grip_err = std::max(grip_err, std::abs(static_cast<double>(a.gripper[2 * t + side] - b.gripper[2 * t + side])));
      }
      pose_err = std::max(pose_err, (a.cameras.at("ego").T_world_cam[t] - b.cameras.at("ego").T_world_cam[t]).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(pose_err, 1e-9) << name;
    EXPECT_LT(grip_err, 1e-6) << name;
    const auto& ia = a.cameras.at("ego").rgb;
    EXPECT_LT(mean_abs_diff(ia.data(), b.cameras.at("ego").rgb.data(), ia.size()), 3.0) << name;  // a second JPEG pass
  }
}

// Metadata of the wrong JSON types is an egowam::Error naming the file, never a JSON library
// exception (fuzz_zarr found `"node_type": {...}`: tests/io/fuzz/regressions/zarr/).
TEST_F(Egoverse, MetadataOfWrongTypesIsAnErrorNamingTheFile) {
  const std::string src = fs::join(aria(), "obs_head_pose/zarr.json");
  const json good = json::parse(fs::read_text(src));
  std::vector<json> bad;
  for (const char* key : {"node_type", "data_type", "chunk_grid", "chunk_key_encoding", "codecs", "shape"}) {
    json j = good;
    j[key] = json::object({{"name", json::array({1})}});
    bad.push_back(j);
  }
  json endian = good;
  endian["codecs"][0]["configuration"]["codecs"][0]["configuration"]["endian"] = 7;
  bad.push_back(endian);
  json location = good;
  location["codecs"][0]["configuration"]["index_location"] = json::array();
  bad.push_back(location);
  const std::string dir = copy_of(fs::join(aria(), "obs_head_pose"), "array");
  for (const json& j : bad) {
    fs::write_text_atomic(fs::join(dir, "zarr.json"), j.dump());
    try {
      (void)zarr::Array::open(dir).read_double();
      ADD_FAILURE() << "accepted " << j.dump();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
    }
  }
}

// Damaged inputs: exit 1 with one line naming the file, and no manifest (no complete-looking
// dataset) at --out.
TEST_F(Egoverse, DamagedEpisodesFailWithOneLineAndLeaveNoDataset) {
  struct Case {
    std::string name, expect;
    std::function<void(const std::string&)> damage;
  };
  auto shard = [](const std::string& ep, const std::string& key) { return fs::join(ep, key + "/c/0/0"); };
  const std::vector<Case> cases = {
      {"index", "crc32c mismatch",
       [&](const std::string& ep) {
         std::fstream f(shard(ep, "left.obs_keypoints"), std::ios::in | std::ios::out | std::ios::binary);
         f.seekp(-10, std::ios::end);
         f.put('\x55');
       }},
      {"truncated", "shorter than its index",
       [&](const std::string& ep) { stdfs::resize_file(shard(ep, "right.obs_keypoints"), 30); }},
      {"dtype", "expected 25200",  // float64 data declared float32: the chunk is twice the size
       [&](const std::string& ep) {
         const std::string meta = fs::join(ep, "left.obs_keypoints/zarr.json");
         json j = json::parse(fs::read_text(meta));
         j["data_type"] = "float32";
         fs::write_text_atomic(meta, j.dump());
       }},
      {"missing", "right.obs_keypoints", [&](const std::string& ep) { stdfs::remove_all(fs::join(ep, "right.obs_keypoints")); }},
      {"embodiment", "attributes.embodiment",
       [&](const std::string& ep) {
         const std::string meta = fs::join(ep, "zarr.json");
         json j = json::parse(fs::read_text(meta));
         j["attributes"]["embodiment"] = "spot_quadruped";
         fs::write_text_atomic(meta, j.dump());
       }},
      // Issue 46 item 6: declared sizes are checked before anything is allocated for them.
      {"total_frames", "more than the 4194304 frames",
       [&](const std::string& ep) {
         const std::string meta = fs::join(ep, "zarr.json");
         json j = json::parse(fs::read_text(meta));
         j["attributes"]["total_frames"] = int64_t{1} << 28;
         fs::write_text_atomic(meta, j.dump());
       }},
      {"frames_past_images", "expected [>= total_frames = 4000000]",
       [&](const std::string& ep) {
         const std::string meta = fs::join(ep, "zarr.json");
         json j = json::parse(fs::read_text(meta));
         j["attributes"]["total_frames"] = 4000000;
         fs::write_text_atomic(meta, j.dump());
       }},
      {"images_shape", "larger than the 1024 MiB",
       [&](const std::string& ep) {
         const std::string meta = fs::join(ep, "images.front_1/zarr.json");
         json j = json::parse(fs::read_text(meta));
         j["shape"] = {int64_t{1} << 27};
         fs::write_text_atomic(meta, j.dump());
       }},
      {"gripper_shape", "larger than the 1024 MiB",
       [&](const std::string& ep) {
         const std::string meta = fs::join(ep, "left.obs_keypoints/zarr.json");
         json j = json::parse(fs::read_text(meta));
         j["shape"][0] = int64_t{1} << 27;
         j["shape"][1] = 1;
         fs::write_text_atomic(meta, j.dump());
       }},
      {"codec", "unsupported codec 'lz5'",
       [&](const std::string& ep) {
         const std::string meta = fs::join(ep, "obs_head_pose/zarr.json");
         json j = json::parse(fs::read_text(meta));
         j["codecs"][0]["configuration"]["codecs"][1]["name"] = "lz5";
         fs::write_text_atomic(meta, j.dump());
       }},
  };
  const std::string binary = EGOWAM_BINARY;
  for (const auto& c : cases) {
    const std::string ep = copy_of(aria(), c.name + ".zarr");
    c.damage(ep);
    const std::string out = path("out_" + c.name);
    auto [rc, text] = run(binary + " import-egoverse --zarr " + ep + " " + eva() + " --out " + out + " --jobs 1");
    EXPECT_EQ(rc, 1) << c.name << ": " << text;
    // One line on stderr (the progress line of the episode before may precede it).
    const std::string last = text.substr(text.rfind("egowam: error:") == std::string::npos ? 0 : text.rfind("egowam: error:"));
    EXPECT_EQ(std::count(last.begin(), last.end(), '\n'), 1) << text;
    EXPECT_NE(last.find(c.expect), std::string::npos) << c.name << ": " << text;
    EXPECT_NE(last.find(ep), std::string::npos) << c.name << ": " << text;
    EXPECT_FALSE(fs::exists(fs::join(out, "manifest.json"))) << c.name;
    EXPECT_THROW(Dataset::open(out), Error);
  }
}

}  // namespace
}  // namespace egowam::importers
