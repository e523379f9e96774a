#include "egowam/data/relabel.h"

#include <gtest/gtest.h>

#include <filesystem>

#include <unistd.h>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"

namespace egowam::data {
namespace {

namespace stdfs = std::filesystem;

TEST(Relabel, SameEpisodesUnderAnotherEmbodimentName) {
  const std::string root = (stdfs::temp_directory_path() / ("egowam_relabel_" + std::to_string(getpid()))).string();
  stdfs::remove_all(root);
  SyntheticOptions options;
  options.length = 6;
  options.height = options.width = 16;
  write_synthetic_dataset(fs::join(root, "src"), 3, 0, 7, options, false, /*val_fraction=*/0.34);
  RelabelOptions o;
  o.embodiment = "relabel";
  EXPECT_EQ(relabel_dataset(fs::join(root, "src"), fs::join(root, "dst"), o), 3);

  const io::Dataset src = io::Dataset::open(fs::join(root, "src")), dst = io::Dataset::open(fs::join(root, "dst"));
  EXPECT_EQ(dst.embodiments(), std::vector<std::string>{"relabel"});
  ASSERT_EQ(dst.size(), src.size());
  for (int64_t i = 0; i < src.size(); ++i) {
    const auto& a = src.episodes()[i];
    const auto& b = dst.episodes()[i];
    EXPECT_EQ(b.split, a.split);
    EXPECT_EQ(b.length, a.length);
    const Episode ea = io::read_episode(a.path), eb = io::read_episode(b.path);
    EXPECT_EQ(eb.meta.embodiment, "relabel");
    EXPECT_EQ(ea.meta.embodiment, "robot");
    EXPECT_EQ(eb.t_ns, ea.t_ns);
    EXPECT_EQ(eb.gripper, ea.gripper);
    EXPECT_EQ(eb.cameras.at("ego").rgb, ea.cameras.at("ego").rgb);
    ASSERT_EQ(eb.T_world_ee_right.size(), ea.T_world_ee_right.size());
    for (size_t t = 0; t < ea.T_world_ee_right.size(); ++t) EXPECT_EQ(eb.T_world_ee_right[t], ea.T_world_ee_right[t]);
  }
  EXPECT_GT(dst.episodes_of("relabel", "val").size(), 0u);

  // A name the source already uses, and an existing destination without overwrite, are errors
  // that leave the destination as it was.
  o.embodiment = "robot";
  EXPECT_THROW(relabel_dataset(fs::join(root, "src"), fs::join(root, "other"), o), Error);
  EXPECT_FALSE(fs::exists(fs::join(root, "other")));
  o.embodiment = "relabel";
  EXPECT_THROW(relabel_dataset(fs::join(root, "src"), fs::join(root, "dst"), o), Error);
  EXPECT_EQ(io::Dataset::open(fs::join(root, "dst")).size(), 3);
  o.overwrite = true;
  EXPECT_EQ(relabel_dataset(fs::join(root, "src"), fs::join(root, "dst"), o), 3);
  // Issue 46's rule: never onto, into or around the source, even with --overwrite (it would
  // delete what it reads); the source stays whole.
  for (const std::string& out : {fs::join(root, "src"), fs::join(root, "src/sub"), root, fs::join(root, "src/../src")})
    EXPECT_THROW(relabel_dataset(fs::join(root, "src"), out, o), Error) << out;
  EXPECT_EQ(io::Dataset::open(fs::join(root, "src")).size(), 3);
  stdfs::remove_all(root);
}

}  // namespace
}  // namespace egowam::data
