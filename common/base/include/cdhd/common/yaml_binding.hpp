#pragma once
// One table-driven YAML binding for every config. Each key is written once, with its type,
// its range and its unit; reading checks the node types, the ranges, unknown, duplicate and
// missing keys, and throws ConfigError naming the full field path ("sources[1].gain",
// "frame.max[2]") and the reason. `describe()` prints the same table for docs and --help.
//
//   common::YamlSchema s("loop");
//   s.number("rate_hz", &cfg.rate_hz, {.min = 100, .max = 4000, .unit = "Hz", .optional = true});
//   s.integer("dpk_max_iterations", &cfg.max_it, {.min = 1, .max = 50, .optional = true});
//   s.read_text(text, "master.yaml");  // or s.read(node, origin)
//
// Configure time only (allocates, throws). A failed read may leave some bound targets
// written: read into a fresh config object and discard it on error.

#include <Eigen/Core>
#include <concepts>
#include <cstddef>
#include <functional>
#include <limits>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "cdhd/common/config_error.hpp"

namespace YAML {
class Node;
}

namespace cdhd::common {

/// A real number; `min`/`max` are mandatory (finite, inclusive) and in file units.
struct YamlNumber {
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  std::string unit{};
  bool optional = false;
  std::string doc{};
  bool* present = nullptr;  // set to true when the key is in the file
};
/// An integer; `min`/`max` are mandatory (inclusive) and must fit the bound type.
struct YamlInteger {
  long long min = std::numeric_limits<long long>::max();
  long long max = std::numeric_limits<long long>::min();
  std::string unit{};
  bool optional = false;
  std::string doc{};
  bool* present = nullptr;
};
/// A text; `pattern` is an ECMAScript regular expression the whole text must match.
struct YamlText {
  bool non_empty = true;
  std::string pattern{};
  bool optional = false;
  std::string doc{};
  bool* present = nullptr;
};
/// Options of a boolean, a choice or a section.
struct YamlKey {
  bool optional = false;
  std::string doc{};
  bool* present = nullptr;
};
/// Options of passthrough(): the keys a schema hands on unparsed.
struct YamlPassthrough {
  std::string pattern{};  // ECMAScript regular expression each such key must match ("": any)
  std::string doc{};
};
/// A list of mappings; when present it replaces the bound vector.
struct YamlList {
  std::size_t min_size = 0;
  std::size_t max_size = 64;
  bool optional = false;
  std::string doc{};
  bool* present = nullptr;
};

class YamlSchema {
 public:
  using Number = YamlNumber;
  using Integer = YamlInteger;
  using Text = YamlText;
  using Key = YamlKey;
  using List = YamlList;
  using Passthrough = YamlPassthrough;
  /// Receives one key passthrough() hands on: its name, its unparsed value (a mapping; clone
  /// it to keep it) and its full field path ("device.sim"). May throw ConfigError.
  using PassthroughAccept = std::function<void(const std::string& key, const YAML::Node& value,
                                               const std::string& field)>;

  /// `path` prefixes every field name in errors ("loop" -> "loop.rate_hz"); "" for a root.
  explicit YamlSchema(std::string path = "");
  ~YamlSchema();
  YamlSchema(YamlSchema&&) noexcept;
  YamlSchema& operator=(YamlSchema&&) noexcept;
  YamlSchema(const YamlSchema&) = delete;
  YamlSchema& operator=(const YamlSchema&) = delete;

  // Registration. Targets must outlive the schema; the value a target holds now is the
  // default of an optional key (and is what describe() prints). A bad registration (no
  // range, min > max, unknown default) is a programming error: std::logic_error.
  YamlSchema& number(std::string key, double* out, const Number& o);
  /// A list of exactly out.size() numbers, each in the same range ([x, y, z]).
  YamlSchema& numbers(std::string key, std::span<double> out, const Number& o);
  /// A list of exactly out.size() numbers, element i in per_element[i]'s range and unit.
  YamlSchema& numbers(std::string key, std::span<double> out, std::vector<Number> per_element);
  YamlSchema& vec3(std::string key, Eigen::Vector3d* out, const Number& o) {
    return numbers(std::move(key), std::span<double>(out->data(), 3), o);
  }
  template <std::integral T>
  YamlSchema& integer(std::string key, T* out, const Integer& o);
  YamlSchema& boolean(std::string key, bool* out, const Key& o = {});
  YamlSchema& text(std::string key, std::string* out, const Text& o = {});
  /// One of a fixed set of names, stored as the matching value.
  template <typename T>
  YamlSchema& choice(std::string key, T* out, std::vector<std::pair<std::string, T>> options,
                     const Key& o = {});
  /// A nested mapping; `bind` registers its keys on the sub-schema.
  YamlSchema& section(std::string key, const std::function<void(YamlSchema&)>& bind,
                      const Key& o = {});
  /// A list of mappings; `bind(item_schema, element)` registers the keys of one element.
  /// Each element starts from T{}, so unbound or optional members keep T's defaults.
  template <typename T, typename Bind>
  YamlSchema& list(std::string key, std::vector<T>* out, Bind bind, const List& o = {});

  /// Keys not registered on this mapping are not unknown-key errors but handed on unparsed,
  /// for sections another component parses (device.<backend>). After the registered keys
  /// are read, `accept` is called for each such key in file order. Its value must be a
  /// mapping; a key that is a close misspelling of a registered key (the did-you-mean
  /// distance) is still refused as a typo; duplicate keys stay errors. At most one per
  /// mapping; `name` is its row in describe() ("<backend>").
  YamlSchema& passthrough(std::string name, PassthroughAccept accept, const Passthrough& o = {});

  /// Reads a parsed document (its root mapping). An empty document is an error named `origin`.
  void read(const YAML::Node& root, const std::string& origin = "<yaml>") const;
  /// Parses and reads YAML text; syntax errors and empty text are errors named `origin`.
  void read_text(const std::string& yaml_text, const std::string& origin = "<string>") const;

  /// Markdown table of every key: key, type, range, unit, default, description.
  [[nodiscard]] std::string describe() const;

 private:
  struct Entry;
  struct ListHooks {
    std::function<void(std::size_t)> resize;             // n fresh elements
    std::function<void(YamlSchema&, std::size_t)> bind;  // bind element i
    std::function<void()> commit;                        // move them into the target
    std::shared_ptr<void> keep;  // the element the item schema (describe) is bound to
  };
  YamlSchema& add_integer(std::string key, const Integer& o, long long lo, long long hi,
                          long long current, std::function<void(long long)> store);
  YamlSchema& add_choice(std::string key, std::vector<std::string> names, int current,
                         std::function<void(int)> store, const Key& o);
  YamlSchema& add_list(std::string key, YamlSchema item, std::size_t current, ListHooks hooks,
                       const List& o);
  template <typename O>
  static std::unique_ptr<Entry> make_entry(std::string key, std::string type, const O& o,
                                           std::string def);
  void read_map(const YAML::Node& node, const std::string& path) const;
  void describe_into(const std::string& prefix, std::vector<std::vector<std::string>>& rows) const;

  std::string path_;
  std::vector<std::unique_ptr<Entry>> entries_;
};

template <std::integral T>
YamlSchema& YamlSchema::integer(std::string key, T* out, const Integer& o) {
  constexpr long long lo = std::numeric_limits<T>::min();
  constexpr long long hi =
      static_cast<unsigned long long>(std::numeric_limits<T>::max()) >
              static_cast<unsigned long long>(std::numeric_limits<long long>::max())
          ? std::numeric_limits<long long>::max()
          : static_cast<long long>(std::numeric_limits<T>::max());
  return add_integer(std::move(key), o, lo, hi, static_cast<long long>(*out),
                     [out](long long v) { *out = static_cast<T>(v); });
}

template <typename T>
YamlSchema& YamlSchema::choice(std::string key, T* out,
                               std::vector<std::pair<std::string, T>> options, const Key& o) {
  std::vector<std::string> names;
  int current = -1;
  for (std::size_t i = 0; i < options.size(); ++i) {
    names.push_back(options[i].first);
    if (current < 0 && options[i].second == *out) current = static_cast<int>(i);
  }
  auto values = std::make_shared<std::vector<std::pair<std::string, T>>>(std::move(options));
  return add_choice(
      std::move(key), std::move(names), current,
      [out, values](int i) { *out = (*values)[static_cast<std::size_t>(i)].second; }, o);
}

template <typename T, typename Bind>
YamlSchema& YamlSchema::list(std::string key, std::vector<T>* out, Bind bind, const List& o) {
  auto prototype = std::make_shared<T>();
  YamlSchema item;
  bind(item, *prototype);
  auto items = std::make_shared<std::vector<T>>();
  ListHooks hooks{
      [items](std::size_t n) { items->assign(n, T{}); },
      [items, bind](YamlSchema& s, std::size_t i) { bind(s, (*items)[i]); },
      [items, out] { *out = std::move(*items); },
      prototype,
  };
  return add_list(std::move(key), std::move(item), out->size(), std::move(hooks), o);
}

}  // namespace cdhd::common
