#pragma once
// The training tests' dataset: 3 robot + 3 human synthetic episodes of 40 frames with 48 3D
// tracks, all in the train split, under a per-process folder (CTest runs a suite's tests in
// parallel processes).
#include <unistd.h>

#include <filesystem>
#include <string>

#include "egowam/core/fs.h"
#include "egowam/data/synthetic.h"

namespace egowam::testing {

/// Writes the dataset to <root>/data, root = <tmp>/<prefix>_<pid> (emptied first); returns root.
inline std::string write_tiny_training_dataset(const std::string& prefix) {
  const std::string root = (std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(getpid()))).string();
  std::filesystem::remove_all(root);
  data::SyntheticOptions options;
  options.length = 40;
  options.num_tracks = 48;
  data::write_synthetic_dataset(fs::join(root, "data"), 3, 3, /*seed=*/7, options, false, /*val_fraction=*/0.0);
  return root;
}

}  // namespace egowam::testing
