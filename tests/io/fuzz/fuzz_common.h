#pragma once
// What the libFuzzer harnesses share: their scratch folder and the rule that an
// egowam::Error is a clean rejection while any other exception escaping is a finding.
#include <errno.h>  // program_invocation_short_name (GNU)

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <typeinfo>

#include "egowam/core/error.h"

namespace fuzz {

// Scratch files go to $FUZZ_TMPDIR, else /dev/shm (no disk I/O per execution), else /tmp.
inline std::string scratch_dir() {
  if (const char* dir = std::getenv("FUZZ_TMPDIR")) return dir;
  return std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
}

[[noreturn]] inline void finding(const char* where, const std::exception* e) {
  std::fprintf(stderr, "%s: %s: exception other than egowam::Error escaped: %s: %s\n", program_invocation_short_name,
               where, e ? typeid(*e).name() : "(not a std::exception)", e ? e->what() : "");
  std::abort();
}

// Runs `body`; egowam::Error is an expected outcome (false), anything else a finding.
template <typename F>
bool guarded(const char* where, F&& body) {
  try {
    body();
    return true;
  } catch (const egowam::Error&) {
    return false;
  } catch (const std::exception& e) {
    finding(where, &e);
  } catch (...) {
    finding(where, nullptr);
  }
}

}  // namespace fuzz
