// libFuzzer harness over the YAML config loader (core/config.h); see run_fuzz.sh.
//
// Input: the first line is a dotted override `key=value`; the rest is YAML. If the rest
// contains a line `%%`, what follows it is a second file. Each execution
//   1. parses the YAML with Config::from_string (used by tests only) and reads keys back
//      (get<T> of several types, has, sub, dump), checking that dump() parses again;
//   2. writes the YAML to <tmp>/a.cfg and the second part to <tmp>/b.cfg and, from <tmp> as
//      the working directory, loads the path `a.cfg` with EGOWAM_CONFIG_DIR=<tmp>/configs
//      (a copy, made once, of the folder $FUZZ_CONFIG_PRESETS: run_fuzz.sh gives the tiny
//      presets of seeds/presets/), so `defaults: [b.cfg]`, `[a.cfg]` (a cycle) and presets
//      (`[base]`, `[train/tiny]`) all resolve. The fuzzed files are
//      not *.yaml inside the config folder, so they never join the known-key schema
//      (core/config_schema.h scans config_dir()). A config that loads gets the override
//      (apply_override, as the binary applies command-line overrides to a loaded preset),
//      then the reads of 1.
// Where the tree has the strict known-key check, inputs of size 8n+1 run with unknown keys
// allowed (warnings, silenced), the others with unknown keys as errors. (Each unknown key
// costs a closest-key search over the whole schema, ~1.5-3 ms under ASan, which bounds the
// execution rate; the allowed mode searches for every unknown key, so it is the rarer one.)
//
// Scratch files live under $FUZZ_TMPDIR (default /dev/shm).
//
// Expected outcomes: success, or an egowam::Error (UsageError included), which is how the
// library reports bad input (error.h: the message names file, key and value). A finding:
// a crash, a sanitizer report, a leak, a timeout, or any other exception escaping the public
// API (YAML::Exception, std::exception, ...), which the binary would print without the file
// and key — the harness aborts on it, naming its type and message, so libFuzzer saves it.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <typeinfo>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "fuzz_common.h"
#include "egowam/core/log.h"
#if __has_include("egowam/core/config_schema.h")
#include "egowam/core/config_schema.h"
#define FUZZ_HAVE_SCHEMA 1
#endif

namespace {
using fuzz::finding;
using fuzz::guarded;
using fuzz::scratch_dir;

std::string g_dir;

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
}

void read_back(const egowam::Config& config, const std::string& key) {
  guarded("has", [&] { (void)config.has(key); });
  guarded("get<string>", [&] { (void)config.get<std::string>(key); });
  guarded("get<double>", [&] { (void)config.get<double>(key); });
  guarded("get<int64>", [&] { (void)config.get<int64_t>(key); });
  guarded("get<int>", [&] { (void)config.get<int>(key, 7); });
  guarded("get<bool>", [&] { (void)config.get<bool>(key); });
  guarded("get<vector<string>>", [&] { (void)config.get<std::vector<std::string>>(key); });
  guarded("get<vector<double>>", [&] { (void)config.get<std::vector<double>>(key); });
  guarded("sub", [&] {
    egowam::Config sub = config.sub(key);
    (void)sub.dump();
  });
}

void exercise(egowam::Config& config, const std::string& override_line, bool with_override) {
  if (with_override) guarded("apply_override", [&] { config.apply_override(override_line); });
  const auto eq = override_line.find('=');
  const std::string key = override_line.substr(0, eq == std::string::npos ? override_line.size() : eq);
  for (const std::string& k : {key, std::string("train.steps"), std::string("model.trunk.width")})
    read_back(config, k);
  guarded("set", [&] { config.set("fuzz.x", 1.5); });
  std::string text;
  guarded("dump", [&] { text = config.dump(); });
  // What dump() writes (RUN/config.yaml, read again by --resume) must parse again. Every
  // key name was checked on the way in (config_schema.h: key_name_problem), so none needs
  // escapes that would push it past yaml-cpp's 1024-character implicit-key limit.
  try {
    (void)egowam::Config::from_string(text, "dumped.yaml");
  } catch (const egowam::Error& e) {
    std::fprintf(stderr, "fuzz_config: the dump of a parsed config does not parse again: %s\n---\n%s---\n",
                 e.what(), text.c_str());
    std::abort();
  } catch (const std::exception& e) {
    finding("from_string(dump)", &e);
  }
  // Copies are deep (config.h): setting a key in a copy leaves the original alone.
  guarded("copy", [&] {
    const bool had = config.has("fuzz.y");
    egowam::Config copy = config;
    copy.set("fuzz.y", 2);
    if (!had && config.has("fuzz.y")) {
      std::fprintf(stderr, "fuzz_config: setting a key in a copy changed the original\n");
      std::abort();
    }
  });
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  egowam::set_log_level(egowam::LogLevel::kError);  // overrides of unknown keys warn
  g_dir = scratch_dir() + "/fuzz_config." + std::to_string(getpid());
  std::filesystem::remove_all(g_dir);
  std::filesystem::create_directories(g_dir + "/configs");
  // Presets that a fuzzed file's `defaults:` can name.
  const char* source = std::getenv("FUZZ_CONFIG_PRESETS");
  if (source && std::filesystem::is_directory(source))
    std::filesystem::copy(source, g_dir + "/configs", std::filesystem::copy_options::recursive);
  setenv("EGOWAM_CONFIG_DIR", (g_dir + "/configs").c_str(), 1);
  // `defaults: [b.cfg]` is a path relative to the working directory: give libFuzzer the
  // corpus and artifact prefix as absolute paths (run_fuzz.sh does).
  if (chdir(g_dir.c_str()) != 0) std::abort();
  std::atexit([] { std::filesystem::remove_all(g_dir); });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
#ifdef FUZZ_HAVE_SCHEMA
  egowam::set_allow_unknown_keys(size % 8 == 1);
#endif
  const auto nl = input.find('\n');
  const std::string override_line = nl == std::string::npos ? input : input.substr(0, nl);
  const std::string rest = nl == std::string::npos ? std::string() : input.substr(nl + 1);
  std::string first = rest, second;
  const auto cut = rest.find("\n%%\n");
  if (cut != std::string::npos) {
    first = rest.substr(0, cut + 1);
    second = rest.substr(cut + 4);
  }

  egowam::Config parsed;
  // from_string accepts any YAML document, also a scalar or a list at the top level (load()
  // requires a map); setting a key in such a config throws YAML::BadSubscript, a finding
  // reported once (bench/RESULTS.md, fuzzing). Only map roots go on, as load() would give.
  if (guarded("from_string", [&] { parsed = egowam::Config::from_string(first, "fuzz.yaml"); }) &&
      parsed.root().IsMap())
    exercise(parsed, override_line, false);

  write_file(g_dir + "/a.cfg", first);
  write_file(g_dir + "/b.cfg", second);
  egowam::Config loaded;
  if (guarded("load", [&] { loaded = egowam::Config::load("a.cfg"); })) exercise(loaded, override_line, true);
  guarded("load(b)", [&] { (void)egowam::Config::load("b.cfg"); });
  return 0;
}
