#include "egowam/core/fs.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "egowam/core/error.h"

namespace egowam {
namespace {

TEST(AtomicPath, UncommittedOutputIsRemovedAndNeverAppearsAtTheFinalName) {
  auto dir = std::filesystem::temp_directory_path() / "egowam_fs_test";
  std::filesystem::remove_all(dir);
  std::string target = (dir / "out.txt").string();
  std::string tmp;
  {
    fs::AtomicPath out(target);
    tmp = out.tmp();
    std::ofstream(tmp) << "half";
    EXPECT_TRUE(fs::exists(tmp));
    EXPECT_FALSE(fs::exists(target));
  }  // dropped without commit, as on an exception
  EXPECT_FALSE(fs::exists(tmp));
  EXPECT_FALSE(fs::exists(target));

  fs::write_text_atomic(target, "whole");
  EXPECT_EQ(fs::read_text(target), "whole");
  fs::write_text_atomic(target, "replaced");
  EXPECT_EQ(fs::read_text(target), "replaced");
  std::filesystem::remove_all(dir);
}

TEST(AtomicPath, DirectoriesCommitOverAnOldDirectory) {
  auto dir = std::filesystem::temp_directory_path() / "egowam_fs_dir_test";
  std::filesystem::remove_all(dir);
  std::string target = (dir / "dataset").string();
  for (const char* content : {"first", "second"}) {
    fs::AtomicPath out(target);
    fs::ensure_dir(out.tmp());
    fs::write_text_atomic(fs::join(out.tmp(), "a.txt"), content);
    out.commit();
  }
  EXPECT_EQ(fs::read_text(fs::join(target, "a.txt")), "second");
  // The old folder is gone, and nothing but the folder is left beside it.
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"dataset"});
  std::filesystem::remove_all(dir);
}

// Issue 46: `export-lerobot DS --out DS --overwrite` deleted its source, `--out PARENT` its source
// and siblings. An output that is, lies in or holds an input is refused, through links and `..`.
TEST(CheckOutputApart, AnOutputThatIsInsideOrHoldsAnInputIsRefused) {
  const auto root = std::filesystem::temp_directory_path() / "fs_apart";
  std::filesystem::remove_all(root);
  fs::ensure_dir((root / "data/ds").string());
  std::filesystem::create_directory_symlink(root / "data", root / "link");
  const std::string ds = (root / "data/ds").string();
  auto message = [&](const std::string& out) {
    try {
      fs::check_output_apart(out, ds);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(ds).find("the output is the input"), std::string::npos);
  EXPECT_NE(message(ds + "/").find("the output is the input"), std::string::npos);
  EXPECT_NE(message((root / "link/ds").string()).find("the output is the input"), std::string::npos);
  EXPECT_NE(message((root / "data/x/../ds").string()).find("the output is the input"), std::string::npos);
  EXPECT_NE(message(ds + "/episodes").find("lies inside the input"), std::string::npos);
  EXPECT_NE(message((root / "data").string()).find("holds the input"), std::string::npos);
  EXPECT_EQ(message((root / "data/ds2").string()), "");  // a sibling whose name starts the same
  EXPECT_EQ(message((root / "data/d").string()), "");
  EXPECT_EQ(message((root / "other").string()), "");
  std::filesystem::remove_all(root);
}

TEST(Crc32c, KnownCheckValueAndContinuation) {
  EXPECT_EQ(fs::crc32c("123456789", 9), 0xE3069283u);  // the CRC-32C check value
  EXPECT_EQ(fs::crc32c("", 0), 0u);
  EXPECT_EQ(fs::crc32c("6789", 4, fs::crc32c("12345", 5)), 0xE3069283u);  // in pieces
}

TEST(ReadText, MissingFileNamesThePath) {
  try {
    fs::read_text("/nonexistent/egowam/file.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/egowam/file.yaml"), std::string::npos);
  }
  // Issue 46: a folder where a file is expected read as libstdc++'s "basic_filebuf::underflow".
  const std::string folder = std::filesystem::temp_directory_path().string();
  try {
    fs::read_text(folder);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), folder + ": is a folder, not a file");
  }
}

}  // namespace
}  // namespace egowam
