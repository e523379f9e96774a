#pragma once
// Stale temporaries: what a killed process leaves behind. Every egowam output is first
// written under a temporary sibling name, `<final>.tmp-<pid>-<n>` (core/fs.h AtomicPath; a
// video or picture may add its extension: `<final>.tmp-<pid>-<n>.mp4`), and renamed when
// complete, so a process killed mid-write leaves such a file or folder behind for good.
// collect, prepare and the importers remove the stale ones of the folders they write at
// their start. A temporary is stale when the process that wrote it is gone: no process has
// the pid in its name, or the process with that pid started after the temporary was last
// modified (the pid was reused, e.g. by a new container). A temporary of a live writer is
// never removed, so two runs may share a parent folder.
#include <string>
#include <vector>

namespace egowam::io {

/// True when the file or folder at `path` is an egowam temporary (its name holds
/// `.tmp-<pid>-<n>`) whose writer is gone.
bool is_stale_temporary(const std::string& path);

/// Removes the stale temporaries directly in `dir` (not below) whose name starts with
/// `prefix` (empty: every name); logs each. Returns the paths removed. A missing `dir` is
/// not an error; one that cannot be removed is an egowam::Error naming it.
std::vector<std::string> remove_stale_temporaries(const std::string& dir, const std::string& prefix = "");

/// The stale siblings of `path` (its temporaries: `<path>.tmp-...` in its parent folder).
std::vector<std::string> remove_stale_siblings(const std::string& path);

}  // namespace egowam::io
