// Artifact identity (run/identity.h): what each kind of artifact's hash follows and ignores.
#include "egowam/run/identity.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"

namespace egowam::run {
namespace {

namespace stdfs = std::filesystem;

class IdentityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (stdfs::temp_directory_path() / ("egowam_identity_test_" + std::to_string(getpid()))).string();
    stdfs::remove_all(dir_);
    fs::ensure_dir(dir_);
  }
  void TearDown() override { stdfs::remove_all(dir_); }
  std::string dir_;
};

// A large file's hash is kept between calls (a study asks for a checkpoint's several times),
// but never past a change: a replacement by rename (a checkpoint save) and an in-place
// rewrite of the same size each give the new content's hash.
TEST_F(IdentityTest, AFileFingerprintFollowsEveryChangeOfTheFile) {
  const std::string path = fs::join(dir_, "weights.safetensors");
  std::string bytes(std::size_t{64} << 20, 'a');  // from this size the hash is kept
  fs::write_text_atomic(path, bytes);
  const std::string first = file_fingerprint(path);
  EXPECT_EQ(file_fingerprint(path), first);
  bytes[12345] = 'b';
  fs::write_text_atomic(path, bytes);
  const std::string renamed = file_fingerprint(path);
  EXPECT_NE(renamed, first);
  bytes[12345] = 'c';
  usleep(20000);  // past the file system clock's tick
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(12345);
    f.put('c');
  }
  const std::string rewritten = file_fingerprint(path);
  EXPECT_NE(rewritten, renamed);
  EXPECT_EQ(rewritten, fs::hash_hex(bytes.data(), bytes.size()));
}

// file_hash is file_fingerprint for a file that is there, and an error naming a missing one.
TEST_F(IdentityTest, AMissingFileHasNoHash) {
  const std::string path = fs::join(dir_, "encoder.safetensors");
  EXPECT_EQ(file_fingerprint(path), "");
  try {
    file_hash(path);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  fs::write_text_atomic(path, "weights");
  EXPECT_EQ(file_hash(path), file_fingerprint(path));
  EXPECT_EQ(file_hash(path), fs::hash_hex("weights", 7));
}

// A checkpoint's identity is its weights' hash, and the EMA weights' after a "+" when present.
// A folder (an import's input) is every file's path and content: a same-size edit, a rename or
// a new file each change it; the same files written again do not; a missing folder throws.
TEST_F(IdentityTest, AFolderIsEveryFilesPathAndContent) {
  const std::string store = fs::join(dir_, "store.zarr");
  fs::write_text_atomic(fs::join(store, "zarr.json"), "{}");
  fs::write_text_atomic(fs::join(store, "ts/c/0"), "0123456789");
  const std::string first = folder_fingerprint(store);
  fs::write_text_atomic(fs::join(store, "ts/c/0"), "0123456789");
  EXPECT_EQ(folder_fingerprint(store), first);
  fs::write_text_atomic(fs::join(store, "ts/c/0"), "0123456788");  // same size
  const std::string edited = folder_fingerprint(store);
  EXPECT_NE(edited, first);
  stdfs::rename(fs::join(store, "ts/c/0"), fs::join(store, "ts/c/1"));
  EXPECT_NE(folder_fingerprint(store), edited);
  fs::write_text_atomic(fs::join(store, "extra"), "");
  EXPECT_NE(folder_fingerprint(store), edited);
  EXPECT_THROW(folder_fingerprint(fs::join(dir_, "absent")), Error);
}

TEST_F(IdentityTest, ACheckpointIsItsWeightsAndItsEmaWeights) {
  EXPECT_THROW(checkpoint_fingerprint(dir_), Error);
  fs::write_text_atomic(fs::join(dir_, "weights.safetensors"), "raw");
  fs::write_text_atomic(fs::join(dir_, "config.yaml"), "model: {}\n");
  const std::string raw = checkpoint_fingerprint(dir_);
  EXPECT_EQ(raw, fs::hash_hex("raw", 3));
  fs::write_text_atomic(fs::join(dir_, "config.yaml"), "model: {other: 1}\n");
  EXPECT_EQ(checkpoint_fingerprint(dir_), raw) << "only the weights name a checkpoint";
  fs::write_text_atomic(fs::join(dir_, "ema.safetensors"), "ema");
  EXPECT_EQ(checkpoint_fingerprint(dir_), raw + "+" + fs::hash_hex("ema", 3));
}

// A dataset's identity follows its episode list, each episode file's content and its
// collection settings, but not the collection's timings.
TEST_F(IdentityTest, ADatasetIsItsEpisodesTheirContentAndItsSettings) {
  const auto write = [&](const std::string& episodes, const std::string& collect, const std::string& bytes) {
    fs::write_text_atomic(fs::join(dir_, io::kManifestName), "{\"episodes\": " + episodes + "}");
    fs::write_text_atomic(fs::join(dir_, "collect.json"), collect);
    fs::write_text_atomic(fs::join(dir_, "e0.h5"), bytes);
  };
  write(R"([{"file": "e0.h5"}])", R"({"task": "cup", "seconds": 1.5})", "abcd");
  const std::string base = dataset_fingerprint(dir_);
  write(R"([{"file": "e0.h5"}])", R"({"task": "cup", "seconds": 9.0})", "abcd");
  EXPECT_EQ(dataset_fingerprint(dir_), base) << "timings are not settings";
  write(R"([{"file": "e0.h5"}])", R"({"task": "bag", "seconds": 1.5})", "abcd");
  EXPECT_NE(dataset_fingerprint(dir_), base);
  write(R"([{"file": "e0.h5"}])", R"({"task": "cup", "seconds": 1.5})", "abcde");
  EXPECT_NE(dataset_fingerprint(dir_), base);
  // Issue 46 item 8: a same-size edit of an episode (a re-import with another gripper map).
  write(R"([{"file": "e0.h5"}])", R"({"task": "cup", "seconds": 1.5})", "abce");
  EXPECT_NE(dataset_fingerprint(dir_), base);
  write(R"([{"file": "e0.h5"}])", R"({"task": "cup", "seconds": 1.5})", "abcd");
  EXPECT_EQ(dataset_fingerprint(dir_), base) << "the same bytes again";
  write(R"([{"file": "e0.h5", "frames": 3}])", R"({"task": "cup", "seconds": 1.5})", "abcd");
  EXPECT_NE(dataset_fingerprint(dir_), base);
  fs::write_text_atomic(fs::join(dir_, io::kManifestName), "{}");
  EXPECT_THROW(dataset_fingerprint(dir_), Error);
}

}  // namespace
}  // namespace egowam::run
