#include "egowam/targets/target_kind.h"

#include <algorithm>
#include <sstream>

#include "egowam/core/error.h"

namespace egowam::targets {
namespace {

std::string known_kinds() {
  std::string known;
  for (const auto& k : target_kind_registry()) known += (known.empty() ? "" : ", ") + k.name;
  return known;
}

}  // namespace

const std::vector<TargetKind>& target_kind_registry() {
  // One line per kind; each is defined in its own src/targets/kinds/<kind>_target.cpp.
  static const std::vector<TargetKind> kinds = {
      flow3d_target_kind(),
      flow2d_target_kind(),
      dino_target_kind(),
      pixel_target_kind(),
  };
  return kinds;
}

std::vector<std::string> target_kinds() {
  std::vector<std::string> names;
  for (const auto& k : target_kind_registry()) names.push_back(k.name);
  return names;
}

const TargetKind& target_kind(const std::string& name) {
  for (const auto& k : target_kind_registry())
    if (k.name == name) return k;
  fail("unknown target kind '", name, "' (expected ", known_kinds(), ")");
}

std::vector<std::string> parse_target_kinds(const std::string& list) {
  std::vector<std::string> kinds;
  std::stringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item.empty()) continue;
    const auto all = target_kinds();
    if (std::find(all.begin(), all.end(), item) == all.end())
      fail_usage("--targets: unknown target kind '", item, "' (expected ", known_kinds(), ")");
    if (std::find(kinds.begin(), kinds.end(), item) == kinds.end()) kinds.push_back(item);
  }
  if (kinds.empty()) fail_usage("--targets: no target kind given (expected a list of ", known_kinds(), ")");
  return kinds;
}

std::unique_ptr<TargetComputer> make_target_computer(const std::string& kind, const Config& config) {
  return target_kind(kind).computer(config);
}

}  // namespace egowam::targets
