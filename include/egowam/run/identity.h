#pragma once
// Artifact identity: the one module that hashes what the project reuses or compares, so every
// record (a run's provenance, an evaluation's summary, a target cache's version, a policy
// server's metadata) names its inputs the same way. The byte hash itself is core/fs.h's
// hash_hex (64-bit FNV-1a, hex); what is hashed for each kind of artifact is decided here:
//   file        its bytes (large files memoised by device, inode, size and times)
//   dataset     its manifest's episode list, each episode file's content, its collect.json
//               (timings left out)
//   checkpoint  weights.safetensors, "+" ema.safetensors where the folder has one
//   folder      every regular file below it: relative path and content (an import's input)
// Torch-free.
#include <string>

namespace egowam::run {

/// The code version every record carries (the project version).
std::string code_version();

/// A dataset folder's fingerprint: its manifest's episode list, its collect/import
/// settings (collect.json, timings left out) and every episode file's content hash ("" for a
/// missing file), hashed (hex). A same-size edit of any episode changes it.
std::string dataset_fingerprint(const std::string& dir);

/// A file's content hash (hex), "" when the file is absent.
std::string file_fingerprint(const std::string& path);
/// The same, throwing naming the file when it is absent (an encoder's weights, a cache input).
std::string file_hash(const std::string& path);

/// A folder's content hash (hex): every regular file below it, by relative path and bytes, so a
/// same-size edit of any file changes it (issue 46: a name-and-size fingerprint kept an episode
/// whose timestamps had moved). Throws naming the folder when it is not one.
std::string folder_fingerprint(const std::string& dir);

/// A checkpoint folder's weights hash: weights.safetensors, "+" the EMA weights' hash when the
/// folder has them (model/checkpoint.h). Throws naming the file when the weights are missing.
std::string checkpoint_fingerprint(const std::string& checkpoint_dir);

}  // namespace egowam::run
