#include "cdhd/common/yaml_binding.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <regex>
#include <sstream>

#include "cdhd/common/nearest_name.hpp"

namespace cdhd::common {

// The std::logic_error throws below reject a schema declared wrongly by the stack's own code
// (an empty key, a range min > max, a second passthrough): a bug of the declaring code, found by
// the first test that builds the schema, never by a user's file. A user's file gets ConfigError.

struct YamlSchema::Entry {
  std::string key;
  std::string type;   // "number", "number[3]", "integer", "boolean", "text", "choice", ...
  std::string range;  // human-readable admissible values
  std::string unit;
  std::string def;  // the default of an optional key, as text
  std::string doc;
  bool optional = false;
  bool* present = nullptr;
  std::function<void(const YAML::Node&, const std::string& field)> read;
  std::unique_ptr<YamlSchema> child;  // section keys, or the keys of one list element
  bool is_list = false;
  // passthrough(): every key not registered goes to `pass` (this entry has no key of its own).
  PassthroughAccept pass;
  std::shared_ptr<std::regex> pass_pattern;
  std::string pass_pattern_text;
};

namespace {

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string fmt(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return {buf, r.ptr};
}

std::string range_text(double lo, double hi) {
  return "[" + fmt(lo) + ", " + fmt(hi) + "]";
}

std::string with_unit(const std::string& text, const std::string& unit) {
  return unit.empty() ? text : text + " " + unit;
}

/// What a node is, for "expected X, not <this>" messages.
std::string what_is(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Sequence:
      return n.size() == 1 ? "a list of 1 entry"
                           : "a list of " + std::to_string(n.size()) + " entries";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Scalar: {
      std::string s = n.Scalar();
      if (s.size() > 40) s = s.substr(0, 37) + "...";
      return n.Tag() == "!" ? "the quoted text \"" + s + "\"" : s;
    }
    default:
      return "an empty value";
  }
}

int line_of(const YAML::Node& n) {
  return n.Mark().line + 1;
}

/// " (did you mean 'x'?)" for the closest name within 1 edit (2 for a name of 6 characters or
/// more), else "".
std::string did_you_mean(const std::string& got, const std::vector<std::string>& names) {
  const std::size_t allowed = std::max<std::size_t>(1, std::min<std::size_t>(2, got.size() / 3));
  const std::string near = nearest_within(got, names, allowed);
  return near.empty() ? "" : " (did you mean '" + near + "'?)";
}

/// A plain YAML number (YAML 1.2 core: decimal, exponent, .inf, .nan). Quoted text is not.
bool parse_number(const YAML::Node& n, double& v) {
  if (!n.IsScalar() || n.Tag() == "!") return false;
  std::string s = n.Scalar();
  std::string body = s;
  bool negative = false;
  if (!body.empty() && (body[0] == '+' || body[0] == '-')) {
    negative = body[0] == '-';
    body.erase(0, 1);
  }
  if (body == ".inf" || body == ".Inf" || body == ".INF") {
    v = negative ? -std::numeric_limits<double>::infinity()
                 : std::numeric_limits<double>::infinity();
    return true;
  }
  if (body == ".nan" || body == ".NaN" || body == ".NAN") {
    v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (body.empty() || !(std::isdigit(static_cast<unsigned char>(body[0])) || body[0] == '.'))
    return false;  // also rejects "inf", "nan", "0x..." spelled without digits first
  const char* end = body.data() + body.size();
  const auto r = std::from_chars(body.data(), end, v, std::chars_format::general);
  if (r.ec == std::errc::result_out_of_range) {
    v = std::numeric_limits<double>::infinity();
  } else if (r.ec != std::errc() || r.ptr != end) {
    return false;
  }
  if (negative) v = -v;
  return true;
}

enum class IntParse { kOk, kNotInteger, kOverflow };

IntParse parse_integer(const YAML::Node& n, long long& v) {
  if (!n.IsScalar() || n.Tag() == "!") return IntParse::kNotInteger;
  std::string s = n.Scalar();
  const bool plus = !s.empty() && s[0] == '+';
  if (plus) s.erase(0, 1);
  if (s.empty() || s[0] == '+' || (plus && s[0] == '-')) return IntParse::kNotInteger;
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, v);
  if (r.ptr != end || (r.ec != std::errc() && r.ec != std::errc::result_out_of_range))
    return IntParse::kNotInteger;
  return r.ec == std::errc::result_out_of_range ? IntParse::kOverflow : IntParse::kOk;
}

/// Value of a number key in file units; throws ConfigError naming `field`.
double read_number(const YAML::Node& n, const std::string& field, const YamlSchema::Number& o) {
  const std::string expected = with_unit(range_text(o.min, o.max), o.unit);
  double v = 0;
  if (!parse_number(n, v))
    throw ConfigError(field, "must be a number in " + expected + ", not " + what_is(n));
  if (!std::isfinite(v))
    throw ConfigError(field, "must be a finite number in " + expected + ", not " + n.Scalar());
  if (!(v >= o.min && v <= o.max))
    throw ConfigError(field, "must be in " + expected + ", not " + n.Scalar());
  return v;
}

void check_range(const YamlSchema::Number& o, const std::string& key) {
  if (!std::isfinite(o.min) || !std::isfinite(o.max) || o.min > o.max)
    throw std::logic_error("YamlSchema: number key '" + key + "' needs a finite range min <= max");
}

std::string list_of(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

YamlSchema::YamlSchema(std::string path) : path_(std::move(path)) {}
YamlSchema::~YamlSchema() = default;
YamlSchema::YamlSchema(YamlSchema&&) noexcept = default;
YamlSchema& YamlSchema::operator=(YamlSchema&&) noexcept = default;

template <typename O>
std::unique_ptr<YamlSchema::Entry> YamlSchema::make_entry(std::string key, std::string type,
                                                          const O& o, std::string def) {
  if (key.empty()) throw std::logic_error("YamlSchema: empty key");
  auto e = std::make_unique<YamlSchema::Entry>();
  e->key = std::move(key);
  e->type = std::move(type);
  e->optional = o.optional;
  e->doc = o.doc;
  e->present = o.present;
  e->def = o.optional ? std::move(def) : "required";
  return e;
}

YamlSchema& YamlSchema::number(std::string key, double* out, const Number& o) {
  check_range(o, key);
  auto e = make_entry(std::move(key), "number", o, fmt(*out));
  e->range = range_text(o.min, o.max);
  e->unit = o.unit;
  e->read = [out, o](const YAML::Node& n, const std::string& field) {
    *out = read_number(n, field, o);
  };
  entries_.push_back(std::move(e));
  return *this;
}

YamlSchema& YamlSchema::numbers(std::string key, std::span<double> out, const Number& o) {
  return numbers(std::move(key), out, std::vector<Number>(out.size(), o));
}

YamlSchema& YamlSchema::numbers(std::string key, std::span<double> out,
                                std::vector<Number> per_element) {
  if (per_element.size() != out.size() || out.empty())
    throw std::logic_error("YamlSchema: key '" + key + "' needs one range per element");
  for (const auto& o : per_element) check_range(o, key);
  std::string def = "[";
  for (std::size_t i = 0; i < out.size(); ++i) def += (i ? ", " : "") + fmt(out[i]);
  def += "]";
  auto e = make_entry(std::move(key), "number[" + std::to_string(out.size()) + "]",
                      per_element.front(), def);
  const bool uniform = std::all_of(per_element.begin(), per_element.end(), [&](const Number& o) {
    return o.min == per_element[0].min && o.max == per_element[0].max &&
           o.unit == per_element[0].unit;
  });
  if (uniform) {
    e->range = range_text(per_element[0].min, per_element[0].max);
    e->unit = per_element[0].unit;
  } else {
    for (std::size_t i = 0; i < per_element.size(); ++i)
      e->range += (i ? ", " : "") + with_unit(range_text(per_element[i].min, per_element[i].max),
                                              per_element[i].unit);
  }
  const std::string expected =
      "a list of " + std::to_string(out.size()) + " numbers" +
      (uniform ? " in " + with_unit(e->range, e->unit) : " (" + e->range + ")");
  e->read = [out, per_element, expected](const YAML::Node& n, const std::string& field) {
    if (!n.IsSequence() || n.size() != out.size())
      throw ConfigError(field, "must be " + expected + ", not " + what_is(n));
    std::vector<double> v(out.size());
    for (std::size_t i = 0; i < out.size(); ++i)
      v[i] = read_number(n[i], field + "[" + std::to_string(i) + "]", per_element[i]);
    std::copy(v.begin(), v.end(), out.begin());
  };
  entries_.push_back(std::move(e));
  return *this;
}

YamlSchema& YamlSchema::add_integer(std::string key, const Integer& o, long long lo, long long hi,
                                    long long current, std::function<void(long long)> store) {
  if (o.min > o.max || o.min < lo || o.max > hi)
    throw std::logic_error("YamlSchema: integer key '" + key +
                           "' needs a range min <= max that fits its type");
  auto e = make_entry(std::move(key), "integer", o, std::to_string(current));
  e->range = "[" + std::to_string(o.min) + ", " + std::to_string(o.max) + "]";
  e->unit = o.unit;
  const std::string expected = with_unit(e->range, o.unit);
  e->read = [o, store, expected](const YAML::Node& n, const std::string& field) {
    long long v = 0;
    const IntParse r = parse_integer(n, v);
    if (r == IntParse::kNotInteger)
      throw ConfigError(field, "must be an integer in " + expected + ", not " + what_is(n));
    if (r == IntParse::kOverflow || v < o.min || v > o.max)
      throw ConfigError(field, "must be in " + expected + ", not " + n.Scalar());
    store(v);
  };
  entries_.push_back(std::move(e));
  return *this;
}

YamlSchema& YamlSchema::boolean(std::string key, bool* out, const Key& o) {
  auto e = make_entry(std::move(key), "boolean", o, *out ? "true" : "false");
  e->range = "true, false";
  e->read = [out](const YAML::Node& n, const std::string& field) {
    const std::string s = n.IsScalar() && n.Tag() != "!" ? n.Scalar() : "";
    if (s == "true" || s == "True" || s == "TRUE") {
      *out = true;
    } else if (s == "false" || s == "False" || s == "FALSE") {
      *out = false;
    } else {
      throw ConfigError(field, "must be true or false, not " + what_is(n));
    }
  };
  entries_.push_back(std::move(e));
  return *this;
}

YamlSchema& YamlSchema::text(std::string key, std::string* out, const Text& o) {
  auto e = make_entry(std::move(key), "text", o, *out);
  e->range = !o.pattern.empty() ? "matches `" + o.pattern + "`" : o.non_empty ? "non-empty" : "any";
  auto re = o.pattern.empty() ? nullptr : std::make_shared<std::regex>(o.pattern);
  e->read = [out, o, re](const YAML::Node& n, const std::string& field) {
    if (!n.IsScalar()) throw ConfigError(field, "must be a text, not " + what_is(n));
    const std::string& s = n.Scalar();
    if (o.non_empty && s.empty()) throw ConfigError(field, "must not be empty");
    if (re && !std::regex_match(s, *re))
      throw ConfigError(field, "must match " + o.pattern + ", not \"" + s + "\"");
    *out = s;
  };
  entries_.push_back(std::move(e));
  return *this;
}

YamlSchema& YamlSchema::add_choice(std::string key, std::vector<std::string> names, int current,
                                   std::function<void(int)> store, const Key& o) {
  if (names.empty()) throw std::logic_error("YamlSchema: choice '" + key + "' has no options");
  if (o.optional && current < 0)
    throw std::logic_error("YamlSchema: the default of choice '" + key + "' is not an option");
  auto e = make_entry(std::move(key), "choice", o,
                      current >= 0 ? names[static_cast<std::size_t>(current)] : "");
  e->range = list_of(names);
  e->read = [names, store](const YAML::Node& n, const std::string& field) {
    const std::string expected = "must be one of " + list_of(names);
    if (!n.IsScalar()) throw ConfigError(field, expected + ", not " + what_is(n));
    const auto it = std::find(names.begin(), names.end(), n.Scalar());
    if (it == names.end())
      throw ConfigError(field,
                        expected + ", not '" + n.Scalar() + "'" + did_you_mean(n.Scalar(), names));
    store(static_cast<int>(it - names.begin()));
  };
  entries_.push_back(std::move(e));
  return *this;
}

YamlSchema& YamlSchema::section(std::string key, const std::function<void(YamlSchema&)>& bind,
                                const Key& o) {
  auto e = make_entry(std::move(key), "section", o, "optional");
  e->child = std::make_unique<YamlSchema>();
  bind(*e->child);
  const YamlSchema* child = e->child.get();
  e->read = [child](const YAML::Node& n, const std::string& field) { child->read_map(n, field); };
  entries_.push_back(std::move(e));
  return *this;
}

YamlSchema& YamlSchema::add_list(std::string key, YamlSchema item, std::size_t current,
                                 ListHooks hooks, const List& o) {
  if (o.min_size > o.max_size) throw std::logic_error("YamlSchema: list '" + key + "' sizes");
  auto e = make_entry(std::move(key), "list", o, std::to_string(current) + " entries");
  e->range = std::to_string(o.min_size) + " to " + std::to_string(o.max_size) + " entries";
  e->child = std::make_unique<YamlSchema>(std::move(item));
  e->is_list = true;
  e->read = [hooks, o](const YAML::Node& n, const std::string& field) {
    const std::string expected = "must be a list of " + std::to_string(o.min_size) + " to " +
                                 std::to_string(o.max_size) + " mappings";
    if (!n.IsSequence()) throw ConfigError(field, expected + ", not " + what_is(n));
    if (n.size() < o.min_size || n.size() > o.max_size)
      throw ConfigError(field, expected + ", not " + what_is(n));
    hooks.resize(n.size());
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string at = field + "[" + std::to_string(i) + "]";
      YamlSchema element(at);
      hooks.bind(element, i);
      element.read_map(n[i], at);
    }
    hooks.commit();
  };
  entries_.push_back(std::move(e));
  return *this;
}

YamlSchema& YamlSchema::passthrough(std::string name, PassthroughAccept accept,
                                    const Passthrough& o) {
  if (!accept) throw std::logic_error("YamlSchema: passthrough '" + name + "' has no receiver");
  for (const auto& e : entries_)
    if (e->pass) throw std::logic_error("YamlSchema: a second passthrough '" + name + "'");
  auto e = make_entry(std::move(name), "mapping", Key{.optional = true, .doc = o.doc}, "optional");
  e->range = o.pattern.empty() ? "any other key" : "other keys matching `" + o.pattern + "`";
  e->pass = std::move(accept);
  e->pass_pattern_text = o.pattern;
  if (!o.pattern.empty()) e->pass_pattern = std::make_shared<std::regex>(o.pattern);
  entries_.push_back(std::move(e));
  return *this;
}

void YamlSchema::read_map(const YAML::Node& node, const std::string& path) const {
  const std::string where = path.empty() ? "<root>" : path;
  if (!node.IsMap()) throw ConfigError(where, "must be a mapping of keys, not " + what_is(node));
  // Walk the keys as written: yaml-cpp keeps duplicates in the node, `node[key]` sees one.
  std::map<std::string, std::pair<YAML::Node, int>> given;  // value, line of the key
  std::vector<std::string> names;
  const Entry* pass = nullptr;
  for (const auto& e : entries_) {
    if (e->pass) {
      pass = e.get();
    } else {
      names.push_back(e->key);
    }
  }
  std::vector<std::string> passed;  // keys handed on, in file order
  for (const auto& kv : node) {
    if (!kv.first.IsScalar())
      throw ConfigError(where, "has a key that is not a plain name (line " +
                                   std::to_string(line_of(kv.first)) + ")");
    const std::string& key = kv.first.Scalar();
    const auto [it, fresh] = given.emplace(key, std::pair{kv.second, line_of(kv.first)});
    if (!fresh) {
      throw ConfigError(join(path, key),
                        "duplicate key (line " + std::to_string(line_of(kv.first)) +
                            ", first at line " + std::to_string(it->second.second) + ")");
    }
    if (std::find(names.begin(), names.end(), key) == names.end()) {
      const std::string hint = did_you_mean(key, names);
      if (pass && hint.empty()) {
        if (pass->pass_pattern && !std::regex_match(key, *pass->pass_pattern))
          throw ConfigError(join(path, key), "unknown key (known: " + list_of(names) +
                                                 ", or a key matching " + pass->pass_pattern_text +
                                                 ")");
        passed.push_back(key);
        continue;
      }
      throw ConfigError(join(path, key),
                        "unknown key" + (hint.empty() ? " (known: " + list_of(names) + ")" : hint));
    }
  }
  for (const auto& e : entries_) {
    if (e->pass) continue;
    const std::string field = join(path, e->key);
    const auto it = given.find(e->key);
    if (it == given.end()) {
      if (!e->optional)
        throw ConfigError(field, "is missing (" + e->type +
                                     (e->range.empty() ? "" : " " + e->range) +
                                     (e->unit.empty() ? "" : " " + e->unit) + ")");
      continue;
    }
    const YAML::Node& value = it->second.first;
    if (value.IsNull())
      throw ConfigError(field, "has no value (expected " + e->type +
                                   (e->range.empty() ? "" : " " + e->range) + ")");
    if (e->present) *e->present = true;
    try {
      e->read(value, field);
    } catch (const YAML::Exception& ex) {
      throw ConfigError(field, "could not be read: " + ex.msg);
    }
  }
  for (const auto& key : passed) {
    const std::string field = join(path, key);
    const YAML::Node& value = given.at(key).first;
    if (!value.IsMap())
      throw ConfigError(field, "must be a mapping of keys, not " + what_is(value));
    try {
      pass->pass(key, value, field);
    } catch (const YAML::Exception& ex) {
      throw ConfigError(field, "could not be read: " + ex.msg);
    }
  }
}

void YamlSchema::read(const YAML::Node& root, const std::string& origin) const {
  if (!root || root.IsNull()) throw ConfigError(origin, "empty configuration (no keys)");
  if (!root.IsMap() && path_.empty())
    throw ConfigError(origin, "must be a mapping of keys, not " + what_is(root));
  read_map(root, path_);
}

namespace {

/// Records where each document starts; the nodes come from YAML::Load.
struct DocumentStarts final : YAML::EventHandler {
  std::vector<YAML::Mark> starts;
  void OnDocumentStart(const YAML::Mark& m) override { starts.push_back(m); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t,
                const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};

ConfigError syntax_error(const std::string& origin, const YAML::Mark& m, const std::string& msg) {
  return ConfigError(origin, "not valid YAML at line " + std::to_string(m.line + 1) + ", column " +
                                 std::to_string(m.column + 1) + ": " + msg);
}

}  // namespace

void YamlSchema::read_text(const std::string& yaml_text, const std::string& origin) const {
  YAML::Node root;
  try {
    // Count the documents with a bounded loop: yaml-cpp 0.7 never leaves a document that
    // starts with a stray ',' (YAML::LoadAll hangs there), so a start that does not move
    // is a syntax error.
    std::istringstream in(yaml_text);
    YAML::Parser parser(in);
    DocumentStarts docs;
    while (docs.starts.size() < 3 && parser.HandleNextDocument(docs)) {
    }
    if (docs.starts.size() >= 2 && docs.starts[1].pos == docs.starts[0].pos)
      throw syntax_error(origin, docs.starts[0], "unexpected character");
    if (docs.starts.size() >= 2)
      throw ConfigError(origin, "holds several YAML documents, expected one");
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw syntax_error(origin, e.mark, e.msg);
  }
  read(root, origin);
}

void YamlSchema::describe_into(const std::string& prefix,
                               std::vector<std::vector<std::string>>& rows) const {
  for (const auto& e : entries_) {
    const std::string key = prefix + e->key;
    if (e->pass) {
      rows.push_back({key, e->type, e->range, "", "optional", e->doc});
      continue;
    }
    rows.push_back({key, e->type, e->range, e->unit, e->def, e->doc});
    if (e->child) e->child->describe_into(key + (e->is_list ? "[]." : "."), rows);
  }
}

namespace {
/// Characters (code points) of UTF-8 text, so that cells with "µs" or "N·m" line up.
std::size_t columns(const std::string& s) {
  return static_cast<std::size_t>(std::count_if(
      s.begin(), s.end(), [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; }));
}
}  // namespace

std::string YamlSchema::describe() const {
  std::vector<std::vector<std::string>> rows{
      {"key", "type", "range", "unit", "default", "description"}};
  describe_into(path_.empty() ? "" : path_ + ".", rows);
  std::vector<std::size_t> width(rows[0].size(), 3);
  for (auto& r : rows) {
    for (auto& c : r) {
      // Markdown cells: a `|` would split the cell.
      for (std::size_t p = c.find('|'); p != std::string::npos; p = c.find('|', p + 2))
        c.replace(p, 1, "\\|");
    }
    for (std::size_t i = 0; i < r.size(); ++i) width[i] = std::max(width[i], columns(r[i]));
  }
  std::ostringstream os;
  auto line = [&](const std::vector<std::string>& r) {
    os << "|";
    for (std::size_t i = 0; i < r.size(); ++i)
      os << " " << r[i] << std::string(width[i] - columns(r[i]), ' ') << " |";
    os << "\n";
  };
  line(rows[0]);
  std::vector<std::string> rule;
  for (std::size_t w : width) rule.push_back(std::string(w, '-'));
  line(rule);
  for (std::size_t i = 1; i < rows.size(); ++i) line(rows[i]);
  return os.str();
}

}  // namespace cdhd::common
