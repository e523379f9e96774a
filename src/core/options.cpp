#include "egowam/core/options.h"

#include <algorithm>
#include <map>
#include <mutex>

namespace egowam::options {
namespace {

std::string number_text(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

struct Registry {
  std::mutex mutex;
  std::map<std::string, OptionRow> rows;  // by key
};

Registry& registry() {
  static Registry instance;
  return instance;
}

// The registered row of `key`: its own, or one whose `*` component stands for the key's.
const OptionRow* find_row(const Registry& r, const std::string& key) {
  auto it = r.rows.find(key);
  if (it != r.rows.end()) return &it->second;
  for (const auto& [pattern, row] : r.rows) {
    const size_t star = pattern.find('*');
    if (star == std::string::npos || key.size() < pattern.size() - 1) continue;
    if (key.compare(0, star, pattern, 0, star) != 0) continue;
    const std::string tail = pattern.substr(star + 1);
    const size_t end = key.find('.', star);
    if (end != std::string::npos && end > star && key.substr(end) == tail) return &row;
  }
  return nullptr;
}

// Text inside a Markdown table cell: its pipes escaped.
std::string cell(const std::string& text) {
  std::string out;
  for (char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

}  // namespace

Bound positive() { return {"positive", [](double v) { return v > 0; }, {}}; }

Bound at_least(double low) { return {">= " + number_text(low), [low](double v) { return v >= low; }, {}}; }

Bound in_closed(double low, double high) {
  return {"in [" + number_text(low) + ", " + number_text(high) + "]",
          [low, high](double v) { return v >= low && v <= high; }, {}};
}

Bound in_half_open(double low, double high) {
  return {"in [" + number_text(low) + ", " + number_text(high) + ")",
          [low, high](double v) { return v >= low && v < high; }, {}};
}

Bound in_open(double low, double high) {
  return {"in (" + number_text(low) + ", " + number_text(high) + ")",
          [low, high](double v) { return v > low && v < high; }, {}};
}

Bound one_of(std::vector<std::string> choices) {
  std::string text;
  for (const auto& c : choices) text += (text.empty() ? "" : " | ") + c;
  return {text, {}, std::move(choices)};
}

Bound one_of_numbers(std::vector<double> values) {
  std::string text;
  for (double v : values) text += (text.empty() ? "" : " | ") + number_text(v);
  return {text, [values](double v) { return std::find(values.begin(), values.end(), v) != values.end(); }, {}};
}

void register_rows(const std::vector<OptionRow>& rows) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const auto& row : rows) {
    r.rows.emplace(row.doc.key, row);
  }
}

std::vector<OptionDoc> registered_options() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<OptionDoc> out;
  for (const auto& [key, row] : r.rows) out.push_back(row.doc);
  return out;
}

bool is_registered(const std::string& key) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return find_row(r, key) != nullptr;
}


bool is_default_value(const std::string& key, const YAML::Node& value) {
  Registry& r = registry();
  std::function<bool(const YAML::Node&)> test;
  {
    std::lock_guard<std::mutex> lock(r.mutex);
    const OptionRow* row = find_row(r, key);
    if (!row) return false;
    test = row->is_default;
  }
  return test(value);
}

std::string format_options(const std::string& prefix) {
  std::ostringstream out;
  out << "| key | type | default | bound | what it sets |\n|---|---|---|---|---|\n";
  size_t n = 0;
  for (const auto& d : registered_options()) {
    if (!prefix.empty() && d.key != prefix && d.key.rfind(prefix + ".", 0) != 0) continue;
    out << "| `" << d.key << "` | " << d.type << " | " << cell(d.default_value) << " | " << cell(d.bound) << " | "
        << cell(d.doc) << " |\n";
    ++n;
  }
  check(n > 0, "no config key starts with '", prefix, "'");
  return out.str();
}

}  // namespace egowam::options
