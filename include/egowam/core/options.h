#pragma once
// Option tables: each setting written once. An area's Options (or Spec) struct holds the
// defaults in its member initialisers; its table binds each config key to one member, with
// the bound the value must satisfy and one doc line. The table reads a Config into the struct
// (an absent key keeps the default; a bad value throws naming the file, key and value), and
// every table registers its rows, so that
//   - the config schema knows its keys (config_schema.h),
//   - `egowam config --doc` prints key, type, default, bound and doc of every setting,
//   - a run recorded before a key existed is not stale because the key now appears with its
//     default (run/provenance.h: config_differences).
// Torch-free.
#include <cstdint>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/core/error.h"

namespace egowam::options {

/// A bound a value must satisfy. `text` completes "must be ..." ("> 0", "in [0, 1)",
/// "resnet | dino"); an empty bound accepts anything of the right type.
struct Bound {
  std::string text;
  std::function<bool(double)> number;  // numeric values (and list elements)
  std::vector<std::string> choices;    // string values
};

Bound positive();                                 // > 0
Bound at_least(double low);                       // >= low
Bound in_closed(double low, double high);         // in [low, high]
Bound in_half_open(double low, double high);      // in [low, high)
Bound in_open(double low, double high);           // in (low, high)
Bound one_of(std::vector<std::string> choices);   // a | b | c
Bound one_of_numbers(std::vector<double> values);  // 1 | 2

/// One documented setting.
struct OptionDoc {
  std::string key, type, default_value, bound, doc;
};

/// One registered row: its documentation and whether a YAML value equals its default.
struct OptionRow {
  OptionDoc doc;
  std::function<bool(const YAML::Node&)> is_default;
};

/// Registers rows (each table once, when built); a key registered before keeps its row.
void register_rows(const std::vector<OptionRow>& rows);
/// Every registered row, sorted by key.
std::vector<OptionDoc> registered_options();
/// True when `key` is a registered row's key.
bool is_registered(const std::string& key);
/// True when `key` is registered and `value` (a YAML scalar or list) equals its default.
bool is_default_value(const std::string& key, const YAML::Node& value);
/// The rows as a Markdown table (`egowam config --doc`), those under `prefix` only when given.
std::string format_options(const std::string& prefix = "");

namespace detail {
template <typename V>
std::string type_name() {
  if constexpr (std::is_same_v<V, bool>) return "bool";
  else if constexpr (std::is_integral_v<V>) return "int";
  else if constexpr (std::is_floating_point_v<V>) return "float";
  else if constexpr (std::is_same_v<V, std::string>) return "string";
  else return "list of " + type_name<typename V::value_type>();
}

template <typename V>
std::string text(const V& v) {
  if constexpr (std::is_same_v<V, bool>) return v ? "true" : "false";
  else if constexpr (std::is_same_v<V, std::string>) return v.empty() ? "\"\"" : v;
  else if constexpr (std::is_arithmetic_v<V>) {
    std::ostringstream out;
    out << v;
    return out.str();
  } else {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + text(v[i]);
    return s + "]";
  }
}

template <typename V>
bool within(const Bound& b, const V& v) {
  if constexpr (std::is_same_v<V, bool>) return true;
  else if constexpr (std::is_same_v<V, std::string>) {
    if (b.choices.empty()) return true;
    for (const auto& c : b.choices)
      if (c == v) return true;
    return false;
  } else if constexpr (std::is_arithmetic_v<V>) {
    return !b.number || b.number(static_cast<double>(v));
  } else {
    for (const auto& x : v)
      if (!within(b, x)) return false;
    return true;
  }
}
}  // namespace detail

/// The settings of one struct T. Rows are added once (a function-local static table), read
/// many times. A key may hold one `*`: the name of an entry of a map the user names
/// (`model.embodiments.*.wrist_cameras`), given to read() and check_bounds().
template <typename T>
class Table {
 public:
  /// Binds `key` (full dotted key) to `member`; its default is T{}'s value of it.
  template <typename V>
  Table& add(std::string key, V T::*member, std::string doc, Bound bound = {}) {
    return row(std::move(key), member, std::move(doc), std::move(bound), false);
  }
  /// As add(), for a key every config must set (no default).
  template <typename V>
  Table& require(std::string key, V T::*member, std::string doc, Bound bound = {}) {
    return row(std::move(key), member, std::move(doc), std::move(bound), true);
  }

  /// Reads every row's key present in `config` into `out` (the others keep their values),
  /// then checks every row's bound; `name` fills the keys' `*`.
  void read(const Config& config, T& out, const std::string& name = "") const {
    for (const auto& row : rows_) row.read(config, full_key(row, name), out);
    check_bounds(out, config.source(), name);
  }
  /// T{} with every present key read.
  T read(const Config& config) const {
    T out{};
    read(config, out);
    return out;
  }
  /// Throws naming `source`, the key and the value for a member outside its row's bound.
  void check_bounds(const T& t, const std::string& source, const std::string& name = "") const {
    for (const auto& row : rows_) row.check(t, full_key(row, name), source);
  }
  std::vector<OptionDoc> docs() const {
    std::vector<OptionDoc> out;
    for (const auto& row : rows_) out.push_back(row.entry.doc);
    return out;
  }
  /// Registers the rows with the process-wide list and returns the table: the last call of
  /// the function-local static that builds it.
  Table registered() const {
    std::vector<OptionRow> rows;
    for (const auto& row : rows_) rows.push_back(row.entry);
    register_rows(rows);
    return *this;
  }

 private:
  template <typename V>
  Table& row(std::string key, V T::*member, std::string doc, Bound bound, bool required) {
    const T defaults{};
    const V fallback = defaults.*member;
    Row row;
    row.read = [member, required](const Config& config, const std::string& full, T& out) {
      if (required || config.has(full)) out.*member = config.get<V>(full);
    };
    row.check = [member, bound](const T& t, const std::string& full, const std::string& source) {
      egowam::check(detail::within(bound, t.*member), source, ": config key '", full, "' = ", detail::text(t.*member),
            " must be ", bound.text);
    };
    row.entry.doc = {std::move(key), detail::type_name<V>(),
                     required ? std::string("(required)") : detail::text(fallback), bound.text, std::move(doc)};
    row.entry.is_default = [fallback](const YAML::Node& node) {
      try {
        return node.as<V>() == fallback;
      } catch (const YAML::Exception&) {
        return false;
      }
    };
    rows_.push_back(std::move(row));
    return *this;
  }
  struct Row {
    std::function<void(const Config&, const std::string&, T&)> read;
    std::function<void(const T&, const std::string&, const std::string&)> check;
    OptionRow entry;
  };
  static std::string full_key(const Row& row, const std::string& name) {
    std::string key = row.entry.doc.key;
    const size_t star = key.find('*');
    if (star != std::string::npos) key.replace(star, 1, name);
    return key;
  }
  std::vector<Row> rows_;
};

/// Registers a table when its translation unit starts: `EGOWAM_OPTIONS(vision_table);` after
/// the function that builds it, so `egowam config --doc` and the schema see it before main.
#define EGOWAM_OPTIONS(table_fn) \
  [[maybe_unused]] static const bool egowam_options_##table_fn = (table_fn(), true)

}  // namespace egowam::options
