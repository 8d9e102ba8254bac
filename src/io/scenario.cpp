// Scenario parsing: YAML text -> node tree -> overrides -> strict validation -> Scenario, and the
// Scenario back to a fully resolved YAML document.
#include "ddem/io/scenario.hpp"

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

// yaml-cpp tags quoted scalars "!" and plain ones "?"; a quoted "5" is a string, not a number.
bool is_quoted(const YAML::Node& n) { return n.Tag() == "!"; }

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined()) return "nothing (missing required key)";
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "nothing (an empty value)";
    case YAML::NodeType::Scalar:
      return is_quoted(n) ? "the quoted string \"" + n.Scalar() + "\"" : "'" + n.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(n.size()) + " items";
    case YAML::NodeType::Map:
      return "a map of " + std::to_string(n.size()) + " keys";
    default:
      return "an undefined value";
  }
}

std::string join(std::initializer_list<std::string_view> items, std::string_view sep = ", ") {
  std::string out;
  for (const auto& s : items) {
    if (!out.empty()) out += sep;
    out += s;
  }
  return out;
}

// A predicate on numbers with the words that describe it in messages.
struct Check {
  std::string_view what;
  bool (*ok)(double);
};

const Check kFinite{"a number", [](double x) { return std::isfinite(x); }};
const Check kPositive{"a number > 0", [](double x) { return std::isfinite(x) && x > 0; }};
const Check kNonNegative{"a number >= 0", [](double x) { return std::isfinite(x) && x >= 0; }};
const Check kStrength{"a number > 0 or inf", [](double x) { return x > 0; }};
const Check kFraction{"a number in [0, 1)", [](double x) { return x >= 0 && x < 1; }};
const Check kSafety{"a number in (0, 1]", [](double x) { return x > 0 && x <= 1; }};
const Check kPoisson{"a number in (-1, 0.5)", [](double x) { return x > -1 && x < 0.5; }};
const Check kJitter{"a number in [0, 0.5)", [](double x) { return x >= 0 && x < 0.5; }};
const Check kAboveOne{"a number > 1 or inf", [](double x) { return x > 1; }};

// ---------------------------------------------------------------------------------------------
// Where things are: file:line for parsed nodes, "--set path" for nodes an override put in place.

struct Context {
  std::string file;
  fs::path base_dir;                                   // for relative specimen files
  std::map<std::string, std::string> override_source;  // key path -> "--set a.b.c"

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
      : ctx_(&ctx), node_(std::move(node)), path_(std::move(path)), where_(std::move(where)) {}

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
  void reject_unknown(std::initializer_list<std::string_view> allowed,
                      const std::string& what = "a map") const;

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
    const std::string what = "one of " + join(options, " | ");
    if (!node_.IsScalar()) fail(what);
    const std::string s = node_.Scalar();
    if (std::find(options.begin(), options.end(), s) == options.end()) fail(what);
    return s;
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
  std::string optional_choice(const std::string& key, const std::string& def,
                              std::initializer_list<std::string_view> options) const {
    return has(key) ? (*this)[key].choice(options) : def;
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

void Reader::reject_unknown(std::initializer_list<std::string_view> allowed,
                            const std::string& what) const {
  for (const auto& e : entries(what)) {
    if (std::find(allowed.begin(), allowed.end(), e.key) == allowed.end()) {
      e.value.fail_message("expected a key among [" + join(allowed) + "], got unknown key '" +
                           e.key + "'");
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
// Sections

int to_int(long long v) { return static_cast<int>(v); }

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

LatticeSpec read_lattice(const Reader& r) {
  r.reject_unknown({"type", "counts", "radius", "spacing", "placement", "origin", "jitter",
                    "radius_variation", "seed"});
  LatticeSpec l;
  l.type = r.optional_choice("type", l.type,
                             {"simple_cubic", "body_centred_cubic", "face_centred_cubic"});
  const Reader counts = r["counts"];
  const std::string what = "a list of 3 integers [nx, ny, nz] >= 1";
  if (counts.list_size(what) != 3) counts.fail(what);
  for (int k = 0; k < 3; ++k) l.counts[k] = to_int(counts.item(k).integer(1));
  l.radius = r.required_number("radius", kPositive, "m");
  // Default: touching nearest neighbors for each lattice type (SC 2 rho, BCC cell 4 rho/sqrt 3,
  // FCC cell 2 sqrt 2 rho).
  const double touching = l.type == "body_centred_cubic"   ? 4.0 * l.radius / std::sqrt(3.0)
                          : l.type == "face_centred_cubic" ? 2.0 * std::sqrt(2.0) * l.radius
                                                           : 2.0 * l.radius;
  l.spacing = r.optional_number("spacing", touching, kPositive, "m");
  l.placement = r.optional_choice("placement", l.placement, {"centred_xy", "origin"});
  l.origin = r.optional_vec3("origin", l.origin, "m");
  l.jitter = r.optional_number("jitter", l.jitter, kJitter, "fraction of spacing");
  l.radius_variation = r.optional_number("radius_variation", l.radius_variation, kFraction);
  if (r.has("seed")) l.seed = static_cast<std::uint64_t>(r["seed"].integer(0, LLONG_MAX));
  return l;
}

RadiusDistributionSpec read_radius_distribution(const Reader& r) {
  r.reject_unknown({"distribution", "mean", "std", "cov", "min", "max"});
  RadiusDistributionSpec d;
  d.kind = r.optional_choice("distribution", d.kind, {"uniform", "normal", "lognormal"});
  d.min = r.required_number("min", kPositive, "m");
  d.max = r.required_number("max", kPositive, "m");
  if (d.max < d.min) r["max"].fail("a number >= radius.min = " + format_number(d.min) + " (m)");
  if (d.kind == "uniform") {
    for (const char* key : {"mean", "std", "cov"})
      if (r.has(key))
        r[key].fail_message("expected no '" + std::string(key) +
                            "' for the uniform distribution (uniform in [min, max]), got one");
    return d;
  }
  d.mean = r.required_number("mean", kPositive, "m");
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
  r.reject_unknown({"cylinder", "box", "radius", "porosity", "count", "seed", "max_iterations"});
  PackingSpec p;
  const bool cylinder = r.has("cylinder"), box = r.has("box");
  if (cylinder == box)
    (cylinder ? r["box"] : r)
        .fail_message("expected exactly one of the keys [cylinder, box], got " +
                      std::string(cylinder ? "both" : "neither"));
  double smallest_extent = 0;
  if (cylinder) {
    const Reader c = r["cylinder"];
    c.reject_unknown({"diameter", "height"});
    p.domain.shape = DomainSpec::Shape::cylinder;
    p.domain.diameter = c.required_number("diameter", kPositive, "m");
    p.domain.height = c.required_number("height", kPositive, "m");
    smallest_extent = std::min(p.domain.diameter, p.domain.height);
  } else {
    const Reader b = r["box"];
    b.reject_unknown({"min", "max"});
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
  const Check porosity{"a number in (0, 1)", [](double x) { return x > 0 && x < 1; }};
  p.porosity = r.optional_number("porosity", p.porosity, porosity);
  if (r.has("count")) p.count = r["count"].integer(1, 20'000'000);
  if (r.has("seed")) p.seed = static_cast<std::uint64_t>(r["seed"].integer(0, LLONG_MAX));
  if (r.has("max_iterations")) p.max_iterations = r["max_iterations"].integer(1000, 1'000'000'000);
  return p;
}

SpecimenSpec read_specimen(const Reader& r, const Context& ctx) {
  r.reject_unknown({"lattice", "packing", "file", "max_overlap"});
  SpecimenSpec s;
  s.max_overlap =
      r.optional_number("max_overlap", s.max_overlap,
                        Check{"a number in [0, 2]", [](double x) { return x >= 0 && x <= 2; }},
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
    s.lattice = read_lattice(r["lattice"]);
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

BondSpec read_bond(const Reader& r) {
  r.reject_unknown({"enabled", "normal_strength", "shear_strength", "gap_tolerance", "reference"});
  BondSpec b;
  b.enabled = r.optional_bool("enabled", b.enabled);
  b.normal_strength = r.optional_number("normal_strength", b.normal_strength, kStrength, "N");
  b.shear_strength = r.optional_number("shear_strength", b.shear_strength, kStrength, "N");
  b.gap_tolerance = r.optional_number("gap_tolerance", b.gap_tolerance, kNonNegative);
  b.reference = r.optional_choice("reference", b.reference, {"initial", "touching"});
  return b;
}

MaterialSpec read_material(const Reader& r) {
  r.reject_unknown({"density", "kn", "kt_over_kn", "xi_n", "xi_t", "friction", "deformable", "E_p",
                    "nu_p", "bond"});
  MaterialSpec m;
  m.density = r.required_number("density", kPositive, "kg/m^3");
  m.kn = r.required_number("kn", kPositive, "N/m");
  m.kt_over_kn = r.optional_number("kt_over_kn", m.kt_over_kn, kNonNegative);
  m.xi_n = r.optional_number("xi_n", m.xi_n, kNonNegative);
  m.xi_t = r.optional_number("xi_t", m.xi_t, kNonNegative);
  m.friction = r.optional_number("friction", m.friction, kNonNegative);
  m.deformable = r.optional_bool("deformable", m.deformable);
  if (m.deformable) {
    m.E_p = r.required_number("E_p", kPositive, "Pa; required when deformable is true");
  } else {
    m.E_p = r.optional_number("E_p", m.E_p, kPositive, "Pa");
  }
  m.nu_p = r.optional_number("nu_p", m.nu_p, kPoisson);
  if (r.has("bond")) m.bond = read_bond(r["bond"]);
  return m;
}

DampingSpec read_damping(const Reader& r) {
  r.reject_unknown({"alpha_t", "alpha_r"});
  DampingSpec d;
  d.alpha_t = r.optional_number("alpha_t", d.alpha_t, kFraction);
  d.alpha_r = r.optional_number("alpha_r", d.alpha_r, kFraction);
  return d;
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
  r.reject_unknown({"layer", "plane", "box", "ids", "all"}, what);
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
    p.reject_unknown({"axis", "side", "tolerance"});
    s.axis = p["axis"].axis();
    s.layer_max = p["side"].choice({"max", "min"}) == "max";
    s.tolerance = p.optional_number("tolerance", -1, kNonNegative, "m");
  } else if (kind == "plane") {
    s.kind = SetSpec::Kind::plane;
    p.reject_unknown({"axis", "value", "tolerance"});
    s.axis = p["axis"].axis();
    s.value = p.required_number("value", kFinite, "m");
    s.tolerance = p.optional_number("tolerance", -1, kNonNegative, "m");
  } else if (kind == "box") {
    s.kind = SetSpec::Kind::box;
    p.reject_unknown({"min", "max"});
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
    c.reject_unknown({"set", "fix"});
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
    l.reject_unknown({"set", "direction", "curve"});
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
    v.reject_unknown({"set", "velocity"});
    out.push_back({read_set_ref(v["set"], sets), v["velocity"].vec3("m/s")});
  }
  return out;
}

std::vector<WallSpec> read_walls(const Reader& r) {
  std::vector<WallSpec> out;
  const std::size_t n = r.list_size("a list of wall maps");
  for (std::size_t i = 0; i < n; ++i) {
    const Reader w = r.item(i);
    w.reject_unknown({"name", "point", "normal", "velocity", "kn", "kt", "xi_n", "xi_t", "friction",
                      "deformed_overlap"});
    WallSpec spec;
    spec.name = w.optional_string("name", "wall" + std::to_string(i));
    for (const auto& other : out) {
      if (other.name == spec.name) {
        w["name"].fail_message("expected a wall name not used by an earlier wall, got duplicate '" +
                               spec.name + "'");
      }
    }
    spec.point = w["point"].vec3("m");
    spec.normal = unit_vector(w["normal"]);
    spec.velocity = w.optional_vec3("velocity", spec.velocity, "m/s");
    spec.kn = w.required_number("kn", kPositive, "N/m");
    spec.kt = w.optional_number("kt", spec.kt, kNonNegative, "N/m");
    spec.xi_n = w.optional_number("xi_n", spec.xi_n, kNonNegative);
    spec.xi_t = w.optional_number("xi_t", spec.xi_t, kNonNegative);
    spec.friction = w.optional_number("friction", spec.friction, kNonNegative);
    spec.deformed_overlap = w.optional_bool("deformed_overlap", spec.deformed_overlap);
    out.push_back(spec);
  }
  return out;
}

TimeSpec read_time(const Reader& r) {
  r.reject_unknown({"end", "dt", "safety", "force_dt"});
  TimeSpec t;
  t.end = r.required_number("end", kPositive, "s");
  if (r.has("dt")) {
    const Reader dt = r["dt"];
    if (!(dt.node().IsScalar() && dt.node().Scalar() == "auto")) {
      const auto v = dt.node().IsScalar() && !is_quoted(dt.node())
                         ? parse_double(dt.node().Scalar())
                         : std::nullopt;
      if (!v || !kPositive.ok(*v)) dt.fail("auto or a number > 0 (s)");
      t.dt = *v;
    }
  }
  t.safety = r.optional_number("safety", t.safety, kSafety);
  t.force_dt = r.optional_bool("force_dt", t.force_dt);
  return t;
}

NeighborSpec read_neighbor(const Reader& r) {
  r.reject_unknown({"skin", "strain_margin"});
  NeighborSpec n;
  n.skin = r.optional_number("skin", n.skin, kPositive, "fraction of the smallest radius");
  n.strain_margin = r.optional_number("strain_margin", n.strain_margin, kNonNegative);
  return n;
}

OutputSpec read_output(const Reader& r) {
  r.reject_unknown(
      {"directory", "snapshot_every", "series_every", "progress", "progress_interval"});
  OutputSpec o;
  o.directory = r.optional_string("directory", o.directory);
  if (o.directory.empty()) r["directory"].fail("a non-empty directory path");
  o.snapshot_every = to_int(r.optional_integer("snapshot_every", o.snapshot_every, 0));
  o.series_every = to_int(r.optional_integer("series_every", o.series_every, 0));
  o.progress = r.optional_bool("progress", o.progress);
  o.progress_interval = r.optional_number("progress_interval", o.progress_interval, kPositive, "s");
  return o;
}

MonitorSpec read_monitor(const Reader& r, const std::vector<SetSpec>& sets) {
  r.reject_unknown({"shortening", "probe"});
  MonitorSpec m;
  if (r.has("shortening")) {
    const Reader s = r["shortening"];
    s.reject_unknown({"top", "bottom", "axis"});
    m.top_set = read_set_ref(s["top"], sets);
    m.bottom_set = read_set_ref(s["bottom"], sets);
    m.axis = s.has("axis") ? s["axis"].axis() : m.axis;
  }
  if (r.has("probe")) {
    const Reader p = r["probe"];
    p.reject_unknown({"id", "position"});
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

PartitionSpec read_partition(const Reader& r) {
  r.reject_unknown({"enabled", "imbalance_threshold", "every"});
  PartitionSpec p;
  p.enabled = r.optional_bool("enabled", p.enabled);
  p.imbalance_threshold = r.optional_number("imbalance_threshold", p.imbalance_threshold, kAboveOne,
                                            "max / mean per-rank work");
  p.every = to_int(r.optional_integer("every", p.every, 0));
  return p;
}

InstabilitySpec read_instability(const Reader& r) {
  r.reject_unknown({"energy_factor", "max_step_motion"});
  InstabilitySpec i;
  i.energy_factor = r.optional_number("energy_factor", i.energy_factor, kAboveOne,
                                      "times (initial energy + external work)");
  i.max_step_motion =
      r.optional_number("max_step_motion", i.max_step_motion,
                        Check{"a number in (0, 1]", [](double x) { return x > 0 && x <= 1; }},
                        "fraction of the smallest radius per step");
  return i;
}

CheckpointSpec read_checkpoint_spec(const Reader& r) {
  r.reject_unknown({"every", "interval", "at_end", "file"});
  CheckpointSpec c;
  c.every = to_int(r.optional_integer("every", c.every, 0));
  c.interval = r.optional_number("interval", c.interval, kNonNegative, "s of wall time");
  c.at_end = r.optional_bool("at_end", c.at_end);
  c.file = r.optional_string("file", c.file);
  if (c.file.empty()) r["file"].fail("a non-empty file name");
  return c;
}

MacroSpec read_macro(const Reader& r, const std::vector<WallSpec>& walls) {
  r.reject_unknown({"plate", "base", "axis", "cylinder", "every"});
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
  if (r.has("cylinder")) {
    const Reader c = r["cylinder"];
    if (!(c.node().IsScalar() && c.node().Scalar() == "auto")) {
      if (!c.node().IsMap()) c.fail("auto or a map {diameter, height} (m)");
      c.reject_unknown({"diameter", "height"});
      m.diameter = c.required_number("diameter", kPositive, "m");
      m.height = c.required_number("height", kPositive, "m");
    }
  }
  m.every = to_int(r.optional_integer("every", m.every, 0));
  return m;
}

ReferenceSpec read_reference(const Reader& r) {
  r.reject_unknown({"shortening", "probe_ux", "source"});
  ReferenceSpec ref;
  if (r.has("shortening")) ref.shortening = r["shortening"].number(kFinite, "m");
  if (r.has("probe_ux")) ref.probe_ux = r["probe_ux"].number(kFinite, "m");
  ref.source = r.optional_string("source", ref.source);
  return ref;
}

void read_scenario(const Reader& top, const Context& ctx, Scenario& s) {
  top.reject_unknown(
      {"title",       "scheme",  "specimen",           "material",  "damping", "sets",
       "constraints", "loads",   "initial_velocities", "walls",     "time",    "neighbor",
       "output",      "monitor", "reference",          "partition", "lagged",  "instability",
       "checkpoint",  "macro"},
      "a map of scenario sections (specimen, material, time, ...)");
  s.title = top.optional_string("title", s.title);
  if (top.has("scheme")) {
    const Reader scheme = top["scheme"];
    s.scheme = scheme.choice({"lagged", "converged"});
  }
  s.specimen = read_specimen(top["specimen"], ctx);
  s.material = read_material(top["material"]);
  if (s.scheme == "converged" && !s.material.deformable) {  // here too, for the file:line
    top["scheme"].fail_message(
        "expected 'lagged' for rigid particles (material.deformable is false: there is nothing "
        "to converge), got 'converged'");
  }
  if (top.has("damping")) s.damping = read_damping(top["damping"]);
  if (top.has("sets")) s.sets = read_sets(top["sets"]);
  if (top.has("constraints")) s.constraints = read_constraints(top["constraints"], s.sets);
  if (top.has("loads")) s.loads = read_loads(top["loads"], s.sets);
  if (top.has("initial_velocities"))
    s.initial_velocities = read_initial_velocities(top["initial_velocities"], s.sets);
  if (top.has("walls")) s.walls = read_walls(top["walls"]);
  s.time = read_time(top["time"]);
  if (top.has("neighbor")) s.neighbor = read_neighbor(top["neighbor"]);
  if (top.has("output")) s.output = read_output(top["output"]);
  if (top.has("monitor")) s.monitor = read_monitor(top["monitor"], s.sets);
  if (top.has("reference")) s.reference = read_reference(top["reference"]);
  if (top.has("partition")) s.partition = read_partition(top["partition"]);
  if (top.has("instability")) s.instability = read_instability(top["instability"]);
  if (top.has("checkpoint")) s.checkpoint = read_checkpoint_spec(top["checkpoint"]);
  if (top.has("macro")) s.macro = read_macro(top["macro"], s.walls);
  if (top.has("lagged")) {
    const Reader lagged = top["lagged"];
    lagged.reject_unknown({"relaxation"});
    s.lagged_relaxation = lagged.optional_number(
        "relaxation", s.lagged_relaxation,
        Check{"a number in (0, 1]", [](double x) { return x > 0 && x <= 1; }}, "");
  }
}

// ---------------------------------------------------------------------------------------------
// Resolved YAML. Numbers go out as their shortest exact text so that reading back is lossless;
// free-form strings are double-quoted so that values like "yes" or "1" stay strings. Set names
// are identifiers, which read back as strings when plain (the emitter quotes "null" itself).

class Writer {
 public:
  YAML::Emitter& out;

  void num(const char* key, double v) {
    out << YAML::Key << key << YAML::Value << format_number(v);
  }
  void integer(const char* key, long long v) {
    out << YAML::Key << key << YAML::Value << std::to_string(v);
  }
  void word(const char* key, const std::string& v) { out << YAML::Key << key << YAML::Value << v; }
  void text(const char* key, const std::string& v) {
    out << YAML::Key << key << YAML::Value << YAML::DoubleQuoted << v;
  }
  void flag(const char* key, bool v) {
    out << YAML::Key << key << YAML::Value << (v ? "true" : "false");
  }
  void vec(const char* key, const Vec3& v) {
    out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq << format_number(v.x)
        << format_number(v.y) << format_number(v.z) << YAML::EndSeq;
  }
  void begin(const char* key) { out << YAML::Key << key << YAML::Value << YAML::BeginMap; }
  void end() { out << YAML::EndMap; }
};

const char* axis_name(int axis) { return axis == 0 ? "x" : (axis == 1 ? "y" : "z"); }

void write_set(Writer& w, const SetSpec& s) {
  w.out << YAML::Key << s.name << YAML::Value << YAML::Flow << YAML::BeginMap;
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
      w.out << YAML::Key << "ids" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (const auto id : s.ids) w.out << std::to_string(id);
      w.out << YAML::EndSeq;
      break;
    case SetSpec::Kind::all:
      w.flag("all", true);
      break;
  }
  w.out << YAML::EndMap;
}

std::string emit_resolved(const Scenario& s) {
  YAML::Emitter out;
  Writer w{out};
  out << YAML::BeginMap;
  w.text("title", s.title);
  w.word("scheme", s.scheme);

  w.begin("specimen");
  if (s.specimen.lattice) {
    const LatticeSpec& l = *s.specimen.lattice;
    w.begin("lattice");
    w.word("type", l.type);
    out << YAML::Key << "counts" << YAML::Value << YAML::Flow << YAML::BeginSeq << l.counts[0]
        << l.counts[1] << l.counts[2] << YAML::EndSeq;
    w.num("radius", l.radius);
    w.num("spacing", l.spacing);
    w.word("placement", l.placement);
    w.vec("origin", l.origin);
    w.num("jitter", l.jitter);
    w.num("radius_variation", l.radius_variation);
    out << YAML::Key << "seed" << YAML::Value << std::to_string(l.seed);
    w.end();
  } else if (s.specimen.packing) {
    const PackingSpec& p = *s.specimen.packing;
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
    w.word("distribution", p.radius.kind);
    if (p.radius.kind != "uniform") {
      w.num("mean", p.radius.mean);
      w.num("std", p.radius.std_dev);
    }
    w.num("min", p.radius.min);
    w.num("max", p.radius.max);
    w.end();
    if (p.count > 0)
      out << YAML::Key << "count" << YAML::Value << std::to_string(p.count);
    else
      w.num("porosity", p.porosity);
    out << YAML::Key << "seed" << YAML::Value << std::to_string(p.seed);
    out << YAML::Key << "max_iterations" << YAML::Value << std::to_string(p.max_iterations);
    w.end();
  } else {
    w.text("file", s.specimen.file);
  }
  w.num("max_overlap", s.specimen.max_overlap);
  w.end();

  const MaterialSpec& m = s.material;
  w.begin("material");
  w.num("density", m.density);
  w.num("kn", m.kn);
  w.num("kt_over_kn", m.kt_over_kn);
  w.num("xi_n", m.xi_n);
  w.num("xi_t", m.xi_t);
  w.num("friction", m.friction);
  w.flag("deformable", m.deformable);
  if (m.deformable || m.E_p > 0) w.num("E_p", m.E_p);
  w.num("nu_p", m.nu_p);
  w.begin("bond");
  w.flag("enabled", m.bond.enabled);
  w.num("normal_strength", m.bond.normal_strength);
  w.num("shear_strength", m.bond.shear_strength);
  w.num("gap_tolerance", m.bond.gap_tolerance);
  w.word("reference", m.bond.reference);
  w.end();
  w.end();

  w.begin("damping");
  w.num("alpha_t", s.damping.alpha_t);
  w.num("alpha_r", s.damping.alpha_r);
  w.end();

  // Empty collections in flow style ("sets: {}"), the rest in block style.
  auto block = [](bool empty) { return empty ? YAML::Flow : YAML::Block; };
  out << YAML::Key << "sets" << YAML::Value << block(s.sets.empty()) << YAML::BeginMap;
  for (const auto& set : s.sets) write_set(w, set);
  out << YAML::EndMap;

  out << YAML::Key << "constraints" << YAML::Value << block(s.constraints.empty())
      << YAML::BeginSeq;
  for (const auto& c : s.constraints) {
    out << YAML::BeginMap;
    w.word("set", c.set);
    out << YAML::Key << "fix" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int k = 0; k < 3; ++k) {
      if (c.fix & (1u << k)) out << axis_name(k);
    }
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq;

  out << YAML::Key << "loads" << YAML::Value << block(s.loads.empty()) << YAML::BeginSeq;
  for (const auto& l : s.loads) {
    out << YAML::BeginMap;
    w.word("set", l.set);
    w.vec("direction", l.direction);
    out << YAML::Key << "curve" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& [t, f] : l.curve.points) {
      out << YAML::Flow << YAML::BeginSeq << format_number(t) << format_number(f) << YAML::EndSeq;
    }
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq;

  out << YAML::Key << "initial_velocities" << YAML::Value << block(s.initial_velocities.empty())
      << YAML::BeginSeq;
  for (const auto& v : s.initial_velocities) {
    out << YAML::BeginMap;
    w.word("set", v.set);
    w.vec("velocity", v.velocity);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;

  out << YAML::Key << "walls" << YAML::Value << block(s.walls.empty()) << YAML::BeginSeq;
  for (const auto& wall : s.walls) {
    out << YAML::BeginMap;
    w.text("name", wall.name);
    w.vec("point", wall.point);
    w.vec("normal", wall.normal);
    w.vec("velocity", wall.velocity);
    w.num("kn", wall.kn);
    w.num("kt", wall.kt);
    w.num("xi_n", wall.xi_n);
    w.num("xi_t", wall.xi_t);
    w.num("friction", wall.friction);
    w.flag("deformed_overlap", wall.deformed_overlap);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;

  w.begin("time");
  w.num("end", s.time.end);
  if (s.time.dt > 0) {
    w.num("dt", s.time.dt);
  } else {
    w.word("dt", "auto");
  }
  w.num("safety", s.time.safety);
  w.flag("force_dt", s.time.force_dt);
  w.end();

  w.begin("neighbor");
  w.num("skin", s.neighbor.skin);
  w.num("strain_margin", s.neighbor.strain_margin);
  w.end();

  w.begin("output");
  w.text("directory", s.output.directory);
  w.integer("snapshot_every", s.output.snapshot_every);
  w.integer("series_every", s.output.series_every);
  w.flag("progress", s.output.progress);
  w.num("progress_interval", s.output.progress_interval);
  w.end();

  w.begin("lagged");
  w.num("relaxation", s.lagged_relaxation);
  w.end();

  w.begin("partition");
  w.flag("enabled", s.partition.enabled);
  w.num("imbalance_threshold", s.partition.imbalance_threshold);
  w.integer("every", s.partition.every);
  w.end();

  w.begin("instability");
  w.num("energy_factor", s.instability.energy_factor);
  w.num("max_step_motion", s.instability.max_step_motion);
  w.end();

  w.begin("checkpoint");
  w.integer("every", s.checkpoint.every);
  w.num("interval", s.checkpoint.interval);
  w.flag("at_end", s.checkpoint.at_end);
  w.text("file", s.checkpoint.file);
  w.end();

  // Optional parts that are unset are left out: they have no default value to write.
  const MonitorSpec& mon = s.monitor;
  const bool shortening = !mon.top_set.empty() || !mon.bottom_set.empty();
  if (shortening || mon.probe_gid || mon.probe_position) {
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

  if (s.macro) {
    w.begin("macro");
    w.text("plate", s.macro->plate);
    w.text("base", s.macro->base);
    w.word("axis", axis_name(s.macro->axis));
    if (s.macro->diameter > 0) {
      w.begin("cylinder");
      w.num("diameter", s.macro->diameter);
      w.num("height", s.macro->height);
      w.end();
    } else {
      w.word("cylinder", "auto");
    }
    w.integer("every", s.macro->every);
    w.end();
  }

  const ReferenceSpec& ref = s.reference;
  if (ref.shortening || ref.probe_ux || !ref.source.empty()) {
    w.begin("reference");
    if (ref.shortening) w.num("shortening", *ref.shortening);
    if (ref.probe_ux) w.num("probe_ux", *ref.probe_ux);
    if (!ref.source.empty()) w.text("source", ref.source);
    w.end();
  }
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
    for (const auto& text : overrides) apply_override(root, text, ctx);
    read_scenario(Reader(ctx, root, "", ctx.locate("", root.Mark())), ctx, s);
    s.resolved_yaml = emit_resolved(s);
  } catch (const YAML::Exception& e) {
    // Node access is not expected to throw after a successful load; if yaml-cpp does, it is
    // still bad input, not a crash.
    throw InputError(name + ": YAML error: " + e.msg);
  }
  return s;
}

Scenario parse_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    throw InputError("cannot open scenario file '" + path + "': it is a directory");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw InputError("cannot open scenario file '" + path + "': " + std::strerror(errno));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    throw InputError("cannot open scenario file '" + path + "': read error");
  }
  return parse_scenario_text(text.str(), path, overrides);
}

}  // namespace ddem
