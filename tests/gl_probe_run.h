#pragma once
// Running tests/sim/gl_probe.cpp (EGOWAM_GL_PROBE): one render of the default scene's ego camera
// at 96x96 on this thread and one on a second thread, in a process of its own (the GL platform
// is chosen once per process). Used by the GL platform and LLVM binding tests.
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "shell.h"

namespace egowam::testing {

struct GlProbe {
  static constexpr size_t kImageBytes = 96 * 96 * 3;
  int rc = -1;
  std::string output;                        // stdout and stderr
  std::string platform;                      // the first line: sim::render_platform()
  std::vector<unsigned char> first, second;  // the two renders; empty unless both came back
};

/// Runs the probe with `environment` (e.g. "EGOWAM_GL=egl") before it.
inline GlProbe run_gl_probe(const std::string& environment) {
  static int calls = 0;  // one file per probe and process (ctest runs the GL tests side by side)
  const std::string path =
      ::testing::TempDir() + "gl_probe_" + std::to_string(getpid()) + "_" + std::to_string(calls++) + ".rgb";
  GlProbe p;
  auto [rc, text] = run_command(environment + " " + EGOWAM_GL_PROBE + " " + path);
  p.rc = rc;
  p.output = text;
  p.platform = text.substr(0, text.find('\n'));
  std::ifstream in(path, std::ios::binary);
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() == 2 * GlProbe::kImageBytes) {
    p.first.assign(bytes.begin(), bytes.begin() + GlProbe::kImageBytes);
    p.second.assign(bytes.begin() + GlProbe::kImageBytes, bytes.end());
  }
  std::remove(path.c_str());
  return p;
}

}  // namespace egowam::testing
