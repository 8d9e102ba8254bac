// Scenario parsing: YAML text -> node tree -> overrides -> strict validation -> Scenario, and the
// Scenario back to a fully resolved YAML document.
#include "ddem/io/scenario.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string_view>

namespace ddem {

double LoadCurve::at(double t) const {
  if (points.empty()) return 0.0;
  if (t <= points.front().first) return points.front().second;
  if (t >= points.back().first) return points.back().second;
  const auto hi = std::upper_bound(points.begin(), points.end(), t,
                                   [](double v, const auto& p) { return v < p.first; });
  const auto lo = hi - 1;
  const double s = (t - lo->first) / (hi->first - lo->first);
  return lo->second + s * (hi->second - lo->second);
}

namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Scalars

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Shortest text that reads back to the same double (used in messages and in the resolved YAML).
std::string format_number(double v) {
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  if (std::isnan(v)) return ".nan";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

std::string format_vec(const Vec3& v) {
  return "[" + format_number(v.x) + ", " + format_number(v.y) + ", " + format_number(v.z) + "]";
}

// A leading '+' is valid YAML but not accepted by from_chars.
std::string_view strip_plus(std::string_view s) {
  if (s.size() > 1 && s[0] == '+' && s[1] != '+' && s[1] != '-') s.remove_prefix(1);
  return s;
}

std::optional<double> parse_double(const std::string& text) {
  const std::string l = lower(text);
  // YAML spells infinity .inf; the bare "inf" is accepted because people type it.
  if (l == ".inf" || l == "+.inf" || l == "inf" || l == "+inf") return kInf;
  if (l == "-.inf" || l == "-inf") return -kInf;
  if (l == ".nan" || l == "nan") return std::numeric_limits<double>::quiet_NaN();
  const std::string_view s = strip_plus(text);
  if (s.empty() || !(std::isdigit(static_cast<unsigned char>(s.back())) || s.back() == '.')) {
    return std::nullopt;  // rejects from_chars' own spellings such as "infinity"
  }
  double v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (res.ec != std::errc{} || res.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<long long> parse_integer(const std::string& text) {
  const std::string_view s = strip_plus(text);
  long long v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || res.ec != std::errc{} || res.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

// yaml-cpp tags quoted scalars "!" and plain ones "?" and keeps explicit tags (!!str 5 is
// "tag:yaml.org,2002:str"). Only a plain scalar, or one tagged !!int, !!float or !!bool, can be a
// number or a boolean: a quoted "5", !!str 5 and unknown tags (!metres 5) are not.
bool is_quoted(const YAML::Node& n) {
  const std::string& t = n.Tag();
  return !(t == "?" || t == "tag:yaml.org,2002:int" || t == "tag:yaml.org,2002:float" ||
           t == "tag:yaml.org,2002:bool");
}

// A scalar as messages quote it: at most 60 characters (garbage input is not echoed at length).
std::string clipped(const std::string& text) {
  constexpr std::size_t kMax = 60;
  if (text.size() <= kMax) return text;
  return text.substr(0, kMax) + "... (" + std::to_string(text.size()) + " characters)";
}

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined()) return "nothing (missing required key)";
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "nothing (an empty value)";
    case YAML::NodeType::Scalar:
      if (n.Tag() == "!") return "the quoted string \"" + clipped(n.Scalar()) + "\"";
      if (is_quoted(n)) {
        std::string tag = n.Tag();
        if (tag.rfind("tag:yaml.org,2002:", 0) == 0) tag = "!!" + tag.substr(18);
        return "'" + clipped(n.Scalar()) + "' tagged " + clipped(tag);
      }
      return "'" + clipped(n.Scalar()) + "'";
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(n.size()) + " items";
    case YAML::NodeType::Map:
      return "a map of " + std::to_string(n.size()) + " keys";
    default:
      return "an undefined value";
  }
}

std::string join(std::span<const std::string_view> items, std::string_view sep = ", ") {
  std::string out;
  for (const auto& s : items) {
    if (!out.empty()) out += sep;
    out += s;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// JSON values for the schema of the key tables (scenario_json_schema): scalars as JSON text,
// objects with their members in order, arrays.

// (keys and items side by side: a vector of pairs holding the incomplete Json is not portable)
struct Json {
  enum class Kind { scalar, object, array } kind = Kind::scalar;
  std::string text;               // scalar
  std::vector<std::string> keys;  // object: the key of each item
  std::vector<Json> items;        // array, or the object's values
};
using JsonMembers = std::vector<std::pair<std::string, Json>>;

/// Appends `members` to an object.
void add(Json& object, JsonMembers members) {
  for (auto& [key, value] : members) {
    object.keys.push_back(key);
    object.items.push_back(std::move(value));
  }
}

Json jstring(std::string_view v) {
  std::string t = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\') t += '\\';
    t += c;
  }
  return {Json::Kind::scalar, t + "\"", {}, {}};
}
Json jnumber(double v) { return {Json::Kind::scalar, format_number(v), {}, {}}; }
Json jobject(JsonMembers m) {
  Json j{Json::Kind::object, {}, {}, {}};
  add(j, std::move(m));
  return j;
}
Json jarray(std::vector<Json> items) { return {Json::Kind::array, {}, {}, std::move(items)}; }
Json jtype(std::string_view type) { return jobject({{"type", jstring(type)}}); }

void dump(const Json& j, std::string& out, int indent) {
  const std::string pad(static_cast<std::size_t>(indent) + 2, ' ');
  if (j.kind == Json::Kind::scalar) {
    out += j.text;
  } else if (j.kind == Json::Kind::array) {
    const bool flat = std::all_of(j.items.begin(), j.items.end(),
                                  [](const Json& i) { return i.kind == Json::Kind::scalar; });
    out += "[";
    for (std::size_t k = 0; k < j.items.size(); ++k) {
      out += (k ? "," : "") + (flat ? std::string(k ? " " : "") : "\n" + pad);
      dump(j.items[k], out, indent + 2);
    }
    out += (flat || j.items.empty() ? "" : "\n" + std::string(indent, ' ')) + "]";
  } else {
    out += "{";
    for (std::size_t k = 0; k < j.keys.size(); ++k) {
      out += (k ? ",\n" : "\n") + pad + jstring(j.keys[k]).text + ": ";
      dump(j.items[k], out, indent + 2);
    }
    out += (j.keys.empty() ? "" : "\n" + std::string(indent, ' ')) + "}";
  }
}

/// The range of a number check, for the schema (unset: unbounded on that side); `inf`: the
/// word inf is also accepted.
struct Bounds {
  std::optional<double> min, exclusive_min, max, exclusive_max;
  bool inf = false;
};

Bounds bounds(std::optional<double> min, std::optional<double> exclusive_min,
              std::optional<double> max, std::optional<double> exclusive_max, bool inf = false) {
  return {min, exclusive_min, max, exclusive_max, inf};
}

// A predicate on numbers with the words that describe it in messages and its range.
struct Check {
  std::string_view what;
  bool (*ok)(double);
  Bounds range = {};
};

const Check kFinite{"a number", [](double x) { return std::isfinite(x); }};
const Check kPositive{"a number > 0", [](double x) { return std::isfinite(x) && x > 0; },
                      bounds({}, 0, {}, {})};
/// Physical sizes and moduli (radius, density, stiffness, E_p): far from subnormal numbers and
/// from overflow in masses (density x radius^3) and inertias (x radius^5) (docs/scenario.md).
const Check kPhysical{"a number in [1e-30, 1e30]", [](double x) { return x >= 1e-30 && x <= 1e30; },
                      bounds(1e-30, {}, 1e30, {})};
/// The Verlet skin: beyond 10 smallest radii every particle has hundreds of candidate pairs,
/// memory grows as the skin cubed, and nothing is gained (docs/scenario.md, "Limits").
const Check kSkin{"a number in (0, 10]", [](double x) { return x > 0 && x <= 10; },
                  bounds({}, 0, 10, {})};
const Check kNonNegative{"a number >= 0", [](double x) { return std::isfinite(x) && x >= 0; },
                         bounds(0, {}, {}, {})};
const Check kStrength{"a number > 0 or inf", [](double x) { return x > 0; },
                      bounds({}, 0, {}, {}, true)};
const Check kFraction{"a number in [0, 1)", [](double x) { return x >= 0 && x < 1; },
                      bounds(0, {}, {}, 1)};
const Check kSafety{"a number in (0, 1]", [](double x) { return x > 0 && x <= 1; },
                    bounds({}, 0, 1, {})};
const Check kPoisson{"a number in (-1, 0.5)", [](double x) { return x > -1 && x < 0.5; },
                     bounds({}, -1, {}, 0.5)};
const Check kJitter{"a number in [0, 0.5)", [](double x) { return x >= 0 && x < 0.5; },
                    bounds(0, {}, {}, 0.5)};
const Check kAboveOne{"a number > 1 or inf", [](double x) { return x > 1; },
                      bounds({}, 1, {}, {}, true)};
const Check kPorosity{"a number in (0, 1)", [](double x) { return x > 0 && x < 1; },
                      bounds({}, 0, {}, 1)};
/// The converged scheme's relative tolerance: 1 or more would accept the guess as it is.
const Check kRelativeTolerance{"a number in (0, 1)", [](double x) { return x > 0 && x < 1; },
                               bounds({}, 0, {}, 1)};
const Check kMaxOverlap{"a number in [0, 2]", [](double x) { return x >= 0 && x <= 2; },
                        bounds(0, {}, 2, {})};

/// The schema of a number key: its range, described as the messages describe it.
Json number_schema(const Check& c, std::string_view unit = {}) {
  JsonMembers m = {{"type", jstring("number")}};
  const Bounds& b = c.range;
  if (b.min) m.emplace_back("minimum", jnumber(*b.min));
  if (b.exclusive_min) m.emplace_back("exclusiveMinimum", jnumber(*b.exclusive_min));
  if (b.max) m.emplace_back("maximum", jnumber(*b.max));
  if (b.exclusive_max) m.emplace_back("exclusiveMaximum", jnumber(*b.exclusive_max));
  const Json description =
      jstring(std::string(c.what) + (unit.empty() ? "" : " (" + std::string(unit) + ")"));
  if (!b.inf) {
    m.insert(m.begin(), {"description", description});
    return jobject(std::move(m));
  }
  const Json words = jobject(
      {{"enum", jarray({jstring("inf"), jstring(".inf"), jstring("+inf"), jstring("+.inf")})}});
  return jobject({{"description", description}, {"anyOf", jarray({jobject(std::move(m)), words})}});
}

Json integer_schema(long long min, long long max = INT_MAX) {
  return jobject({{"type", jstring("integer")},
                  {"minimum", {Json::Kind::scalar, std::to_string(min), {}, {}}},
                  {"maximum", {Json::Kind::scalar, std::to_string(max), {}, {}}}});
}

Json vec3_schema(std::string_view unit = {}, Json item = jtype("number")) {
  return jobject({{"description", jstring("a list of 3 numbers [x, y, z]" +
                                          (unit.empty() ? "" : " (" + std::string(unit) + ")"))},
                  {"type", jstring("array")},
                  {"items", std::move(item)},
                  {"minItems", jnumber(3)},
                  {"maxItems", jnumber(3)}});
}

Json enum_schema(std::initializer_list<std::string_view> words) {
  std::vector<Json> items;
  for (const auto& w : words) items.push_back(jstring(w));
  return jobject({{"enum", jarray(std::move(items))}});
}

template <class E>
Json choice_schema() {
  std::vector<Json> items;
  for (const auto& c : choice_names(E{})) items.push_back(jstring(c.name));
  return jobject({{"enum", jarray(std::move(items))}});
}

/// One key of a section whose reader is written by hand: its name, its schema and whether it
/// is required. The reader rejects every key not in the table; the schema lists the same keys.
struct Key {
  std::string_view name;
  Json schema;
  bool required = false;
};
using Keys = std::vector<Key>;

/// An object of exactly these keys.
Json object_schema(const Keys& keys) {
  JsonMembers props;
  std::vector<Json> required;
  for (const auto& k : keys) {
    props.emplace_back(std::string(k.name), k.schema);
    if (k.required) required.push_back(jstring(k.name));
  }
  JsonMembers m = {{"type", jstring("object")},
                   {"additionalProperties", {Json::Kind::scalar, "false", {}, {}}},
                   {"properties", jobject(std::move(props))}};
  if (!required.empty()) m.emplace_back("required", jarray(std::move(required)));
  return jobject(std::move(m));
}

std::vector<std::string_view> names_of(const Keys& keys) {
  std::vector<std::string_view> names;
  for (const auto& k : keys) names.push_back(k.name);
  return names;
}

/// Levenshtein distance, case-insensitive (for "did you mean").
std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      const std::size_t next = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
      diagonal = row[j];
      row[j] = next;
    }
  }
  return row[b.size()];
}

/// "; did you mean 'k'?" for the valid key nearest to `key` when it is close (at most a third
/// of the key's length plus one edits), else "".
std::string suggestion(const std::string& key, std::span<const std::string_view> allowed) {
  std::string_view best;
  std::size_t best_distance = key.size() / 3 + 2;
  for (const auto& a : allowed) {
    const std::size_t d = edit_distance(key, a);
    if (d < best_distance) best = a, best_distance = d;
  }
  return best.empty() ? std::string() : "; did you mean '" + std::string(best) + "'?";
}

// ---------------------------------------------------------------------------------------------
// Where things are: file:line for parsed nodes, "--set path" for nodes an override put in place.

struct Context {
  std::string file;
  fs::path base_dir;                                   // for relative specimen files
  std::map<std::string, std::string> override_source;  // key path -> "--set a.b.c"
  mutable std::map<std::string, std::string> seen;     // key path -> where it was read

  std::string locate(const std::string& path, const YAML::Mark& mark) const {
    // The most specific override covering the path wins.
    for (std::string p = path; !p.empty();) {
      if (const auto it = override_source.find(p); it != override_source.end()) return it->second;
      const auto dot = p.rfind('.');
      p = dot == std::string::npos ? std::string() : p.substr(0, dot);
    }
    return file + ":" + std::to_string(mark.is_null() ? 1 : mark.line + 1);
  }
};

// ---------------------------------------------------------------------------------------------
// Node reader: a YAML node plus its key path and location, with typed, checked accessors.
// A reader for a missing key has an undefined node and the parent map's location, so that every
// accessor reports "missing required key" in the right place.

struct Entry;

class Reader {
 public:
  Reader(const Context& ctx, YAML::Node node, std::string path, std::string where)
      : ctx_(&ctx), node_(std::move(node)), path_(std::move(path)), where_(std::move(where)) {
    if (node_.IsDefined() && !path_.empty()) ctx_->seen.emplace(path_, where_);
  }

  const std::string& path() const { return path_; }
  const YAML::Node& node() const { return node_; }

  [[noreturn]] void fail(const std::string& expected) const {
    fail_message("expected " + expected + ", got " + describe(node_));
  }
  [[noreturn]] void fail_message(const std::string& message) const {
    throw InputError(where_ + ": " + (path_.empty() ? "" : "key '" + path_ + "': ") + message);
  }

  // ---- maps

  /// All entries of a map, in document order; keys must be scalars and unique.
  std::vector<Entry> entries(const std::string& what = "a map") const;
  void reject_unknown(std::span<const std::string_view> allowed,
                      const std::string& what = "a map") const;
  void reject_unknown(std::initializer_list<std::string_view> allowed,
                      const std::string& what = "a map") const {
    reject_unknown(std::span<const std::string_view>(allowed.begin(), allowed.size()), what);
  }
  void reject_unknown(const Keys& allowed, const std::string& what = "a map") const {
    const auto names = names_of(allowed);
    reject_unknown(std::span<const std::string_view>(names), what);
  }

  bool has(const std::string& key) const { return find(key).has_value(); }

  Reader operator[](const std::string& key) const {
    if (auto r = find(key)) return *r;
    return Reader(*ctx_, YAML::Node(YAML::NodeType::Undefined), child_path(key), where_);
  }

  // ---- lists

  std::size_t list_size(const std::string& what) const {
    if (!node_.IsSequence()) fail(what);
    return node_.size();
  }

  Reader item(std::size_t i) const {
    const YAML::Node& n = node_;
    YAML::Node v = n[i];
    const std::string p = child_path(std::to_string(i));
    return Reader(*ctx_, v, p, ctx_->locate(p, v.Mark()));
  }

  // ---- values of this node

  double number(const Check& check, std::string_view unit = {}) const {
    const std::string what =
        std::string(check.what) + (unit.empty() ? "" : " (" + std::string(unit) + ")");
    if (!node_.IsScalar() || is_quoted(node_)) fail(what);
    const auto v = parse_double(node_.Scalar());
    if (!v || !check.ok(*v)) fail(what);
    return *v;
  }

  long long integer(long long min, long long max = INT_MAX) const {
    const std::string what = "an integer >= " + std::to_string(min);
    if (!node_.IsScalar() || is_quoted(node_)) fail(what);
    const auto v = parse_integer(node_.Scalar());
    if (!v || *v < min) fail(what);
    if (*v > max) fail(what + " and <= " + std::to_string(max));
    return *v;
  }

  bool boolean() const {
    if (node_.IsScalar() && !is_quoted(node_)) {
      const std::string l = lower(node_.Scalar());
      if (l == "true" || l == "yes" || l == "on") return true;
      if (l == "false" || l == "no" || l == "off") return false;
    }
    fail("true or false");
  }

  std::string string() const {
    if (!node_.IsScalar()) fail("a string");
    return node_.Scalar();
  }

  std::string choice(std::initializer_list<std::string_view> options) const {
    const std::string what =
        "one of " + join(std::span<const std::string_view>(options.begin(), options.size()), " | ");
    if (!node_.IsScalar()) fail(what);
    const std::string s = node_.Scalar();
    if (std::find(options.begin(), options.end(), s) == options.end()) fail(what);
    return s;
  }

  /// One of the words of E's spelling table (scenario.hpp), as the enumerator.
  template <class E>
  E choice_of() const {
    std::string what = "one of ";
    for (const auto& c : choice_names(E{})) {
      if (what.size() > 7) what += " | ";
      what += c.name;
    }
    if (!node_.IsScalar()) fail(what);
    const auto v = parse_choice<E>(node_.Scalar());
    if (!v) fail(what);
    return *v;
  }

  int axis() const {
    const std::string a = choice({"x", "y", "z"});
    return a[0] - 'x';
  }

  Vec3 vec3(std::string_view unit = {}) const {
    const std::string what =
        "a list of 3 numbers [x, y, z]" + (unit.empty() ? "" : " (" + std::string(unit) + ")");
    if (list_size(what) != 3) fail(what);
    return {item(0).number(kFinite, unit), item(1).number(kFinite, unit),
            item(2).number(kFinite, unit)};
  }

  // ---- keyed shortcuts

  double required_number(const std::string& key, const Check& c, std::string_view unit = {}) const {
    return (*this)[key].number(c, unit);
  }
  double optional_number(const std::string& key, double def, const Check& c,
                         std::string_view unit = {}) const {
    return has(key) ? (*this)[key].number(c, unit) : def;
  }
  long long optional_integer(const std::string& key, long long def, long long min) const {
    return has(key) ? (*this)[key].integer(min) : def;
  }
  bool optional_bool(const std::string& key, bool def) const {
    return has(key) ? (*this)[key].boolean() : def;
  }
  std::string optional_string(const std::string& key, const std::string& def) const {
    return has(key) ? (*this)[key].string() : def;
  }
  Vec3 optional_vec3(const std::string& key, const Vec3& def, std::string_view unit = {}) const {
    return has(key) ? (*this)[key].vec3(unit) : def;
  }

 private:
  std::string child_path(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  std::optional<Reader> find(const std::string& key) const {
    if (!node_.IsMap()) return std::nullopt;
    for (const auto& kv : node_) {  // by reference: the iterator's value is a temporary
      if (kv.first.IsScalar() && kv.first.Scalar() == key) {
        const std::string p = child_path(key);
        return Reader(*ctx_, kv.second, p, ctx_->locate(p, kv.first.Mark()));
      }
    }
    return std::nullopt;
  }

  const Context* ctx_;
  YAML::Node node_;
  std::string path_;
  std::string where_;
};

struct Entry {
  std::string key;
  Reader value;
};

std::vector<Entry> Reader::entries(const std::string& what) const {
  if (!node_.IsMap()) fail(what);
  std::vector<Entry> out;
  std::set<std::string> seen;
  for (const auto& kv : node_) {  // by reference: the iterator's value is a temporary
    const YAML::Node& key = kv.first;
    if (!key.IsScalar()) {
      Reader(*ctx_, key, path_, ctx_->locate(path_, key.Mark())).fail("a key name");
    }
    const std::string name = key.Scalar();
    const std::string p = child_path(name);
    if (!seen.insert(name).second) {
      Reader(*ctx_, kv.second, p, ctx_->locate(p, key.Mark()))
          .fail_message("expected each key only once, got '" + name + "' a second time");
    }
    out.push_back({name, Reader(*ctx_, kv.second, p, ctx_->locate(p, key.Mark()))});
  }
  return out;
}

void Reader::reject_unknown(std::span<const std::string_view> allowed,
                            const std::string& what) const {
  for (const auto& e : entries(what)) {
    if (std::find(allowed.begin(), allowed.end(), e.key) == allowed.end()) {
      e.value.fail_message("expected a key among [" + join(allowed) + "], got unknown key '" +
                           e.key + "'" + suggestion(e.key, allowed));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Overrides: "a.b.c=value" applied to the node tree before validation.

[[noreturn]] void bad_override(const std::string& text) {
  throw InputError("--set '" + text + "': expected path.to.key=value");
}

bool is_index(const std::string& s) {
  auto digit = [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; };
  return !s.empty() && std::all_of(s.begin(), s.end(), digit);
}

void apply_override(YAML::Node& root, const std::string& text, Context& ctx) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0) bad_override(text);
  const std::string path = text.substr(0, eq);
  std::vector<std::string> segments;
  for (std::size_t start = 0;;) {
    const auto dot = path.find('.', start);
    segments.push_back(path.substr(start, dot == std::string::npos ? dot : dot - start));
    if (segments.back().empty()) bad_override(text);
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  YAML::Node value;
  try {
    value = YAML::Load(text.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw InputError("--set '" + text + "': expected path.to.key=value with a YAML value, got " +
                     e.msg);
  }
  const std::string label = "--set " + path;
  auto fail = [&](const std::string& at, const std::string& msg) {
    throw InputError("--set '" + text + "': " + (at.empty() ? "top level" : "key '" + at + "'") +
                     ": " + msg);
  };

  if (!root.IsDefined() || root.IsNull()) root.reset(YAML::Node(YAML::NodeType::Map));
  YAML::Node cur = root;  // copy-constructed handle: shares the tree
  std::string so_far;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const std::string& seg = segments[i];
    const std::string parent = so_far;
    so_far += (so_far.empty() ? "" : ".") + seg;
    const bool last = i + 1 == segments.size();
    if (cur.IsSequence()) {
      std::size_t idx = 0;
      const auto res = std::from_chars(seg.data(), seg.data() + seg.size(), idx);
      if (!is_index(seg) || res.ec != std::errc{} || idx >= cur.size()) {
        fail(so_far, "expected a list index below " + std::to_string(cur.size()) +
                         " (the list has " + std::to_string(cur.size()) + " items), got '" + seg +
                         "'");
      }
      if (last) {
        cur[idx] = value;
      } else {
        YAML::Node next = cur[idx];
        cur.reset(next);  // rebinding; operator= would overwrite the node's value
      }
      continue;
    }
    if (cur.IsNull()) cur = YAML::Node(YAML::NodeType::Map);  // e.g. "bond:" left empty
    if (!cur.IsMap()) {
      fail(parent, "expected a map or list to descend into, got " + describe(cur));
    }
    if (last) {
      cur[seg] = value;
      break;
    }
    const YAML::Node& ccur = cur;  // const lookup does not insert
    if (!ccur[seg].IsDefined()) {
      cur[seg] = YAML::Node(YAML::NodeType::Map);
      // Created here, so errors about it point at the override.
      ctx.override_source.emplace(so_far, label);
    }
    const YAML::Node next = ccur[seg];
    cur.reset(next);  // rebinding; operator= would overwrite the node's value
  }
  ctx.override_source[path] = label;
}

// ---------------------------------------------------------------------------------------------
// Resolved YAML writer. Numbers go out as their shortest exact text so that reading back is
// lossless; free-form strings are double-quoted so that values like "yes" or "1" stay strings.
// Set names are identifiers, which read back as strings when plain (the emitter quotes "null").

class Writer {
 public:
  YAML::Emitter& out;

  void num(std::string_view key, double v) { this->key(key) << format_number(v); }
  void integer(std::string_view key, long long v) { this->key(key) << std::to_string(v); }
  void word(std::string_view key, const std::string& v) { this->key(key) << v; }
  void text(std::string_view key, const std::string& v) {
    this->key(key) << YAML::DoubleQuoted << v;
  }
  void flag(std::string_view key, bool v) { this->key(key) << (v ? "true" : "false"); }
  void vec(std::string_view key, const Vec3& v) {
    this->key(key) << YAML::Flow << YAML::BeginSeq << format_number(v.x) << format_number(v.y)
                   << format_number(v.z) << YAML::EndSeq;
  }
  void begin(std::string_view key) { this->key(key) << YAML::BeginMap; }
  void end() { out << YAML::EndMap; }
  YAML::Emitter& key(std::string_view key) {
    return out << YAML::Key << std::string(key) << YAML::Value;
  }
};

// ---------------------------------------------------------------------------------------------
// Key tables. A section of plain keys is described once, as a list of fields in document order;
// read_fields() validates a map against it (unknown keys first, then each key in turn, so the
// first error is the same one the keys' order gives) and write_fields() emits it. A missing
// optional key keeps the member's default, the value the struct initialises it with.

int to_int(long long v) { return static_cast<int>(v); }

/// One key of a section: how to read it from the section's map, how to write it back, and its
/// JSON Schema (scenario_json_schema).
template <class S>
struct Field {
  std::string_view key;
  std::function<void(const Reader& section, S& s)> read;
  std::function<void(Writer& w, const S& s)> write;
  Json schema = {};
  bool required = false;
};

template <class S>
using Fields = std::vector<Field<S>>;

enum class Need { optional, required };

template <class S>
Field<S> number(std::string_view key, double S::*m, const Check& check, std::string_view unit = {},
                Need need = Need::optional) {
  return {key,
          [=](const Reader& r, S& s) {
            const std::string k(key);
            if (need == Need::required || r.has(k)) s.*m = r[k].number(check, unit);
          },
          [=](Writer& w, const S& s) { w.num(key, s.*m); }, number_schema(check, unit),
          need == Need::required};
}

/// An integer in [min, max], written in decimal.
template <class S, class T>
Field<S> integer(std::string_view key, T S::*m, long long min, long long max = INT_MAX) {
  return {key,
          [=](const Reader& r, S& s) {
            const std::string k(key);
            if (r.has(k)) s.*m = static_cast<T>(r[k].integer(min, max));
          },
          [=](Writer& w, const S& s) { w.integer(key, static_cast<long long>(s.*m)); },
          integer_schema(min, max)};
}

template <class S>
Field<S> flag(std::string_view key, bool S::*m) {
  return {key,
          [=](const Reader& r, S& s) {
            const std::string k(key);
            if (r.has(k)) s.*m = r[k].boolean();
          },
          [=](Writer& w, const S& s) { w.flag(key, s.*m); }, jtype("boolean")};
}

/// A free-form string, written double-quoted; `nonempty` (if given) is what an empty one fails.
template <class S>
Field<S> text(std::string_view key, std::string S::*m, std::string_view nonempty = {}) {
  return {key,
          [=](const Reader& r, S& s) {
            const std::string k(key);
            if (r.has(k)) s.*m = r[k].string();
            if (!nonempty.empty() && (s.*m).empty()) r[k].fail(std::string(nonempty));
          },
          [=](Writer& w, const S& s) { w.text(key, s.*m); }, jtype("string")};
}

template <class S>
Field<S> vec3(std::string_view key, Vec3 S::*m, std::string_view unit = {},
              Need need = Need::optional) {
  return {key,
          [=](const Reader& r, S& s) {
            const std::string k(key);
            if (need == Need::required || r.has(k)) s.*m = r[k].vec3(unit);
          },
          [=](Writer& w, const S& s) { w.vec(key, s.*m); }, vec3_schema(unit),
          need == Need::required};
}

Vec3 unit_vector(const Reader& r);

/// A direction, normalised on input (see unit_vector()).
template <class S>
Field<S> direction(std::string_view key, Vec3 S::*m, Need need) {
  return {key,
          [=](const Reader& r, S& s) {
            const std::string k(key);
            if (need == Need::required || r.has(k)) s.*m = unit_vector(r[k]);
          },
          [=](Writer& w, const S& s) { w.vec(key, s.*m); },
          vec3_schema("a non-zero direction, normalised"), need == Need::required};
}

/// One of the words of E's table (choice_names), written as the same word.
template <class S, class E>
Field<S> choice(std::string_view key, E S::*m) {
  return {key,
          [=](const Reader& r, S& s) {
            const std::string k(key);
            if (r.has(k)) s.*m = r[k].template choice_of<E>();
          },
          [=](Writer& w, const S& s) { w.word(key, to_string(s.*m)); }, choice_schema<E>()};
}

template <class S>
void read_fields(const Reader& r, const Fields<S>& fields, S& s);
template <class S>
void write_section(Writer& w, std::string_view key, const Fields<S>& fields, const S& s);

/// The schema of a section of plain keys: an object of exactly its keys.
template <class S>
Json fields_schema(const Fields<S>& fields) {
  Keys keys;
  for (const auto& f : fields) keys.push_back({f.key, f.schema, f.required});
  return object_schema(keys);
}

/// A nested section of plain keys (absent: all defaults), always written out in full.
template <class S, class T>
Field<S> section(std::string_view key, T S::*m, const Fields<T>& (*fields)()) {
  return {key,
          [=](const Reader& r, S& s) {
            const std::string k(key);
            if (r.has(k)) read_fields(r[k], fields(), s.*m);
          },
          [=](Writer& w, const S& s) { write_section(w, key, fields(), s.*m); },
          fields_schema(fields())};
}

template <class S>
void read_fields(const Reader& r, const Fields<S>& fields, S& s) {
  std::vector<std::string_view> keys;
  for (const auto& f : fields) keys.push_back(f.key);
  r.reject_unknown(keys);
  for (const auto& f : fields) f.read(r, s);
}

template <class S>
void write_fields(Writer& w, const Fields<S>& fields, const S& s) {
  for (const auto& f : fields) f.write(w, s);
}

template <class S>
void write_section(Writer& w, std::string_view key, const Fields<S>& fields, const S& s) {
  w.begin(key);
  write_fields(w, fields, s);
  w.end();
}

// ---------------------------------------------------------------------------------------------
// Sections

Vec3 unit_vector(const Reader& r) {
  const Vec3 v = r.vec3();
  const double n = norm(v);
  if (!(n > 0) || !std::isfinite(n)) {
    r.fail_message("expected a non-zero vector [x, y, z], got " + format_vec(v));
  }
  // A vector that is already unit to rounding is kept as it is: normalising is then idempotent,
  // so the resolved scenario (which holds the normalised vector) parses back to the same bits,
  // and a restart applies exactly the same loads and wall normals.
  if (std::abs(norm2(v) - 1.0) <= 8 * std::numeric_limits<double>::epsilon()) return v;
  return (1.0 / n) * v;
}

/// Centre distance of touching nearest neighbors: SC 2 rho, BCC cell 4 rho / sqrt 3, FCC cell
/// 2 sqrt 2 rho (the default lattice spacing).
double touching_spacing(LatticeType type, double radius) {
  switch (type) {
    case LatticeType::body_centred_cubic:
      return 4.0 * radius / std::sqrt(3.0);
    case LatticeType::face_centred_cubic:
      return 2.0 * std::sqrt(2.0) * radius;
    case LatticeType::simple_cubic:
      break;
  }
  return 2.0 * radius;
}

const Fields<LatticeSpec>& lattice_fields() {
  using L = LatticeSpec;
  static const Fields<L> fields = {
      choice("type", &L::type),
      {"counts",
       [](const Reader& r, L& l) {
         const Reader counts = r["counts"];
         const std::string what = "a list of 3 integers [nx, ny, nz] >= 1";
         if (counts.list_size(what) != 3) counts.fail(what);
         for (int k = 0; k < 3; ++k) l.counts[k] = to_int(counts.item(k).integer(1));
       },
       [](Writer& w, const L& l) {
         w.key("counts") << YAML::Flow << YAML::BeginSeq << l.counts[0] << l.counts[1]
                         << l.counts[2] << YAML::EndSeq;
       },
       vec3_schema("particles along x, y, z", integer_schema(1))},
      number("radius", &L::radius, kPhysical, "m", Need::required),
      {"spacing",
       [](const Reader& r, L& l) {
         l.spacing =
             r.optional_number("spacing", touching_spacing(l.type, l.radius), kPositive, "m");
       },
       [](Writer& w, const L& l) { w.num("spacing", l.spacing); },
       number_schema(kPositive, "m; default: touching neighbours")},
      choice("placement", &L::placement),
      vec3("origin", &L::origin, "m"),
      number("jitter", &L::jitter, kJitter, "fraction of spacing"),
      number("radius_variation", &L::radius_variation, kFraction),
      integer("seed", &L::seed, 0, LLONG_MAX),
  };
  return fields;
}

const Fields<BondSpec>& bond_fields() {
  using B = BondSpec;
  static const Fields<B> fields = {
      flag("enabled", &B::enabled),
      number("normal_strength", &B::normal_strength, kStrength, "N"),
      number("shear_strength", &B::shear_strength, kStrength, "N"),
      number("gap_tolerance", &B::gap_tolerance, kNonNegative),
      choice("reference", &B::reference),
  };
  return fields;
}

const Fields<MaterialSpec>& material_fields() {
  using M = MaterialSpec;
  static const Fields<M> fields = {
      number("density", &M::density, kPhysical, "kg/m^3", Need::required),
      number("kn", &M::kn, kPhysical, "N/m", Need::required),
      number("kt_over_kn", &M::kt_over_kn, kNonNegative),
      number("xi_n", &M::xi_n, kNonNegative),
      number("xi_t", &M::xi_t, kNonNegative),
      number("friction", &M::friction, kNonNegative),
      flag("deformable", &M::deformable),
      // Required for deformable particles; written whenever it is in use or was given.
      {"E_p",
       [](const Reader& r, M& m) {
         if (m.deformable) {
           m.E_p = r.required_number("E_p", kPhysical, "Pa; required when deformable is true");
         } else {
           m.E_p = r.optional_number("E_p", m.E_p, kPhysical, "Pa");
         }
       },
       [](Writer& w, const M& m) {
         if (m.deformable || m.E_p > 0) w.num("E_p", m.E_p);
       },
       number_schema(kPositive, "Pa; required when deformable is true")},
      number("nu_p", &M::nu_p, kPoisson),
      section("bond", &M::bond, bond_fields),
  };
  return fields;
}

const Fields<DampingSpec>& damping_fields() {
  static const Fields<DampingSpec> fields = {
      number("alpha_t", &DampingSpec::alpha_t, kFraction),
      number("alpha_r", &DampingSpec::alpha_r, kFraction),
  };
  return fields;
}

/// The keys of one wall; `earlier` (reading only) holds the walls before it, whose names it may
/// not repeat.
Fields<WallSpec> wall_fields(const std::vector<WallSpec>* earlier) {
  using W = WallSpec;
  Field<W> name = text("name", &W::name);
  name.read = [earlier](const Reader& r, W& w) {
    if (r.has("name")) w.name = r["name"].string();
    for (const auto& other : *earlier) {
      if (other.name == w.name) {
        r["name"].fail_message("expected a wall name not used by an earlier wall, got duplicate '" +
                               w.name + "'");
      }
    }
  };
  return {
      name,
      vec3("point", &W::point, "m", Need::required),
      direction("normal", &W::normal, Need::required),
      vec3("velocity", &W::velocity, "m/s"),
      number("kn", &W::kn, kPhysical, "N/m", Need::required),
      number("kt", &W::kt, kNonNegative, "N/m"),
      number("xi_n", &W::xi_n, kNonNegative),
      number("xi_t", &W::xi_t, kNonNegative),
      number("friction", &W::friction, kNonNegative),
      flag("deformed_overlap", &W::deformed_overlap),
  };
}

const Fields<TimeSpec>& time_fields() {
  using T = TimeSpec;
  static const Fields<T> fields = {
      number("end", &T::end, kPositive, "s", Need::required),
      // "auto" (dt = 0: the safety factor times the critical estimate) or a number.
      {"dt",
       [](const Reader& r, T& t) {
         if (!r.has("dt")) return;
         const Reader dt = r["dt"];
         if (dt.node().IsScalar() && dt.node().Scalar() == "auto") return;
         const auto v = dt.node().IsScalar() && !is_quoted(dt.node())
                            ? parse_double(dt.node().Scalar())
                            : std::nullopt;
         if (!v || !kPositive.ok(*v)) dt.fail("auto or a number > 0 (s)");
         t.dt = *v;
       },
       [](Writer& w, const T& t) {
         if (t.dt > 0) {
           w.num("dt", t.dt);
         } else {
           w.word("dt", "auto");
         }
       },
       jobject({{"anyOf", jarray({enum_schema({"auto"}), number_schema(kPositive, "s")})}})},
      number("safety", &T::safety, kSafety),
      flag("force_dt", &T::force_dt),
  };
  return fields;
}

const Fields<NeighborSpec>& neighbor_fields() {
  using N = NeighborSpec;
  static const Fields<N> fields = {
      number("skin", &N::skin, kSkin, "fraction of the smallest radius"),
      number("strain_margin", &N::strain_margin, kNonNegative),
      integer("max_pairs_per_particle", &N::max_pairs_per_particle, 1, 100000),
  };
  return fields;
}

const Fields<OutputSpec>& output_fields() {
  using O = OutputSpec;
  static const Fields<O> fields = {
      text("directory", &O::directory, "a non-empty directory path"),
      integer("snapshot_every", &O::snapshot_every, 0),
      integer("series_every", &O::series_every, 0),
      flag("progress", &O::progress),
      number("progress_interval", &O::progress_interval, kPositive, "s"),
  };
  return fields;
}

const Fields<PartitionSpec>& partition_fields() {
  using P = PartitionSpec;
  static const Fields<P> fields = {
      flag("enabled", &P::enabled),
      number("imbalance_threshold", &P::imbalance_threshold, kAboveOne, "max / mean per-rank work"),
      integer("every", &P::every, 0),
  };
  return fields;
}

const Fields<InstabilitySpec>& instability_fields() {
  using I = InstabilitySpec;
  static const Fields<I> fields = {
      number("energy_factor", &I::energy_factor, kAboveOne,
             "times (initial energy + external work)"),
      number("max_step_motion", &I::max_step_motion, kSafety,
             "fraction of the smallest radius per step"),
  };
  return fields;
}

const Fields<CheckpointSpec>& checkpoint_fields() {
  using C = CheckpointSpec;
  static const Fields<C> fields = {
      integer("every", &C::every, 0),
      number("interval", &C::interval, kNonNegative, "s of wall time"),
      flag("at_end", &C::at_end),
      text("file", &C::file, "a non-empty file name"),
  };
  return fields;
}

/// The top-level `lagged` section: options of the lagged scheme.
const Fields<Scenario>& lagged_fields() {
  static const Fields<Scenario> fields = {
      number("relaxation", &Scenario::lagged_relaxation, kSafety),
  };
  return fields;
}

/// The top-level `converged` section: options of the converged scheme.
const Fields<Scenario>& converged_fields() {
  static const Fields<Scenario> fields = {
      choice("jacobian", &Scenario::converged_jacobian),
      number("tolerance", &Scenario::converged_tolerance, kRelativeTolerance),
  };
  return fields;
}

template <class S>
S read_section(const Reader& r, const Fields<S>& fields, S s = {}) {
  read_fields(r, fields, s);
  return s;
}

// ---------------------------------------------------------------------------------------------
// Key tables of the sections read by hand: the keys each reader accepts (reject_unknown) and
// their schema.

Json set_ref_schema() {
  return jobject({{"description", jstring("the name of a set defined under sets")},
                  {"type", jstring("string")}});
}
Json axis_schema() { return enum_schema({"x", "y", "z"}); }
Json array_of(Json item, int min_items = 0) {
  JsonMembers m = {{"type", jstring("array")}, {"items", std::move(item)}};
  if (min_items > 0) m.emplace_back("minItems", jnumber(min_items));
  return jobject(std::move(m));
}

const Keys& cylinder_keys() {
  static const Keys keys = {{"diameter", number_schema(kPositive, "m"), true},
                            {"height", number_schema(kPositive, "m"), true}};
  return keys;
}
const Keys& box_keys() {
  static const Keys keys = {{"min", vec3_schema("m"), true}, {"max", vec3_schema("m"), true}};
  return keys;
}
const Keys& radius_keys() {
  static const Keys keys = {{"distribution", choice_schema<RadiusDistribution>()},
                            {"mean", number_schema(kPositive, "m")},
                            {"std", number_schema(kNonNegative, "m")},
                            {"cov", number_schema(kNonNegative)},
                            {"min", number_schema(kPositive, "m"), true},
                            {"max", number_schema(kPositive, "m"), true}};
  return keys;
}
const Keys& packing_keys() {
  static const Keys keys = {{"cylinder", object_schema(cylinder_keys())},
                            {"box", object_schema(box_keys())},
                            {"radius", object_schema(radius_keys()), true},
                            {"porosity", number_schema(kPorosity)},
                            {"count", integer_schema(1, 20'000'000)},
                            {"seed", integer_schema(0, LLONG_MAX)},
                            {"max_iterations", integer_schema(1000, 1'000'000'000)},
                            {"gap_closing", jtype("boolean")}};
  return keys;
}
const Keys& specimen_keys() {
  static const Keys keys = {
      {"lattice", fields_schema(lattice_fields())},
      {"packing", object_schema(packing_keys())},
      {"file", jobject({{"description", jstring("a CSV or HDF5 (.h5) particle file, relative to "
                                                "the scenario's folder")},
                        {"type", jstring("string")}})},
      {"max_overlap", number_schema(kMaxOverlap, "fraction of the smaller radius of a pair")}};
  return keys;
}
const Keys& layer_keys() {
  static const Keys keys = {{"axis", axis_schema(), true},
                            {"side", enum_schema({"max", "min"}), true},
                            {"tolerance", number_schema(kNonNegative, "m")}};
  return keys;
}
const Keys& plane_keys() {
  static const Keys keys = {{"axis", axis_schema(), true},
                            {"value", number_schema(kFinite, "m"), true},
                            {"tolerance", number_schema(kNonNegative, "m")}};
  return keys;
}
const Keys& set_keys() {
  static const Keys keys = {{"layer", object_schema(layer_keys())},
                            {"plane", object_schema(plane_keys())},
                            {"box", object_schema(box_keys())},
                            {"ids", array_of(integer_schema(0, LLONG_MAX), 1)},
                            {"all", jobject({{"const", {Json::Kind::scalar, "true", {}, {}}}})}};
  return keys;
}
const Keys& constraint_keys() {
  static const Keys keys = {{"set", set_ref_schema(), true},
                            {"fix", array_of(axis_schema(), 1), true}};
  return keys;
}
const Keys& load_keys() {
  static const Keys keys = {
      {"set", set_ref_schema(), true},
      {"direction", vec3_schema("a non-zero direction, normalised")},
      {"curve",
       array_of(jobject({{"description", jstring("a [time (s), value (N)] point")},
                         {"type", jstring("array")},
                         {"items", jtype("number")},
                         {"minItems", jnumber(2)},
                         {"maxItems", jnumber(2)}}),
                1),
       true}};
  return keys;
}
const Keys& initial_velocity_keys() {
  static const Keys keys = {{"set", set_ref_schema(), true},
                            {"velocity", vec3_schema("m/s"), true}};
  return keys;
}
const Keys& shortening_keys() {
  static const Keys keys = {
      {"top", set_ref_schema(), true}, {"bottom", set_ref_schema(), true}, {"axis", axis_schema()}};
  return keys;
}
const Keys& probe_keys() {
  static const Keys keys = {{"id", integer_schema(0, LLONG_MAX)}, {"position", vec3_schema("m")}};
  return keys;
}
const Keys& monitor_keys() {
  static const Keys keys = {{"shortening", object_schema(shortening_keys())},
                            {"probe", object_schema(probe_keys())}};
  return keys;
}
const Keys& macro_keys() {
  static const Keys keys = {
      {"plate", jtype("string"), true},
      {"base", jtype("string"), true},
      {"axis", axis_schema()},
      {"cylinder",
       jobject({{"anyOf", jarray({enum_schema({"auto"}), object_schema(cylinder_keys())})}})},
      {"every", integer_schema(0)}};
  return keys;
}
const Keys& reference_keys() {
  static const Keys keys = {{"shortening", number_schema(kFinite, "m")},
                            {"probe_ux", number_schema(kFinite, "m")},
                            {"source", jtype("string")},
                            {"time", number_schema(kPositive, "s; default: the file's time.end")}};
  return keys;
}

RadiusDistributionSpec read_radius_distribution(const Reader& r) {
  r.reject_unknown(radius_keys());
  RadiusDistributionSpec d;
  if (r.has("distribution")) d.kind = r["distribution"].choice_of<RadiusDistribution>();
  d.min = r.required_number("min", kPhysical, "m");
  d.max = r.required_number("max", kPhysical, "m");
  if (d.max < d.min) r["max"].fail("a number >= radius.min = " + format_number(d.min) + " (m)");
  if (d.kind == RadiusDistribution::uniform) {
    for (const char* key : {"mean", "std", "cov"})
      if (r.has(key))
        r[key].fail_message("expected no '" + std::string(key) +
                            "' for the uniform distribution (uniform in [min, max]), got one");
    return d;
  }
  d.mean = r.required_number("mean", kPhysical, "m");
  if (d.mean < d.min || d.mean > d.max)
    r["mean"].fail("a number in [radius.min, radius.max] = [" + format_number(d.min) + ", " +
                   format_number(d.max) + "] (m)");
  const bool std_dev = r.has("std"), cov = r.has("cov");
  if (std_dev == cov)
    (std_dev ? r["cov"] : r)
        .fail_message("expected exactly one of the keys [std, cov], got " +
                      std::string(std_dev ? "both" : "neither"));
  d.std_dev = std_dev ? r.required_number("std", kNonNegative, "m")
                      : d.mean * r.required_number("cov", kNonNegative);
  return d;
}

PackingSpec read_packing(const Reader& r) {
  r.reject_unknown(packing_keys());
  PackingSpec p;
  const bool cylinder = r.has("cylinder"), box = r.has("box");
  if (cylinder == box)
    (cylinder ? r["box"] : r)
        .fail_message("expected exactly one of the keys [cylinder, box], got " +
                      std::string(cylinder ? "both" : "neither"));
  double smallest_extent = 0;
  if (cylinder) {
    const Reader c = r["cylinder"];
    c.reject_unknown(cylinder_keys());
    p.domain.shape = DomainSpec::Shape::cylinder;
    p.domain.diameter = c.required_number("diameter", kPositive, "m");
    p.domain.height = c.required_number("height", kPositive, "m");
    smallest_extent = std::min(p.domain.diameter, p.domain.height);
  } else {
    const Reader b = r["box"];
    b.reject_unknown(box_keys());
    p.domain.shape = DomainSpec::Shape::box;
    p.domain.min = b["min"].vec3("m");
    p.domain.max = b["max"].vec3("m");
    smallest_extent = kInf;
    for (int k = 0; k < 3; ++k) {
      if (!(p.domain.max[k] > p.domain.min[k]))
        b["max"].fail_message("expected a corner above min = " + format_vec(p.domain.min) +
                              " in x, y and z, got " + format_vec(p.domain.max));
      smallest_extent = std::min(smallest_extent, p.domain.max[k] - p.domain.min[k]);
    }
  }
  p.radius = read_radius_distribution(r["radius"]);
  if (2.0 * p.radius.max > smallest_extent)
    r["radius"]["max"].fail("a number <= half the smallest domain extent, " +
                            format_number(0.5 * smallest_extent) + " (m)");
  if (r.has("porosity") && r.has("count"))
    r["count"].fail_message("expected only one of the keys [porosity, count], got both");
  p.porosity = r.optional_number("porosity", p.porosity, kPorosity);
  if (r.has("count")) p.count = r["count"].integer(1, 20'000'000);
  if (r.has("seed")) p.seed = static_cast<std::uint64_t>(r["seed"].integer(0, LLONG_MAX));
  if (r.has("max_iterations")) p.max_iterations = r["max_iterations"].integer(1000, 1'000'000'000);
  p.gap_closing = r.optional_bool("gap_closing", p.gap_closing);
  return p;
}

SpecimenSpec read_specimen(const Reader& r, const Context& ctx) {
  r.reject_unknown(specimen_keys());
  SpecimenSpec s;
  s.max_overlap = r.optional_number("max_overlap", s.max_overlap, kMaxOverlap,
                                    "fraction of the smaller radius of a pair");
  const bool lattice = r.has("lattice"), packing = r.has("packing"), file = r.has("file");
  if (lattice + packing + file != 1) {
    const Reader at =
        file && (lattice || packing) ? r["file"] : (lattice && packing ? r["packing"] : r);
    at.fail_message("expected exactly one of the keys [lattice, packing, file], got " +
                    std::string(lattice + packing + file == 0   ? "neither"
                                : lattice + packing + file == 2 ? "both"
                                                                : "all three"));
  }
  if (lattice) {
    s.lattice = read_section(r["lattice"], lattice_fields());
    return s;
  }
  if (packing) {
    s.packing = read_packing(r["packing"]);
    return s;
  }
  const Reader f = r["file"];
  const std::string given = f.string();
  if (given.empty()) f.fail("a path to a CSV or HDF5 (.h5) particle file");
  fs::path p(given);
  if (p.is_relative()) p = ctx.base_dir / p;
  std::error_code ec;
  p = fs::absolute(p, ec).lexically_normal();
  if (ec || !fs::is_regular_file(p, ec)) {
    f.fail_message("expected an existing CSV or HDF5 particle file, got '" + given + "' (" +
                   p.string() + " does not exist or is not a regular file)");
  }
  s.file = p.string();
  return s;
}

bool valid_set_name(const std::string& s) {
  auto head = [](char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; };
  auto tail = [&](char c) { return head(c) || std::isdigit(static_cast<unsigned char>(c)); };
  return !s.empty() && head(s[0]) && std::all_of(s.begin() + 1, s.end(), tail);
}

SetSpec read_set(const std::string& name, const Reader& r) {
  if (!valid_set_name(name)) {
    r.fail_message("expected a set name matching [A-Za-z_][A-Za-z0-9_]*, got '" + name + "'");
  }
  const std::string what = "a map with exactly one of the keys [layer, plane, box, ids, all]";
  r.reject_unknown(set_keys(), what);
  const auto entries = r.entries();
  if (entries.size() != 1) {
    if (entries.empty()) r.fail(what);
    entries[1].value.fail_message(
        "expected exactly one of the keys [layer, plane, box, ids, all], "
        "got both '" +
        entries[0].key + "' and '" + entries[1].key + "'");
  }
  SetSpec s;
  s.name = name;
  const std::string& kind = entries[0].key;
  const Reader p = entries[0].value;
  if (kind == "layer") {
    s.kind = SetSpec::Kind::layer;
    p.reject_unknown(layer_keys());
    s.axis = p["axis"].axis();
    s.layer_max = p["side"].choice({"max", "min"}) == "max";
    s.tolerance = p.optional_number("tolerance", -1, kNonNegative, "m");
  } else if (kind == "plane") {
    s.kind = SetSpec::Kind::plane;
    p.reject_unknown(plane_keys());
    s.axis = p["axis"].axis();
    s.value = p.required_number("value", kFinite, "m");
    s.tolerance = p.optional_number("tolerance", -1, kNonNegative, "m");
  } else if (kind == "box") {
    s.kind = SetSpec::Kind::box;
    p.reject_unknown(box_keys());
    s.box_min = p["min"].vec3("m");
    s.box_max = p["max"].vec3("m");
    for (int k = 0; k < 3; ++k) {
      if (s.box_max[k] < s.box_min[k]) {
        p["max"].fail_message("expected a corner with every coordinate >= that of min " +
                              format_vec(s.box_min) + ", got " + format_vec(s.box_max));
      }
    }
  } else if (kind == "ids") {
    s.kind = SetSpec::Kind::ids;
    const std::size_t n = p.list_size("a non-empty list of particle ids >= 0");
    if (n == 0) p.fail("a non-empty list of particle ids >= 0");
    for (std::size_t i = 0; i < n; ++i) s.ids.push_back(p.item(i).integer(0, LLONG_MAX));
  } else {
    s.kind = SetSpec::Kind::all;
    if (!p.boolean()) p.fail("true (all particles)");
  }
  return s;
}

std::vector<SetSpec> read_sets(const Reader& r) {
  std::vector<SetSpec> sets;
  for (const auto& e : r.entries("a map of set name -> predicate")) {
    sets.push_back(read_set(e.key, e.value));
  }
  return sets;
}

std::string read_set_ref(const Reader& r, const std::vector<SetSpec>& sets) {
  const std::string name = r.string();
  for (const auto& s : sets) {
    if (s.name == name) return name;
  }
  std::string defined;
  for (const auto& s : sets) defined += (defined.empty() ? "" : ", ") + s.name;
  r.fail_message("expected the name of a set defined under 'sets' (" +
                 (defined.empty() ? std::string("none are defined") : defined) + "), got '" + name +
                 "'");
}

std::vector<ConstraintSpec> read_constraints(const Reader& r, const std::vector<SetSpec>& sets) {
  std::vector<ConstraintSpec> out;
  const std::size_t n = r.list_size("a list of {set, fix} maps");
  for (std::size_t i = 0; i < n; ++i) {
    const Reader c = r.item(i);
    c.reject_unknown(constraint_keys());
    ConstraintSpec spec;
    spec.set = read_set_ref(c["set"], sets);
    const Reader fix = c["fix"];
    const std::string what = "a non-empty list of components x, y, z";
    const std::size_t m = fix.list_size(what);
    if (m == 0) fix.fail(what);
    for (std::size_t k = 0; k < m; ++k) {
      const Reader comp = fix.item(k);
      const auto bit = static_cast<std::uint8_t>(1u << comp.axis());
      if (spec.fix & bit) {
        comp.fail_message("expected each component at most once, got '" + comp.string() +
                          "' again");
      }
      spec.fix |= bit;
    }
    out.push_back(spec);
  }
  return out;
}

LoadCurve read_curve(const Reader& r) {
  LoadCurve curve;
  const std::string what = "a non-empty list of [time, value] points";
  const std::size_t n = r.list_size(what);
  if (n == 0) r.fail(what);
  for (std::size_t i = 0; i < n; ++i) {
    const Reader pt = r.item(i);
    if (pt.list_size("a [time, value] point") != 2) pt.fail("a [time, value] point");
    const Reader time = pt.item(0);
    const double t = time.number(kNonNegative, "s");
    if (i > 0 && t <= curve.points.back().first) {
      time.fail("a time > " + format_number(curve.points.back().first) + " s (point " +
                std::to_string(i - 1) + "; times must increase strictly)");
    }
    curve.points.emplace_back(t, pt.item(1).number(kFinite, "N"));
  }
  return curve;
}

std::vector<LoadSpec> read_loads(const Reader& r, const std::vector<SetSpec>& sets) {
  std::vector<LoadSpec> out;
  const std::size_t n = r.list_size("a list of {set, direction, curve} maps");
  for (std::size_t i = 0; i < n; ++i) {
    const Reader l = r.item(i);
    l.reject_unknown(load_keys());
    LoadSpec spec;
    spec.set = read_set_ref(l["set"], sets);
    if (l.has("direction")) spec.direction = unit_vector(l["direction"]);
    spec.curve = read_curve(l["curve"]);
    out.push_back(spec);
  }
  return out;
}

std::vector<InitialVelocitySpec> read_initial_velocities(const Reader& r,
                                                         const std::vector<SetSpec>& sets) {
  std::vector<InitialVelocitySpec> out;
  const std::size_t n = r.list_size("a list of {set, velocity} maps");
  for (std::size_t i = 0; i < n; ++i) {
    const Reader v = r.item(i);
    v.reject_unknown(initial_velocity_keys());
    out.push_back({read_set_ref(v["set"], sets), v["velocity"].vec3("m/s")});
  }
  return out;
}

std::vector<WallSpec> read_walls(const Reader& r) {
  std::vector<WallSpec> out;
  const Fields<WallSpec> fields = wall_fields(&out);
  const std::size_t n = r.list_size("a list of wall maps");
  for (std::size_t i = 0; i < n; ++i) {
    WallSpec spec;
    spec.name = "wall" + std::to_string(i);
    read_fields(r.item(i), fields, spec);
    out.push_back(spec);
  }
  return out;
}

MonitorSpec read_monitor(const Reader& r, const std::vector<SetSpec>& sets) {
  r.reject_unknown(monitor_keys());
  MonitorSpec m;
  if (r.has("shortening")) {
    const Reader s = r["shortening"];
    s.reject_unknown(shortening_keys());
    m.top_set = read_set_ref(s["top"], sets);
    m.bottom_set = read_set_ref(s["bottom"], sets);
    m.axis = s.has("axis") ? s["axis"].axis() : m.axis;
  }
  if (r.has("probe")) {
    const Reader p = r["probe"];
    p.reject_unknown(probe_keys());
    if (p.has("id") == p.has("position")) {
      (p.has("id") ? p["position"] : p)
          .fail_message("expected exactly one of the keys [id, position], got " +
                        std::string(p.has("id") ? "both" : "neither"));
    }
    if (p.has("id")) {
      m.probe_gid = p["id"].integer(0, LLONG_MAX);
    } else {
      m.probe_position = p["position"].vec3("m");
    }
  }
  return m;
}

/// The plate and the base must face each other along the macro axis, the plate on the particle
/// side of the base (checked here, before any output, as the recorder needs it; same tolerance).
void check_macro_walls(const Reader& r, const MacroSpec& m, const std::vector<WallSpec>& walls) {
  const auto named = [&](const std::string& name) -> const WallSpec& {
    return *std::find_if(walls.begin(), walls.end(),
                         [&](const WallSpec& w) { return w.name == name; });
  };
  const WallSpec &plate = named(m.plate), &base = named(m.base);
  if (std::abs(std::abs(base.normal[m.axis]) - 1) > 1e-9 || norm(plate.normal + base.normal) > 1e-9)
    r.fail_message("the walls '" + plate.name + "' and '" + base.name +
                   "' must face each other with normals along the macro axis");
  if (!(dot(plate.point - base.point, base.normal) > 0))
    r.fail_message("the plate '" + plate.name + "' is not on the particle side of '" + base.name +
                   "'");
}

MacroSpec read_macro(const Reader& r, const std::vector<WallSpec>& walls) {
  r.reject_unknown(macro_keys());
  MacroSpec m;
  auto wall_ref = [&](const char* key) {
    const Reader w = r[key];
    const std::string name = w.string();
    for (const auto& spec : walls)
      if (spec.name == name) return name;
    std::string names;
    for (const auto& spec : walls) names += (names.empty() ? "" : ", ") + spec.name;
    w.fail("the name of a wall among [" + names + "]");
  };
  m.plate = wall_ref("plate");
  m.base = wall_ref("base");
  if (m.base == m.plate) r["base"].fail("a wall other than the plate '" + m.plate + "'");
  m.axis = r.has("axis") ? r["axis"].axis() : m.axis;
  check_macro_walls(r, m, walls);
  if (r.has("cylinder")) {
    const Reader c = r["cylinder"];
    if (!(c.node().IsScalar() && c.node().Scalar() == "auto")) {
      if (!c.node().IsMap()) c.fail("auto or a map {diameter, height} (m)");
      c.reject_unknown(cylinder_keys());
      m.diameter = c.required_number("diameter", kPositive, "m");
      m.height = c.required_number("height", kPositive, "m");
    }
  }
  m.every = to_int(r.optional_integer("every", m.every, 0));
  return m;
}

ReferenceSpec read_reference(const Reader& r) {
  r.reject_unknown(reference_keys());
  ReferenceSpec ref;
  if (r.has("shortening")) ref.shortening = r["shortening"].number(kFinite, "m");
  if (r.has("probe_ux")) ref.probe_ux = r["probe_ux"].number(kFinite, "m");
  ref.source = r.optional_string("source", ref.source);
  if (r.has("time")) ref.time = r["time"].number(kPositive, "s");
  return ref;
}

/// The sections of a scenario, in the order they are read.
const Keys& top_keys() {
  static const Keys keys = [] {
    Json set = object_schema(set_keys());
    add(set, {{"minProperties", jnumber(1)}, {"maxProperties", jnumber(1)}});
    const Json sets =
        jobject({{"type", jstring("object")},
                 {"propertyNames", jobject({{"pattern", jstring("^[A-Za-z_][A-Za-z0-9_]*$")}})},
                 {"additionalProperties", set}});
    return Keys{
        {"title", jtype("string")},
        {"scheme", choice_schema<Scheme>()},
        {"specimen", object_schema(specimen_keys()), true},
        {"material", fields_schema(material_fields()), true},
        {"damping", fields_schema(damping_fields())},
        {"sets", sets},
        {"constraints", array_of(object_schema(constraint_keys()))},
        {"loads", array_of(object_schema(load_keys()))},
        {"initial_velocities", array_of(object_schema(initial_velocity_keys()))},
        {"walls", array_of(fields_schema(wall_fields(nullptr)))},
        {"time", fields_schema(time_fields()), true},
        {"neighbor", fields_schema(neighbor_fields())},
        {"output", fields_schema(output_fields())},
        {"monitor", object_schema(monitor_keys())},
        {"reference", object_schema(reference_keys())},
        {"partition", fields_schema(partition_fields())},
        {"lagged", fields_schema(lagged_fields())},
        {"converged", fields_schema(converged_fields())},
        {"instability", fields_schema(instability_fields())},
        {"checkpoint", fields_schema(checkpoint_fields())},
        {"macro", object_schema(macro_keys())},
        {"provenance", jobject({{"description", jstring("how a run was made: written by ddem "
                                                        "into the resolved scenario, ignored "
                                                        "when read")},
                                {"type", jstring("object")}})}};
  }();
  return keys;
}

// `provenance` (how a run was made, which the runner appends to the resolved scenario) is
// accepted at the top level and ignored, so that a resolved scenario runs again as it is.
void read_scenario(const Reader& top, const Context& ctx, Scenario& s) {
  top.reject_unknown(top_keys(), "a map of scenario sections (specimen, material, time, ...)");
  s.title = top.optional_string("title", s.title);
  if (top.has("scheme")) s.scheme = top["scheme"].choice_of<Scheme>();
  s.specimen = read_specimen(top["specimen"], ctx);
  s.material = read_section(top["material"], material_fields());
  if (s.scheme == Scheme::converged && !s.material.deformable) {  // here too, for the file:line
    top["scheme"].fail_message(
        "expected 'lagged' for rigid particles (material.deformable is false: there is nothing "
        "to converge), got 'converged'");
  }
  if (top.has("damping")) s.damping = read_section(top["damping"], damping_fields());
  if (top.has("sets")) s.sets = read_sets(top["sets"]);
  if (top.has("constraints")) s.constraints = read_constraints(top["constraints"], s.sets);
  if (top.has("loads")) s.loads = read_loads(top["loads"], s.sets);
  if (top.has("initial_velocities"))
    s.initial_velocities = read_initial_velocities(top["initial_velocities"], s.sets);
  if (top.has("walls")) s.walls = read_walls(top["walls"]);
  s.time = read_section(top["time"], time_fields());
  if (top.has("neighbor")) s.neighbor = read_section(top["neighbor"], neighbor_fields());
  if (top.has("output")) s.output = read_section(top["output"], output_fields());
  if (top.has("monitor")) s.monitor = read_monitor(top["monitor"], s.sets);
  if (top.has("reference")) s.reference = read_reference(top["reference"]);
  if (top.has("partition")) s.partition = read_section(top["partition"], partition_fields());
  if (top.has("instability"))
    s.instability = read_section(top["instability"], instability_fields());
  if (top.has("checkpoint")) s.checkpoint = read_section(top["checkpoint"], checkpoint_fields());
  if (top.has("macro")) s.macro = read_macro(top["macro"], s.walls);
  if (top.has("lagged")) read_fields(top["lagged"], lagged_fields(), s);
  if (top.has("converged")) read_fields(top["converged"], converged_fields(), s);
  // `auto` picks the relaxation itself; the resolved scenario writes the default 1 back.
  if (s.scheme == Scheme::automatic && s.lagged_relaxation != 1.0) {
    std::ostringstream got;
    got << s.lagged_relaxation;
    top["lagged"]["relaxation"].fail_message(
        "expected no relaxation (or 1) with scheme: auto, which chooses the relaxation from "
        "the lagged iteration matrix at t = 0, got " +
        got.str() + " (set scheme: lagged to use this relaxation)");
  }
}

// ---------------------------------------------------------------------------------------------
// Resolved YAML: the sections in a fixed order, every default written out.

const char* axis_name(int axis) { return axis == 0 ? "x" : (axis == 1 ? "y" : "z"); }

void write_set(Writer& w, const SetSpec& s) {
  w.key(s.name) << YAML::Flow << YAML::BeginMap;
  switch (s.kind) {
    case SetSpec::Kind::layer:
    case SetSpec::Kind::plane:
      w.begin(s.kind == SetSpec::Kind::layer ? "layer" : "plane");
      w.word("axis", axis_name(s.axis));
      if (s.kind == SetSpec::Kind::layer) {
        w.word("side", s.layer_max ? "max" : "min");
      } else {
        w.num("value", s.value);
      }
      if (s.tolerance >= 0) w.num("tolerance", s.tolerance);
      w.end();
      break;
    case SetSpec::Kind::box:
      w.begin("box");
      w.vec("min", s.box_min);
      w.vec("max", s.box_max);
      w.end();
      break;
    case SetSpec::Kind::ids:
      w.key("ids") << YAML::Flow << YAML::BeginSeq;
      for (const auto id : s.ids) w.out << std::to_string(id);
      w.out << YAML::EndSeq;
      break;
    case SetSpec::Kind::all:
      w.flag("all", true);
      break;
  }
  w.out << YAML::EndMap;
}

void write_packing(Writer& w, const PackingSpec& p) {
  w.begin("packing");
  if (p.domain.shape == DomainSpec::Shape::cylinder) {
    w.begin("cylinder");
    w.num("diameter", p.domain.diameter);
    w.num("height", p.domain.height);
  } else {
    w.begin("box");
    w.vec("min", p.domain.min);
    w.vec("max", p.domain.max);
  }
  w.end();
  w.begin("radius");
  w.word("distribution", to_string(p.radius.kind));
  if (p.radius.kind != RadiusDistribution::uniform) {
    w.num("mean", p.radius.mean);
    w.num("std", p.radius.std_dev);
  }
  w.num("min", p.radius.min);
  w.num("max", p.radius.max);
  w.end();
  if (p.count > 0)
    w.integer("count", p.count);
  else
    w.num("porosity", p.porosity);
  w.integer("seed", static_cast<long long>(p.seed));
  w.integer("max_iterations", p.max_iterations);
  w.flag("gap_closing", p.gap_closing);
  w.end();
}

void write_specimen(Writer& w, const SpecimenSpec& s) {
  w.begin("specimen");
  if (s.lattice) {
    write_section(w, "lattice", lattice_fields(), *s.lattice);
  } else if (s.packing) {
    write_packing(w, *s.packing);
  } else {
    w.text("file", s.file);
  }
  w.num("max_overlap", s.max_overlap);
  w.end();
}

// Empty collections in flow style ("sets: {}"), the rest in block style.
YAML::EMITTER_MANIP block(bool empty) { return empty ? YAML::Flow : YAML::Block; }

/// sets, constraints, loads and initial_velocities: what the loading acts on and how.
void write_sets_and_loads(Writer& w, const Scenario& s) {
  YAML::Emitter& out = w.out;
  w.key("sets") << block(s.sets.empty()) << YAML::BeginMap;
  for (const auto& set : s.sets) write_set(w, set);
  out << YAML::EndMap;

  w.key("constraints") << block(s.constraints.empty()) << YAML::BeginSeq;
  for (const auto& c : s.constraints) {
    out << YAML::BeginMap;
    w.word("set", c.set);
    w.key("fix") << YAML::Flow << YAML::BeginSeq;
    for (int k = 0; k < 3; ++k) {
      if (c.fix & (1u << k)) out << axis_name(k);
    }
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq;

  w.key("loads") << block(s.loads.empty()) << YAML::BeginSeq;
  for (const auto& l : s.loads) {
    out << YAML::BeginMap;
    w.word("set", l.set);
    w.vec("direction", l.direction);
    w.key("curve") << YAML::Flow << YAML::BeginSeq;
    for (const auto& [t, f] : l.curve.points) {
      out << YAML::Flow << YAML::BeginSeq << format_number(t) << format_number(f) << YAML::EndSeq;
    }
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq;

  w.key("initial_velocities") << block(s.initial_velocities.empty()) << YAML::BeginSeq;
  for (const auto& v : s.initial_velocities) {
    out << YAML::BeginMap;
    w.word("set", v.set);
    w.vec("velocity", v.velocity);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
}

void write_walls(Writer& w, const std::vector<WallSpec>& walls) {
  const Fields<WallSpec> fields = wall_fields(nullptr);
  w.key("walls") << block(walls.empty()) << YAML::BeginSeq;
  for (const auto& wall : walls) {
    w.out << YAML::BeginMap;
    write_fields(w, fields, wall);
    w.out << YAML::EndMap;
  }
  w.out << YAML::EndSeq;
}

void write_monitor(Writer& w, const MonitorSpec& mon) {
  const bool shortening = !mon.top_set.empty() || !mon.bottom_set.empty();
  if (!shortening && !mon.probe_gid && !mon.probe_position) return;
  w.begin("monitor");
  if (shortening) {
    w.begin("shortening");
    w.word("top", mon.top_set);
    w.word("bottom", mon.bottom_set);
    w.word("axis", axis_name(mon.axis));
    w.end();
  }
  if (mon.probe_gid) {
    w.begin("probe");
    w.integer("id", *mon.probe_gid);
    w.end();
  } else if (mon.probe_position) {
    w.begin("probe");
    w.vec("position", *mon.probe_position);
    w.end();
  }
  w.end();
}

void write_macro(Writer& w, const MacroSpec& m) {
  w.begin("macro");
  w.text("plate", m.plate);
  w.text("base", m.base);
  w.word("axis", axis_name(m.axis));
  if (m.diameter > 0) {
    w.begin("cylinder");
    w.num("diameter", m.diameter);
    w.num("height", m.height);
    w.end();
  } else {
    w.word("cylinder", "auto");
  }
  w.integer("every", m.every);
  w.end();
}

void write_reference(Writer& w, const ReferenceSpec& ref) {
  if (!ref.shortening && !ref.probe_ux && ref.source.empty()) return;
  w.begin("reference");
  if (ref.shortening) w.num("shortening", *ref.shortening);
  if (ref.probe_ux) w.num("probe_ux", *ref.probe_ux);
  if (!ref.source.empty()) w.text("source", ref.source);
  if (ref.time) w.num("time", *ref.time);
  w.end();
}

std::string emit_resolved(const Scenario& s) {
  YAML::Emitter out;
  Writer w{out};
  out << YAML::BeginMap;
  w.text("title", s.title);
  w.word("scheme", to_string(s.scheme));
  write_specimen(w, s.specimen);
  write_section(w, "material", material_fields(), s.material);
  write_section(w, "damping", damping_fields(), s.damping);
  write_sets_and_loads(w, s);
  write_walls(w, s.walls);
  write_section(w, "time", time_fields(), s.time);
  write_section(w, "neighbor", neighbor_fields(), s.neighbor);
  write_section(w, "output", output_fields(), s.output);
  write_section(w, "lagged", lagged_fields(), s);
  write_section(w, "converged", converged_fields(), s);
  write_section(w, "partition", partition_fields(), s.partition);
  write_section(w, "instability", instability_fields(), s.instability);
  write_section(w, "checkpoint", checkpoint_fields(), s.checkpoint);
  // Optional parts that are unset are left out: they have no default value to write.
  write_monitor(w, s.monitor);
  if (s.macro) write_macro(w, *s.macro);
  write_reference(w, s.reference);
  out << YAML::EndMap;
  return "# resolved by ddem from " + s.file + "\n" + out.c_str() + "\n";
}

// Counts documents and remembers where each starts; no node tree is built.
struct DocumentStarts : YAML::EventHandler {
  std::vector<YAML::Mark> starts;
  void OnDocumentStart(const YAML::Mark& mark) override { starts.push_back(mark); }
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

std::string line_of(const std::string& name, const YAML::Mark& mark) {
  return name + ":" + std::to_string(mark.is_null() ? 1 : mark.line + 1);
}

YAML::Node load_document(const std::string& yaml, const std::string& name) {
  try {
    // yaml-cpp 0.7 never consumes a stray ',' at the top level: every further document is an
    // empty one at the same place, so YAML::LoadAll loops (and allocates) forever. Count the
    // documents first and stop when one starts where the previous one did.
    std::istringstream in(yaml);
    YAML::Parser parser(in);
    DocumentStarts docs;
    while (parser.HandleNextDocument(docs)) {
      const auto& s = docs.starts;
      if (s.size() >= 2 && s[s.size() - 1].pos == s[s.size() - 2].pos) {
        const auto at = static_cast<std::size_t>(s.back().pos);
        const std::string token = at < yaml.size() ? std::string(1, yaml[at]) : "end of file";
        throw InputError(line_of(name, s.back()) + ": YAML syntax error: unexpected '" + token +
                         "'");
      }
    }
    if (docs.starts.size() > 1) {
      throw InputError(line_of(name, docs.starts[1]) + ": expected a single YAML document, got " +
                       std::to_string(docs.starts.size()));
    }
    return YAML::Load(yaml);
  } catch (const YAML::DeepRecursion& e) {
    // yaml-cpp's own guard against stack overflow; its message just says "bad file".
    throw InputError(line_of(name, e.mark) + ": YAML syntax error: nesting deeper than " +
                     std::to_string(e.depth() - 1) + " levels");
  } catch (const YAML::ParserException& e) {
    throw InputError(line_of(name, e.mark) + ": YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw InputError(name + ": YAML error: " + e.msg);
  }
}

/// A `reference` without `time` is for the file's own time.end: that value is put in as
/// reference.time before the overrides, so that --set time.end=... does not move it.
void pin_reference_time(YAML::Node& root) {
  if (!root.IsMap()) return;
  const YAML::Node& croot = root;  // const lookups insert nothing
  const YAML::Node ref = croot["reference"], time = croot["time"];
  // A missing key gives an invalid node, on which only IsDefined() does not throw.
  if (!ref.IsDefined() || !time.IsDefined() || !ref.IsMap() || !time.IsMap()) return;
  if (ref["time"].IsDefined()) return;
  const YAML::Node end = time["end"];
  if (!end.IsDefined() || !end.IsScalar() || is_quoted(end)) return;
  const auto v = parse_double(end.Scalar());
  if (!v || !kPositive.ok(*v)) return;  // the validator reports time.end
  YAML::Node r = root["reference"];
  r["time"] = YAML::Load(end.Scalar());  // a plain scalar (tag "?"), as if the file had it
}

}  // namespace

Scenario parse_scenario_text(const std::string& yaml, const std::string& name,
                             const std::vector<std::string>& overrides) {
  Context ctx;
  ctx.file = name;
  ctx.base_dir = fs::path(name).parent_path();
  YAML::Node root = load_document(yaml, name);
  Scenario s;
  s.file = name;
  try {
    pin_reference_time(root);
    for (const auto& text : overrides) apply_override(root, text, ctx);
    read_scenario(Reader(ctx, root, "", ctx.locate("", root.Mark())), ctx, s);
    s.resolved_yaml = emit_resolved(s);
    s.where = KeyLocations(name);
    s.where.lines = std::move(ctx.seen);
  } catch (const YAML::Exception& e) {
    // Node access is not expected to throw after a successful load; if yaml-cpp does, it is
    // still bad input, not a crash.
    throw InputError(name + ": YAML error: " + e.msg);
  }
  return s;
}

std::string KeyLocations::operator()(const std::string& key) const {
  for (std::string k = key; !k.empty();) {
    if (const auto it = lines.find(k); it != lines.end()) return it->second;
    const auto dot = k.rfind('.');
    k = dot == std::string::npos ? std::string() : k.substr(0, dot);
  }
  return file;
}

std::string scenario_json_schema() {
  Json schema = jobject(
      {{"$schema", jstring("https://json-schema.org/draft/2020-12/schema")},
       {"title", jstring("ddem scenario")},
       {"description", jstring("A ddem scenario file (docs/scenario.md). Generated by `ddem "
                               "schema` from the validator's key tables: do not edit.")}});
  const Json top = object_schema(top_keys());
  schema.keys.insert(schema.keys.end(), top.keys.begin(), top.keys.end());
  schema.items.insert(schema.items.end(), top.items.begin(), top.items.end());
  std::string out;
  dump(schema, out, 0);
  return out + "\n";
}

namespace {

/// The largest scenario file read (docs/scenario.md, "Limits"): scenarios are a few kB.
constexpr std::size_t kMaxScenarioBytes = 16u << 20;

/// The text of a scenario file: a regular file (a FIFO, device or socket is refused without
/// blocking: opened non-blocking, checked with fstat) of at most kMaxScenarioBytes.
std::string read_scenario_file(const std::string& path) {
  const std::string head = "cannot open scenario file '" + path + "': ";
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw InputError(head + std::strerror(errno));
  struct stat st {};
  std::string problem;
  if (::fstat(fd, &st) != 0)
    problem = std::strerror(errno);
  else if (S_ISDIR(st.st_mode))
    problem = "it is a directory";
  else if (!S_ISREG(st.st_mode))
    problem = "not a regular file (a FIFO, device or socket)";
  else if (static_cast<std::uintmax_t>(st.st_size) > kMaxScenarioBytes)
    problem = std::to_string(st.st_size) + " bytes, expected at most " +
              std::to_string(kMaxScenarioBytes) + " (a scenario is a few kB)";
  std::string text;
  while (problem.empty()) {  // read with the cap, whatever the size said
    char buf[65536];
    const ssize_t got = ::read(fd, buf, sizeof buf);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) problem = std::string("read error: ") + std::strerror(errno);
    if (got <= 0) break;
    text.append(buf, static_cast<std::size_t>(got));
    if (text.size() > kMaxScenarioBytes)
      problem =
          "more than " + std::to_string(kMaxScenarioBytes) + " bytes (a scenario is a few kB)";
  }
  ::close(fd);
  if (!problem.empty()) throw InputError(head + problem);
  return text;
}

}  // namespace

Scenario parse_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  return parse_scenario_text(read_scenario_file(path), path, overrides);
}

}  // namespace ddem
