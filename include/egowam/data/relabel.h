#pragma once
// Relabelling a dataset as another embodiment: the same episodes (images, poses, grippers,
// tracks, splits) with `embodiment` changed in every episode file and in the manifest. The
// study's `relabel` control co-trains robot episodes relabelled this way as a second
// embodiment with its own stems and normaliser: co-training with zero embodiment gap, which
// must not hurt if the co-training machinery is right.
#include <cstdint>
#include <string>

namespace egowam::data {

struct RelabelOptions {
  /// The embodiment name to write; must differ from every name in the source.
  std::string embodiment;
  /// Replace an existing dataset at the destination.
  bool overwrite = false;
  /// Deflate level for images (io::WriteOptions).
  int compression = 4;
};

/// Writes the dataset folder `src` relabelled into `dst` (manifest last, atomically; a killed
/// run leaves no manifest). Returns the number of episodes written. Throws naming the folder
/// when `src` is not a dataset, names the embodiment already, or `dst` holds a dataset and
/// overwrite is off.
int64_t relabel_dataset(const std::string& src, const std::string& dst, const RelabelOptions& options);

}  // namespace egowam::data
