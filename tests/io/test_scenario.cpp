// Scenario parsing: values, defaults, overrides, the resolved-YAML round trip, and that every kind
// of bad input is reported as "<file>:<line>: key '<path>': expected <what>, got <found>".
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "test_paths.hpp"

namespace ddem {
namespace {

// Line numbers in the error tests refer to this text.
const std::string kMinimal =
    "specimen:\n"              // 1
    "  lattice:\n"             // 2
    "    counts: [2, 2, 3]\n"  // 3
    "    radius: 0.5\n"        // 4
    "material:\n"              // 5
    "  density: 2500\n"        // 6
    "  kn: 1.0e8\n"            // 7
    "time:\n"                  // 8
    "  end: 0.01\n";           // 9

const std::string kFull = R"(# a scenario using every key
title: "Column test"
scheme: lagged
specimen:
  lattice:
    type: face_centred_cubic
    counts: [2, 3, 4]
    radius: 0.5e-3
    spacing: 1.2e-3
    placement: origin
    origin: [1, 2, 3]
    jitter: 0.1
    radius_variation: 0.25
    seed: 12345678901234
material:
  density: 2500
  kn: 1.0e8
  kt_over_kn: 0.5
  xi_n: 0.1
  xi_t: 0.05
  friction: 0.3
  deformable: true
  E_p: 1e9
  nu_p: 0.25
  bond:
    enabled: true
    normal_strength: 100
    shear_strength: .inf
    gap_tolerance: 1e-3
    reference: touching
damping:
  alpha_t: 0.7
  alpha_r: 0.2
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min, tolerance: 1e-4}}
  mid: {plane: {axis: x, value: 0.5}}
  corner: {box: {min: [0, 0, 0], max: [1, 1, 1]}}
  few: {ids: [0, 5, 7]}
  everything: {all: true}
constraints:
  - {set: bottom, fix: [x, y, z]}
  - {set: mid, fix: [y]}
loads:
  - set: top
    direction: [0, 0, -2]
    curve: [[0, 0], [0.001, 10], [0.002, 10]]
walls:
  - name: plate
    point: [0, 0, 0]
    normal: [0, 0, 3]
    velocity: [0, 0, 0.1]
    kn: 1e7
    kt: 1e6
    xi_n: 0.2
    xi_t: 0.1
    friction: 0.4
  - point: [0, 0, 1]
    normal: [0, 0, -1]
    kn: 2e7
time:
  end: 0.01
  dt: 1e-7
  safety: 0.5
  force_dt: true
neighbor:
  skin: 0.3
  strain_margin: 0.05
output:
  directory: out/col
  snapshot_every: 100
  series_every: 10
  progress: false
  progress_interval: 5
monitor:
  shortening: {top: top, bottom: bottom, axis: y}
  probe: {position: [0, 0, 1]}
reference:
  shortening: 1.5e-5
  probe_ux: -2e-6
  source: "paper Fig. 7"
partition:
  enabled: false
  imbalance_threshold: 1.25
  every: 500
)";

// kMinimal with line `n` (1-based) replaced by `text` (which may hold several lines).
std::string edit(int n, const std::string& text) {
  std::istringstream in(kMinimal);
  std::string line, out;
  for (int i = 1; std::getline(in, line); ++i) out += (i == n ? text : line) + "\n";
  return out;
}

std::string error_of(const std::string& yaml, const std::vector<std::string>& overrides = {},
                     const std::string& name = "case.yaml") {
  try {
    parse_scenario_text(yaml, name, overrides);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << yaml;
  return {};
}

void expect_contains(const std::string& message, std::initializer_list<std::string> parts) {
  for (const auto& p : parts) {
    EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' not in: " << message;
  }
}

void expect_same(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.title, b.title);
  EXPECT_EQ(a.scheme, b.scheme);
  ASSERT_EQ(a.specimen.lattice.has_value(), b.specimen.lattice.has_value());
  if (a.specimen.lattice) {
    const auto &la = *a.specimen.lattice, &lb = *b.specimen.lattice;
    EXPECT_EQ(la.type, lb.type);
    EXPECT_EQ(la.counts, lb.counts);
    EXPECT_EQ(la.radius, lb.radius);
    EXPECT_EQ(la.spacing, lb.spacing);
    EXPECT_EQ(la.placement, lb.placement);
    EXPECT_EQ(la.origin, lb.origin);
    EXPECT_EQ(la.jitter, lb.jitter);
    EXPECT_EQ(la.radius_variation, lb.radius_variation);
    EXPECT_EQ(la.seed, lb.seed);
  }
  EXPECT_EQ(a.specimen.file, b.specimen.file);
  const auto &ma = a.material, &mb = b.material;
  EXPECT_EQ(ma.density, mb.density);
  EXPECT_EQ(ma.kn, mb.kn);
  EXPECT_EQ(ma.kt_over_kn, mb.kt_over_kn);
  EXPECT_EQ(ma.xi_n, mb.xi_n);
  EXPECT_EQ(ma.xi_t, mb.xi_t);
  EXPECT_EQ(ma.friction, mb.friction);
  EXPECT_EQ(ma.deformable, mb.deformable);
  EXPECT_EQ(ma.E_p, mb.E_p);
  EXPECT_EQ(ma.nu_p, mb.nu_p);
  EXPECT_EQ(ma.bond.normal_strength, mb.bond.normal_strength);
  EXPECT_EQ(ma.bond.shear_strength, mb.bond.shear_strength);
  EXPECT_EQ(ma.bond.gap_tolerance, mb.bond.gap_tolerance);
  EXPECT_EQ(ma.bond.reference, mb.bond.reference);
  EXPECT_EQ(ma.bond.enabled, mb.bond.enabled);
  EXPECT_EQ(a.damping.alpha_t, b.damping.alpha_t);
  EXPECT_EQ(a.damping.alpha_r, b.damping.alpha_r);
  ASSERT_EQ(a.sets.size(), b.sets.size());
  for (std::size_t i = 0; i < a.sets.size(); ++i) {
    const auto &sa = a.sets[i], &sb = b.sets[i];
    EXPECT_EQ(sa.name, sb.name);
    EXPECT_EQ(sa.kind, sb.kind);
    EXPECT_EQ(sa.axis, sb.axis);
    EXPECT_EQ(sa.layer_max, sb.layer_max);
    EXPECT_EQ(sa.value, sb.value);
    EXPECT_EQ(sa.tolerance, sb.tolerance);
    EXPECT_EQ(sa.box_min, sb.box_min);
    EXPECT_EQ(sa.box_max, sb.box_max);
    EXPECT_EQ(sa.ids, sb.ids);
  }
  ASSERT_EQ(a.constraints.size(), b.constraints.size());
  for (std::size_t i = 0; i < a.constraints.size(); ++i) {
    EXPECT_EQ(a.constraints[i].set, b.constraints[i].set);
    EXPECT_EQ(a.constraints[i].fix, b.constraints[i].fix);
  }
  ASSERT_EQ(a.loads.size(), b.loads.size());
  for (std::size_t i = 0; i < a.loads.size(); ++i) {
    EXPECT_EQ(a.loads[i].set, b.loads[i].set);
    EXPECT_EQ(a.loads[i].direction, b.loads[i].direction);
    EXPECT_EQ(a.loads[i].curve.points, b.loads[i].curve.points);
  }
  ASSERT_EQ(a.walls.size(), b.walls.size());
  for (std::size_t i = 0; i < a.walls.size(); ++i) {
    const auto &wa = a.walls[i], &wb = b.walls[i];
    EXPECT_EQ(wa.name, wb.name);
    EXPECT_EQ(wa.point, wb.point);
    EXPECT_EQ(wa.normal, wb.normal);
    EXPECT_EQ(wa.velocity, wb.velocity);
    EXPECT_EQ(wa.kn, wb.kn);
    EXPECT_EQ(wa.kt, wb.kt);
    EXPECT_EQ(wa.xi_n, wb.xi_n);
    EXPECT_EQ(wa.xi_t, wb.xi_t);
    EXPECT_EQ(wa.friction, wb.friction);
  }
  EXPECT_EQ(a.time.end, b.time.end);
  EXPECT_EQ(a.time.dt, b.time.dt);
  EXPECT_EQ(a.time.safety, b.time.safety);
  EXPECT_EQ(a.time.force_dt, b.time.force_dt);
  EXPECT_EQ(a.neighbor.skin, b.neighbor.skin);
  EXPECT_EQ(a.neighbor.strain_margin, b.neighbor.strain_margin);
  EXPECT_EQ(a.output.directory, b.output.directory);
  EXPECT_EQ(a.output.snapshot_every, b.output.snapshot_every);
  EXPECT_EQ(a.output.series_every, b.output.series_every);
  EXPECT_EQ(a.output.progress, b.output.progress);
  EXPECT_EQ(a.output.progress_interval, b.output.progress_interval);
  EXPECT_EQ(a.monitor.top_set, b.monitor.top_set);
  EXPECT_EQ(a.monitor.bottom_set, b.monitor.bottom_set);
  EXPECT_EQ(a.monitor.axis, b.monitor.axis);
  EXPECT_EQ(a.monitor.probe_gid, b.monitor.probe_gid);
  EXPECT_EQ(a.monitor.probe_position, b.monitor.probe_position);
  EXPECT_EQ(a.reference.shortening, b.reference.shortening);
  EXPECT_EQ(a.reference.probe_ux, b.reference.probe_ux);
  EXPECT_EQ(a.reference.source, b.reference.source);
  EXPECT_EQ(a.partition.enabled, b.partition.enabled);
  EXPECT_EQ(a.partition.imbalance_threshold, b.partition.imbalance_threshold);
  EXPECT_EQ(a.partition.every, b.partition.every);
}

// Everything after the "# resolved by ddem from <file>" line.
std::string body(const std::string& resolved) { return resolved.substr(resolved.find('\n') + 1); }

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// ---------------------------------------------------------------------------------------------
// Values and defaults

TEST(Scenario, FullScenarioParses) {
  const Scenario s = parse_scenario_text(kFull, "full.yaml");
  EXPECT_EQ(s.file, "full.yaml");
  EXPECT_EQ(s.title, "Column test");
  EXPECT_EQ(s.scheme, Scheme::lagged);
  ASSERT_TRUE(s.specimen.lattice);
  const LatticeSpec& l = *s.specimen.lattice;
  EXPECT_EQ(l.type, LatticeType::face_centred_cubic);
  EXPECT_EQ(l.counts, (std::array<int, 3>{2, 3, 4}));
  EXPECT_DOUBLE_EQ(l.radius, 0.5e-3);
  EXPECT_DOUBLE_EQ(l.spacing, 1.2e-3);
  EXPECT_EQ(l.placement, Placement::origin);
  EXPECT_EQ(l.origin, (Vec3{1, 2, 3}));
  EXPECT_EQ(l.jitter, 0.1);
  EXPECT_EQ(l.radius_variation, 0.25);
  EXPECT_EQ(l.seed, 12345678901234u);

  const MaterialSpec& m = s.material;
  EXPECT_EQ(m.density, 2500);
  EXPECT_EQ(m.kn, 1e8);
  EXPECT_EQ(m.kt_over_kn, 0.5);
  EXPECT_EQ(m.xi_n, 0.1);
  EXPECT_EQ(m.xi_t, 0.05);
  EXPECT_EQ(m.friction, 0.3);
  EXPECT_TRUE(m.deformable);
  EXPECT_EQ(m.E_p, 1e9);
  EXPECT_EQ(m.nu_p, 0.25);
  EXPECT_TRUE(m.bond.enabled);
  EXPECT_EQ(m.bond.normal_strength, 100);
  EXPECT_EQ(m.bond.shear_strength, kInf);
  EXPECT_EQ(m.bond.gap_tolerance, 1e-3);
  EXPECT_EQ(m.bond.reference, BondReference::touching);
  EXPECT_EQ(s.damping.alpha_t, 0.7);
  EXPECT_EQ(s.damping.alpha_r, 0.2);

  ASSERT_EQ(s.sets.size(), 6u);
  EXPECT_EQ(s.sets[0].name, "top");
  EXPECT_EQ(s.sets[0].kind, SetSpec::Kind::layer);
  EXPECT_EQ(s.sets[0].axis, 2);
  EXPECT_TRUE(s.sets[0].layer_max);
  EXPECT_EQ(s.sets[0].tolerance, -1);
  EXPECT_EQ(s.sets[1].name, "bottom");
  EXPECT_FALSE(s.sets[1].layer_max);
  EXPECT_EQ(s.sets[1].tolerance, 1e-4);
  EXPECT_EQ(s.sets[2].kind, SetSpec::Kind::plane);
  EXPECT_EQ(s.sets[2].axis, 0);
  EXPECT_EQ(s.sets[2].value, 0.5);
  EXPECT_EQ(s.sets[3].kind, SetSpec::Kind::box);
  EXPECT_EQ(s.sets[3].box_min, (Vec3{0, 0, 0}));
  EXPECT_EQ(s.sets[3].box_max, (Vec3{1, 1, 1}));
  EXPECT_EQ(s.sets[4].kind, SetSpec::Kind::ids);
  EXPECT_EQ(s.sets[4].ids, (std::vector<std::int64_t>{0, 5, 7}));
  EXPECT_EQ(s.sets[5].kind, SetSpec::Kind::all);
  EXPECT_EQ(s.sets[5].name, "everything");

  ASSERT_EQ(s.constraints.size(), 2u);
  EXPECT_EQ(s.constraints[0].set, "bottom");
  EXPECT_EQ(s.constraints[0].fix, 7);
  EXPECT_EQ(s.constraints[1].set, "mid");
  EXPECT_EQ(s.constraints[1].fix, 2);

  ASSERT_EQ(s.loads.size(), 1u);
  EXPECT_EQ(s.loads[0].set, "top");
  EXPECT_EQ(s.loads[0].direction, (Vec3{0, 0, -1}));
  ASSERT_EQ(s.loads[0].curve.points.size(), 3u);
  EXPECT_EQ(s.loads[0].curve.points[1], (std::pair<double, double>{0.001, 10}));

  ASSERT_EQ(s.walls.size(), 2u);
  EXPECT_EQ(s.walls[0].name, "plate");
  EXPECT_EQ(s.walls[0].normal, (Vec3{0, 0, 1}));
  EXPECT_EQ(s.walls[0].velocity, (Vec3{0, 0, 0.1}));
  EXPECT_EQ(s.walls[0].kn, 1e7);
  EXPECT_EQ(s.walls[0].kt, 1e6);
  EXPECT_EQ(s.walls[0].xi_n, 0.2);
  EXPECT_EQ(s.walls[0].xi_t, 0.1);
  EXPECT_EQ(s.walls[0].friction, 0.4);
  EXPECT_EQ(s.walls[1].name, "wall1");  // default name: position in the list
  EXPECT_EQ(s.walls[1].point, (Vec3{0, 0, 1}));
  EXPECT_EQ(s.walls[1].normal, (Vec3{0, 0, -1}));
  EXPECT_EQ(s.walls[1].velocity, (Vec3{}));
  EXPECT_EQ(s.walls[1].kt, 0);

  EXPECT_EQ(s.time.end, 0.01);
  EXPECT_EQ(s.time.dt, 1e-7);
  EXPECT_EQ(s.time.safety, 0.5);
  EXPECT_TRUE(s.time.force_dt);
  EXPECT_EQ(s.neighbor.skin, 0.3);
  EXPECT_EQ(s.neighbor.strain_margin, 0.05);
  EXPECT_EQ(s.output.directory, "out/col");
  EXPECT_EQ(s.output.snapshot_every, 100);
  EXPECT_EQ(s.output.series_every, 10);
  EXPECT_FALSE(s.output.progress);
  EXPECT_EQ(s.output.progress_interval, 5);
  EXPECT_EQ(s.monitor.top_set, "top");
  EXPECT_EQ(s.monitor.bottom_set, "bottom");
  EXPECT_EQ(s.monitor.axis, 1);
  EXPECT_FALSE(s.monitor.probe_gid);
  EXPECT_EQ(s.monitor.probe_position, (Vec3{0, 0, 1}));
  EXPECT_EQ(s.reference.shortening, 1.5e-5);
  EXPECT_EQ(s.reference.probe_ux, -2e-6);
  EXPECT_EQ(s.reference.source, "paper Fig. 7");
  EXPECT_FALSE(s.partition.enabled);
  EXPECT_EQ(s.partition.imbalance_threshold, 1.25);
  EXPECT_EQ(s.partition.every, 500);

  EXPECT_EQ(s.resolved_yaml.rfind("# resolved by ddem from full.yaml\n", 0), 0u);
}

TEST(Scenario, DefaultsAreApplied) {
  const Scenario s = parse_scenario_text(kMinimal, "min.yaml");
  EXPECT_EQ(s.title, "");
  EXPECT_EQ(s.scheme, Scheme::lagged);
  ASSERT_TRUE(s.specimen.lattice);
  EXPECT_EQ(s.specimen.lattice->type, LatticeType::simple_cubic);
  EXPECT_EQ(s.specimen.lattice->counts, (std::array<int, 3>{2, 2, 3}));
  EXPECT_EQ(s.specimen.lattice->spacing, 1.0);  // 2 radius
  EXPECT_EQ(s.specimen.lattice->placement, Placement::centred_xy);
  EXPECT_EQ(s.specimen.lattice->origin, (Vec3{}));
  EXPECT_EQ(s.specimen.lattice->jitter, 0);
  EXPECT_EQ(s.specimen.lattice->radius_variation, 0);
  EXPECT_EQ(s.specimen.lattice->seed, 1u);
  EXPECT_TRUE(s.specimen.file.empty());
  EXPECT_EQ(s.material.kn, 1e8);
  EXPECT_EQ(s.material.kt_over_kn, 0);
  EXPECT_EQ(s.material.xi_n, 0);
  EXPECT_EQ(s.material.xi_t, 0);
  EXPECT_EQ(s.material.friction, 0);
  EXPECT_FALSE(s.material.deformable);
  EXPECT_EQ(s.material.E_p, 0);
  EXPECT_EQ(s.material.nu_p, 0);
  EXPECT_TRUE(s.material.bond.enabled);
  EXPECT_EQ(s.material.bond.normal_strength, kInf);
  EXPECT_EQ(s.material.bond.shear_strength, kInf);
  EXPECT_EQ(s.material.bond.gap_tolerance, 1e-6);
  EXPECT_EQ(s.material.bond.reference, BondReference::initial);
  EXPECT_EQ(s.damping.alpha_t, 0);
  EXPECT_EQ(s.damping.alpha_r, 0);
  EXPECT_TRUE(s.sets.empty());
  EXPECT_TRUE(s.constraints.empty());
  EXPECT_TRUE(s.loads.empty());
  EXPECT_TRUE(s.walls.empty());
  EXPECT_EQ(s.time.end, 0.01);
  EXPECT_EQ(s.time.dt, 0);
  EXPECT_EQ(s.time.safety, 0.8);
  EXPECT_FALSE(s.time.force_dt);
  EXPECT_EQ(s.neighbor.skin, 0.2);
  EXPECT_EQ(s.neighbor.strain_margin, 0.02);
  EXPECT_EQ(s.output.directory, "ddem-out");
  EXPECT_EQ(s.output.snapshot_every, 0);
  EXPECT_EQ(s.output.series_every, 0);
  EXPECT_TRUE(s.output.progress);
  EXPECT_EQ(s.output.progress_interval, 2.0);
  EXPECT_TRUE(s.monitor.top_set.empty());
  EXPECT_FALSE(s.monitor.probe_gid);
  EXPECT_FALSE(s.monitor.probe_position);
  EXPECT_FALSE(s.reference.shortening);
  EXPECT_FALSE(s.reference.probe_ux);
  EXPECT_TRUE(s.reference.source.empty());
  EXPECT_TRUE(s.partition.enabled);
  EXPECT_EQ(s.partition.imbalance_threshold, 1.1);
  EXPECT_EQ(s.partition.every, 0);
}

// Randomised lattice keys and the partition section, alone and with limit values.
TEST(Scenario, RandomisedLatticeAndPartition) {
  const Scenario s = parse_scenario_text(
      edit(4, "    radius: 0.5\n    jitter: 0.499\n    radius_variation: 0\n    seed: 0") +
          "partition: {imbalance_threshold: .inf, every: 0}\n",
      "r.yaml");
  EXPECT_EQ(s.specimen.lattice->jitter, 0.499);
  EXPECT_EQ(s.specimen.lattice->radius_variation, 0);
  EXPECT_EQ(s.specimen.lattice->seed, 0u);
  EXPECT_TRUE(s.partition.enabled);
  EXPECT_EQ(s.partition.imbalance_threshold, kInf);
  EXPECT_EQ(s.partition.every, 0);
  const Scenario t = parse_scenario_text(
      kMinimal + "partition:\n  every: 100\n", "p.yaml",
      {"specimen.lattice.radius_variation=0.9", "specimen.lattice.seed=9223372036854775807",
       "partition.imbalance_threshold=1.000001"});
  EXPECT_EQ(t.specimen.lattice->radius_variation, 0.9);
  EXPECT_EQ(t.specimen.lattice->seed, 9223372036854775807u);
  EXPECT_EQ(t.partition.every, 100);
  EXPECT_EQ(t.partition.imbalance_threshold, 1.000001);
  // An empty section takes the defaults.
  const Scenario e = parse_scenario_text(kMinimal + "partition: {}\n", "e.yaml");
  EXPECT_TRUE(e.partition.enabled);
  EXPECT_EQ(e.partition.imbalance_threshold, 1.1);
}

TEST(Scenario, NumberSpellings) {
  const Scenario s =
      parse_scenario_text(edit(7,
                               "  kn: 1e8\n  bond: {normal_strength: inf, shear_strength: +.Inf}\n"
                               "  friction: 3\n  xi_n: +0.5"),
                          "n.yaml");
  EXPECT_EQ(s.material.kn, 1e8);
  EXPECT_EQ(s.material.bond.normal_strength, kInf);
  EXPECT_EQ(s.material.bond.shear_strength, kInf);
  EXPECT_EQ(s.material.friction, 3);
  EXPECT_EQ(s.material.xi_n, 0.5);
  EXPECT_EQ(parse_scenario_text(edit(9, "  end: 1\n  dt: auto"), "n.yaml").time.dt, 0);
  EXPECT_EQ(parse_scenario_text(edit(9, "  end: 1\n  dt: 2.5e-6"), "n.yaml").time.dt, 2.5e-6);
}

TEST(Scenario, ProbeById) {
  const Scenario s = parse_scenario_text(kMinimal + "monitor: {probe: {id: 42}}\n", "p.yaml");
  EXPECT_EQ(s.monitor.probe_gid, 42);
  EXPECT_FALSE(s.monitor.probe_position);
  EXPECT_TRUE(s.monitor.top_set.empty());
}

// reference.time defaults to the file's own time.end, fixed before the overrides: a run
// shortened with --set does not compare against values for the full run.
TEST(Scenario, ReferenceTimeIsTheFilesEndTime) {
  const std::string with_ref = kMinimal + "reference: {shortening: 1.0e-3}\n";
  const Scenario full = parse_scenario_text(with_ref, "r.yaml");
  ASSERT_TRUE(full.reference.time.has_value());
  EXPECT_EQ(*full.reference.time, 0.01);
  const Scenario shortened = parse_scenario_text(with_ref, "r.yaml", {"time.end=0.002"});
  EXPECT_EQ(shortened.time.end, 0.002);
  EXPECT_EQ(*shortened.reference.time, 0.01);
  // The resolved scenario carries it, so a rerun of it keeps the time.
  const Scenario again = parse_scenario_text(shortened.resolved_yaml, "again.yaml");
  EXPECT_EQ(*again.reference.time, 0.01);
  EXPECT_EQ(*parse_scenario_text(with_ref, "r.yaml", {"reference.time=0.005"}).reference.time,
            0.005);
  EXPECT_FALSE(parse_scenario_text(kMinimal, "n.yaml").reference.time.has_value());
  expect_contains(error_of(kMinimal + "reference: {time: -1}\n"),
                  {"key 'reference.time': expected a number > 0"});
}

// The provenance section the runner appends to the resolved scenario is accepted and ignored.
TEST(Scenario, ProvenanceSectionIsIgnored) {
  const std::string yaml =
      kMinimal + "provenance:\n  commit: \"abc\"\n  ranks: 4\n  overrides: [\"a=1\"]\n";
  const Scenario with = parse_scenario_text(yaml, "p.yaml");
  const Scenario without = parse_scenario_text(kMinimal, "p.yaml");
  EXPECT_EQ(with.resolved_yaml, without.resolved_yaml);
  EXPECT_EQ(with.resolved_yaml.find("provenance"), std::string::npos);
}

TEST(LoadCurve, PiecewiseLinearAndConstantBeyondEnds) {
  LoadCurve c;
  EXPECT_EQ(c.at(1.0), 0.0);
  c.points = {{1.0, 2.0}, {2.0, 4.0}, {4.0, 0.0}};
  EXPECT_EQ(c.at(0.0), 2.0);
  EXPECT_EQ(c.at(1.0), 2.0);
  EXPECT_DOUBLE_EQ(c.at(1.5), 3.0);
  EXPECT_EQ(c.at(2.0), 4.0);
  EXPECT_DOUBLE_EQ(c.at(3.0), 2.0);
  EXPECT_EQ(c.at(4.0), 0.0);
  EXPECT_EQ(c.at(10.0), 0.0);
  LoadCurve one;
  one.points = {{0.5, 7.0}};
  EXPECT_EQ(one.at(0.0), 7.0);
  EXPECT_EQ(one.at(9.0), 7.0);
}

// ---------------------------------------------------------------------------------------------
// Errors: file, line, key path and expectation

TEST(ScenarioErrors, UnknownTopLevelKey) {
  const std::string msg = error_of(kMinimal + "colour: red\n");
  expect_contains(msg, {"case.yaml:10: ", "key 'colour'", "unknown key 'colour'", "specimen",
                        "material", "reference"});
}

TEST(ScenarioErrors, UnknownNestedKey) {
  const std::string msg = error_of(edit(6, "  densty: 2500"));
  expect_contains(msg, {"case.yaml:6: ", "key 'material.densty'", "unknown key",
                        "[density, kn, kt_over_kn, xi_n, xi_t, friction, deformable, E_p, nu_p, "
                        "bond]"});
  expect_contains(error_of(edit(4, "    radius: 0.5\n    radios: 1")),
                  {"case.yaml:5: ", "key 'specimen.lattice.radios'", "unknown key", "spacing"});
}

// An unknown key names the nearest valid key at its place when one is close, and only then.
TEST(ScenarioErrors, DidYouMean) {
  expect_contains(error_of(edit(9, "  end: 0.01\n  safty: 0.5")),
                  {"case.yaml:10: ", "unknown key 'safty'; did you mean 'safety'?"});
  expect_contains(error_of(kMinimal, {"material.Density=1"}),
                  {"unknown key 'Density'; did you mean 'density'?"});
  expect_contains(error_of(kMinimal + "sets: {a: {layr: {axis: z, side: max}}}\n"),
                  {"unknown key 'layr'; did you mean 'layer'?"});
  const std::string far = error_of(kMinimal + "colour: red\n");
  EXPECT_EQ(far.find("did you mean"), std::string::npos) << far;
}

TEST(ScenarioErrors, WrongType) {
  expect_contains(error_of(edit(4, "    radius: big")),
                  {"case.yaml:4: ", "key 'specimen.lattice.radius'",
                   "expected a number in [1e-30, 1e30]", "got 'big'"});
  expect_contains(error_of(edit(3, "    counts: {x: 1}")),
                  {"case.yaml:3: ", "key 'specimen.lattice.counts'",
                   "expected a list of 3 integers", "got a map"});
  expect_contains(error_of(edit(3, "    counts: [2, 2.5, 3]")),
                  {"case.yaml:3: ", "key 'specimen.lattice.counts.1'", "expected an integer >= 1",
                   "got '2.5'"});
  // A quoted number is a string.
  expect_contains(error_of(edit(6, "  density: \"2500\"")),
                  {"case.yaml:6: ", "key 'material.density'", "expected a number in [1e-30, 1e30]",
                   "quoted string"});
  expect_contains(error_of(kMinimal.substr(0, kMinimal.find("material")) +
                           "material: [1, 2]\ntime:\n  end: 1\n"),
                  {"case.yaml:5: ", "key 'material'", "expected a map", "got a list of 2 items"});
  expect_contains(
      error_of(edit(7, "  kn: 1.0e8\n  deformable: maybe")),
      {"case.yaml:8: ", "key 'material.deformable'", "expected true or false", "got 'maybe'"});
}

TEST(ScenarioErrors, RadiusNotPositive) {
  for (const char* r : {"0", "-0.5"}) {
    expect_contains(error_of(edit(4, std::string("    radius: ") + r)),
                    {"case.yaml:4: ", "key 'specimen.lattice.radius'",
                     "expected a number in [1e-30, 1e30] (m)", std::string("got '") + r + "'"});
  }
}

TEST(ScenarioErrors, PoissonRatioOutOfRange) {
  for (const char* nu : {"0.5", "-1", "0.7"}) {
    expect_contains(error_of(edit(7, std::string("  kn: 1.0e8\n  nu_p: ") + nu)),
                    {"case.yaml:8: ", "key 'material.nu_p'", "expected a number in (-1, 0.5)",
                     std::string("got '") + nu + "'"});
  }
}

TEST(ScenarioErrors, YoungsModulus) {
  expect_contains(
      error_of(edit(7, "  kn: 1.0e8\n  E_p: 0")),
      {"case.yaml:8: ", "key 'material.E_p'", "expected a number in [1e-30, 1e30]", "got '0'"});
  expect_contains(
      error_of(edit(7, "  kn: 1.0e8\n  deformable: true\n  E_p: -1e9")),
      {"case.yaml:9: ", "key 'material.E_p'", "expected a number in [1e-30, 1e30]", "got '-1e9'"});
  // Missing while deformable: reported at the line of the parent map (material:, line 5).
  expect_contains(error_of(edit(7, "  kn: 1.0e8\n  deformable: true")),
                  {"case.yaml:5: ", "key 'material.E_p'", "expected a number in [1e-30, 1e30]",
                   "missing required key"});
}

TEST(ScenarioErrors, RandomisedLatticeOutOfRange) {
  const auto lattice_key = [](const std::string& line) {
    return error_of(edit(4, "    radius: 0.5\n" + line));
  };
  for (const char* j : {"0.5", "-0.1", "1", ".inf", ".nan"}) {
    expect_contains(
        lattice_key(std::string("    jitter: ") + j),
        {"case.yaml:5: ", "key 'specimen.lattice.jitter'",
         "expected a number in [0, 0.5) (fraction of spacing)", std::string("got '") + j + "'"});
  }
  for (const char* v : {"1", "-0.01", "2"}) {
    expect_contains(lattice_key(std::string("    radius_variation: ") + v),
                    {"case.yaml:5: ", "key 'specimen.lattice.radius_variation'",
                     "expected a number in [0, 1)", std::string("got '") + v + "'"});
  }
  for (const char* seed : {"-1", "1.5", "\"7\"", "[1]", "9223372036854775808"}) {
    expect_contains(lattice_key(std::string("    seed: ") + seed),
                    {"case.yaml:5: ", "key 'specimen.lattice.seed'", "expected an integer >= 0"});
  }
  expect_contains(lattice_key("    jiter: 0.1"),
                  {"case.yaml:5: ", "key 'specimen.lattice.jiter'", "unknown key", "jitter",
                   "radius_variation", "seed"});
}

TEST(ScenarioErrors, PartitionOutOfRange) {
  for (const char* t : {"1.0", "1", "0.5", "-2", "yes"}) {
    expect_contains(error_of(kMinimal + "partition:\n  imbalance_threshold: " + t + "\n"),
                    {"case.yaml:11: ", "key 'partition.imbalance_threshold'",
                     "expected a number > 1 or inf", std::string("got '") + t + "'"});
  }
  for (const char* n : {"-1", "2.5", "often"}) {
    expect_contains(error_of(kMinimal + "partition:\n  every: " + n + "\n"),
                    {"case.yaml:11: ", "key 'partition.every'", "expected an integer >= 0",
                     std::string("got '") + n + "'"});
  }
  expect_contains(error_of(kMinimal + "partition:\n  enabled: 1\n"),
                  {"case.yaml:11: ", "key 'partition.enabled'", "expected true or false"});
  expect_contains(error_of(kMinimal + "partition:\n  threshold: 2\n"),
                  {"case.yaml:11: ", "key 'partition.threshold'", "unknown key",
                   "[enabled, imbalance_threshold, every]"});
  expect_contains(error_of(kMinimal + "partition: [1]\n"),
                  {"case.yaml:10: ", "key 'partition'", "expected a map"});
  expect_contains(error_of(kMinimal, {"partition.every=-1"}),
                  {"--set partition.every: ", "key 'partition.every'", "got '-1'"});
}

TEST(ScenarioErrors, DensityNotPositive) {
  expect_contains(error_of(edit(6, "  density: -2500")),
                  {"case.yaml:6: ", "key 'material.density'",
                   "expected a number in [1e-30, 1e30] (kg/m^3)", "got '-2500'"});
}

TEST(ScenarioErrors, MissingRequired) {
  expect_contains(error_of(kMinimal.substr(0, kMinimal.find("time:"))),
                  {"case.yaml:1: ", "key 'time'", "expected a map", "missing required key"});
  expect_contains(error_of(edit(6, "  friction: 1")),
                  {"case.yaml:5: ", "key 'material.density'", "missing required key"});
  expect_contains(error_of(edit(4, "")),
                  {"case.yaml:2: ", "key 'specimen.lattice.radius'", "missing required key"});
  expect_contains(error_of("title: x\n"), {"case.yaml:1: ", "key 'specimen'", "missing"});
  expect_contains(error_of(""),
                  {"case.yaml:1: ", "expected a map of scenario sections", "got nothing"});
}

TEST(ScenarioErrors, SpecimenNeedsExactlyOneSource) {
  expect_contains(error_of(edit(4, "    radius: 0.5\n  file: x.csv")),
                  {"case.yaml:5: ", "key 'specimen.file'",
                   "exactly one of the keys [lattice, packing, file]", "got both"});
  expect_contains(error_of("specimen: {}\n" + kMinimal.substr(kMinimal.find("material"))),
                  {"case.yaml:1: ", "key 'specimen'", "got neither"});
}

TEST(ScenarioErrors, CurveTimesNotIncreasing) {
  const std::string sets = "sets:\n  top: {layer: {axis: z, side: max}}\n";  // lines 10-11
  const std::string msg = error_of(kMinimal + sets +
                                   "loads:\n"                                         // 12
                                   "  - set: top\n"                                   // 13
                                   "    curve: [[0, 0], [0.002, 1], [0.001, 2]]\n");  // 14
  expect_contains(
      msg, {"case.yaml:14: ", "key 'loads.0.curve.2.0'", "expected a time > 0.002", "got '0.001'"});
  expect_contains(error_of(kMinimal + sets +
                           "loads:\n  - set: top\n    curve:\n"
                           "      - [0, 0]\n      - [0, 1]\n"),
                  {"case.yaml:16: ", "key 'loads.0.curve.1.0'", "got '0'"});
  expect_contains(error_of(kMinimal + sets + "loads:\n  - set: top\n    curve: []\n"),
                  {"case.yaml:14: ", "key 'loads.0.curve'", "non-empty list"});
  expect_contains(error_of(kMinimal + sets + "loads:\n  - {set: top, curve: [[-1, 0]]}\n"),
                  {"case.yaml:13: ", "key 'loads.0.curve.0.0'", "a number >= 0", "got '-1'"});
  expect_contains(
      error_of(kMinimal + sets + "loads:\n  - {set: top, direction: [0, 0, 0], curve: [[0, 1]]}\n"),
      {"case.yaml:13: ", "key 'loads.0.direction'", "non-zero"});
}

TEST(ScenarioErrors, UndefinedSet) {
  const std::string sets = "sets:\n  top: {layer: {axis: z, side: max}}\n";  // lines 10-11
  expect_contains(error_of(kMinimal + sets + "constraints:\n  - {set: tpo, fix: [z]}\n"),
                  {"case.yaml:13: ", "key 'constraints.0.set'", "expected the name of a set",
                   "(top)", "got 'tpo'"});
  expect_contains(
      error_of(kMinimal + "monitor:\n  shortening: {top: a, bottom: b}\n"),
      {"case.yaml:11: ", "key 'monitor.shortening.top'", "none are defined", "got 'a'"});
  expect_contains(error_of(kMinimal + sets + "loads:\n  - {set: bottom, curve: [[0, 1]]}\n"),
                  {"case.yaml:13: ", "key 'loads.0.set'", "got 'bottom'"});
}

TEST(ScenarioErrors, BadSets) {
  expect_contains(error_of(kMinimal + "sets:\n  2top: {all: true}\n"),
                  {"case.yaml:11: ", "key 'sets.2top'", "[A-Za-z_][A-Za-z0-9_]*"});
  expect_contains(error_of(kMinimal + "sets:\n  a: {all: true, ids: [1]}\n"),
                  {"case.yaml:11: ", "key 'sets.a.ids'", "exactly one of the keys", "got both"});
  expect_contains(
      error_of(kMinimal + "sets:\n  a: {ball: true}\n"),
      {"case.yaml:11: ", "key 'sets.a.ball'", "unknown key", "[layer, plane, box, ids, all]"});
  expect_contains(error_of(kMinimal + "sets:\n  a: {box: {min: [0, 0, 1], max: [1, 1, 0]}}\n"),
                  {"case.yaml:11: ", "key 'sets.a.box.max'", "expected a corner"});
  expect_contains(error_of(kMinimal + "sets:\n  a: {ids: []}\n"),
                  {"case.yaml:11: ", "key 'sets.a.ids'", "non-empty list"});
  expect_contains(error_of(kMinimal + "sets:\n  a: {layer: {axis: w, side: max}}\n"),
                  {"case.yaml:11: ", "key 'sets.a.layer.axis'", "one of x | y | z", "got 'w'"});
  expect_contains(error_of(kMinimal + "sets:\n  a: {all: true}\n"
                                      "constraints:\n  - {set: a, fix: [x, x]}\n"),
                  {"case.yaml:13: ", "key 'constraints.0.fix.1'", "at most once"});
}

TEST(ScenarioErrors, DuplicateNames) {
  expect_contains(error_of(kMinimal + "walls:\n"
                                      "  - {name: plate, point: [0, 0, 0], normal: [0, 0, 1], "
                                      "kn: 1}\n"
                                      "  - {name: plate, point: [0, 0, 1], normal: [0, 0, -1], "
                                      "kn: 1}\n"),
                  {"case.yaml:12: ", "key 'walls.1.name'", "duplicate 'plate'"});
  expect_contains(error_of(edit(6, "  density: 1\n  density: 2")),
                  {"case.yaml:7: ", "key 'material.density'", "only once"});
}

TEST(ScenarioErrors, UnknownScheme) {
  const std::string deformable = edit(7, "  kn: 1.0e8\n  deformable: true\n  E_p: 1e9");
  EXPECT_EQ(ddem::parse_scenario_text(deformable + "scheme: converged\n", "case.yaml").scheme,
            Scheme::converged);
  expect_contains(error_of(kMinimal + "scheme: newton\n"),
                  {"case.yaml:10: ", "key 'scheme'", "one of lagged | converged", "got 'newton'"});
}

TEST(ScenarioErrors, BadOverrideSyntax) {
  EXPECT_EQ(error_of(kMinimal, {"material.density"}),
            "--set 'material.density': expected path.to.key=value");
  EXPECT_EQ(error_of(kMinimal, {"=5"}), "--set '=5': expected path.to.key=value");
  EXPECT_EQ(error_of(kMinimal, {"material..kn=5"}),
            "--set 'material..kn=5': expected path.to.key=value");
  EXPECT_EQ(error_of(kMinimal, {"material.kn.=5"}),
            "--set 'material.kn.=5': expected path.to.key=value");
  expect_contains(error_of(kMinimal, {"material.kn=[1, 2"}), {"--set 'material.kn=[1, 2'"});
  expect_contains(error_of(kMinimal + "sets: {a: {all: true}}\nloads:\n  - {set: a, curve: "
                                      "[[0, 1]]}\n",
                           {"loads.3.curve=[[0, 1]]"}),
                  {"--set 'loads.3.curve=[[0, 1]]'", "key 'loads.3'",
                   "expected a list index below 1", "got '3'"});
  expect_contains(error_of(kMinimal, {"time.end.x=1"}),
                  {"--set 'time.end.x=1'", "key 'time.end'", "expected a map or list"});
}

TEST(ScenarioErrors, OverrideOfUnknownKey) {
  expect_contains(
      error_of(kMinimal, {"material.colour=red"}),
      {"--set material.colour: ", "key 'material.colour'", "unknown key 'colour'", "density"});
  expect_contains(error_of(kMinimal, {"colour.x=red"}),
                  {"--set colour.x: ", "key 'colour'", "unknown key 'colour'"});
  // A bad value from an override is reported against the override, not a file line.
  expect_contains(error_of(kMinimal, {"material.density=-1"}),
                  {"--set material.density: ", "key 'material.density'",
                   "expected a number in [1e-30, 1e30]", "got '-1'"});
}

TEST(ScenarioErrors, MissingSpecimenFile) {
  const std::string dir = test::scratch_dir("scenario_missing_file");
  const std::string msg =
      error_of("specimen:\n  file: nope.csv\n" + kMinimal.substr(kMinimal.find("material")), {},
               dir + "/case.yaml");
  expect_contains(
      msg, {dir + "/case.yaml:2: ", "key 'specimen.file'",
            "expected an existing CSV or HDF5 particle file", "'nope.csv'", dir + "/nope.csv"});
}

TEST(ScenarioErrors, YamlSyntaxError) {
  expect_contains(error_of(edit(6, "  density: 2500: 3")), {"case.yaml:6: ", "YAML syntax error"});
  expect_contains(error_of(edit(6, "  density: [2500")), {"case.yaml:7: ", "YAML syntax error"});
}

// Found by fuzzing: yaml-cpp 0.7 never consumes a stray ',' at the top level, so reading all
// documents looped forever; now it is a syntax error at its line.
TEST(ScenarioErrors, StrayCommaIsASyntaxErrorNotAHang) {
  expect_contains(error_of(","), {"case.yaml:1: ", "YAML syntax error: unexpected ','"});
  expect_contains(error_of("# c\n, material: {}\n"), {"case.yaml:2: ", "unexpected ','"});
  expect_contains(error_of(kMinimal + "...\n,\n"), {"case.yaml:11: ", "unexpected ','"});
}

TEST(ScenarioErrors, MoreThanOneDocument) {
  expect_contains(error_of(kMinimal + "---\ntitle: x\n"),
                  {"case.yaml:10: ", "expected a single YAML document, got 2"});
  expect_contains(error_of(kMinimal + "---\n---\n"), {"got 3"});
}

// Deep nesting is refused by yaml-cpp's depth guard before the stack runs out.
TEST(ScenarioErrors, DeepNesting) {
  const std::string deep = "title: " + std::string(100000, '[') + std::string(100000, ']') + "\n";
  expect_contains(error_of(kMinimal + deep), {"case.yaml:10: ", "nesting deeper than"});
}

TEST(ScenarioErrors, ConvergedSchemeNeedsDeformableParticles) {
  expect_contains(error_of("scheme: converged\n" + kMinimal),
                  {"case.yaml:1: ", "key 'scheme'", "expected 'lagged' for rigid particles",
                   "got 'converged'"});
  expect_contains(error_of(kMinimal, {"scheme=converged"}),
                  {"--set scheme: ", "key 'scheme'", "expected 'lagged'"});
}

TEST(ScenarioErrors, UnreadableFile) {
  try {
    parse_scenario("/nonexistent/dir/x.yaml");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "cannot open scenario file '/nonexistent/dir/x.yaml': No such file or directory");
  }
}

// ---------------------------------------------------------------------------------------------
// Overrides, files, round trip

TEST(Scenario, OverridesChangeValues) {
  const Scenario s = parse_scenario_text(
      kFull, "full.yaml",
      {"material.density=3000", "time.dt=auto", "loads.0.curve=[[0, 1], [1, 2]]",
       "loads.0.curve.1.1=5", "sets.top.layer.side=min", "walls.1.name=lid", "neighbor.skin=0.5",
       "output.directory=elsewhere", "title=override"});
  EXPECT_EQ(s.material.density, 3000);
  EXPECT_EQ(s.time.dt, 0);
  ASSERT_EQ(s.loads[0].curve.points.size(), 2u);
  EXPECT_EQ(s.loads[0].curve.points[0], (std::pair<double, double>{0, 1}));
  EXPECT_EQ(s.loads[0].curve.points[1], (std::pair<double, double>{1, 5}));
  EXPECT_FALSE(s.sets[0].layer_max);
  EXPECT_EQ(s.walls[1].name, "lid");
  EXPECT_EQ(s.neighbor.skin, 0.5);
  EXPECT_EQ(s.output.directory, "elsewhere");
  EXPECT_EQ(s.title, "override");
  // Unchanged values stay.
  EXPECT_EQ(s.material.kn, 1e8);

  // New keys and sections may be created; the last override of a key wins.
  const Scenario m = parse_scenario_text(
      kMinimal, "min.yaml",
      {"damping.alpha_t=0.5", "material.bond.reference=touching", "time.end=2", "time.end=3"});
  EXPECT_EQ(m.damping.alpha_t, 0.5);
  EXPECT_EQ(m.material.bond.reference, BondReference::touching);
  EXPECT_EQ(m.time.end, 3);
  EXPECT_NE(m.resolved_yaml.find("alpha_t: 0.5"), std::string::npos);
}

TEST(Scenario, SpecimenFileIsResolvedAgainstTheScenarioDirectory) {
  const std::string dir = test::scratch_dir("scenario_specimen_file");
  std::filesystem::create_directories(dir + "/data");
  write_file(dir + "/data/p.csv", "0,0,0,0.5\n");
  const std::string text =
      "specimen:\n  file: data/p.csv\n" + kMinimal.substr(kMinimal.find("material"));
  write_file(dir + "/s.yaml", text);
  const Scenario s = parse_scenario(dir + "/s.yaml");
  EXPECT_FALSE(s.specimen.lattice);
  EXPECT_EQ(std::filesystem::path(s.specimen.file),
            std::filesystem::absolute(dir + "/data/p.csv").lexically_normal());
  EXPECT_EQ(s.file, dir + "/s.yaml");

  const Scenario again = parse_scenario_text(s.resolved_yaml, s.file);
  expect_same(s, again);
  EXPECT_EQ(again.resolved_yaml, s.resolved_yaml);
}

// The resolved scenario holds normalised directions; parsing it again must give the same bits
// (a restart re-parses it, and one ulp in a load direction made restarts drift).
TEST(Scenario, NormalisedDirectionsParseBackToTheSameBits) {
  const Scenario a = parse_scenario_text(
      kMinimal +
          "sets: {top: {layer: {axis: z, side: max}}}\n"
          "loads: [{set: top, direction: [0.3, 0.1, -1], curve: [[0, 0], [1, 1]]}]\n"
          "walls: [{point: [0, 0, 0], normal: [0.2, -0.7, 3.1], kn: 1.0e8}]\n",
      "dir.yaml");
  Scenario b = parse_scenario_text(a.resolved_yaml, "dir.yaml");
  for (int round = 0; round < 3; ++round) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(b.loads.at(0).direction[c], a.loads.at(0).direction[c]) << c;
      EXPECT_EQ(b.walls.at(0).normal[c], a.walls.at(0).normal[c]) << c;
    }
    b = parse_scenario_text(b.resolved_yaml, "dir.yaml");
  }
  EXPECT_NEAR(norm(a.loads[0].direction), 1.0, 1e-15);
  EXPECT_NEAR(a.walls[0].normal.z, 3.1 / std::sqrt(0.04 + 0.49 + 9.61), 1e-15);
}

TEST(Scenario, ResolvedYamlRoundTrips) {
  for (const std::string& text :
       {kFull, kMinimal, kMinimal + "monitor: {probe: {id: 3}}\n",
        kMinimal + "partition: {imbalance_threshold: .inf, every: 7}\n"}) {
    const Scenario a = parse_scenario_text(text, "rt.yaml", {"title=\"yes: no\""});
    const Scenario b = parse_scenario_text(a.resolved_yaml, "rt.yaml");
    expect_same(a, b);
    EXPECT_EQ(b.resolved_yaml, a.resolved_yaml);
    // Under another name only the comment line differs.
    const Scenario c = parse_scenario_text(a.resolved_yaml, "other.yaml");
    expect_same(a, c);
    EXPECT_EQ(c.resolved_yaml.rfind("# resolved by ddem from other.yaml\n", 0), 0u);
    EXPECT_EQ(body(c.resolved_yaml), body(a.resolved_yaml));
  }
  // Awkward values survive: inf strengths, tiny numbers, strings that look like other types.
  const Scenario a = parse_scenario_text(
      kFull, "rt.yaml",
      {"material.bond.normal_strength=.inf", "material.xi_n=0.1234567890123456789",
       "reference.source='123'", "output.directory='null'", "time.end=1e-300"});
  const Scenario b = parse_scenario_text(a.resolved_yaml, "rt.yaml");
  expect_same(a, b);
  EXPECT_EQ(b.reference.source, "123");
  EXPECT_EQ(b.output.directory, "null");
  EXPECT_EQ(b.time.end, 1e-300);
  // The new keys are written out explicitly, with their defaults too.
  const Scenario d = parse_scenario_text(kMinimal, "d.yaml");
  for (const char* key : {"jitter: 0", "radius_variation: 0", "seed: 1",
                          "partition:", "enabled: true", "imbalance_threshold: 1.1", "every: 0"}) {
    EXPECT_NE(d.resolved_yaml.find(key), std::string::npos) << key << "\n" << d.resolved_yaml;
  }
  const Scenario f = parse_scenario_text(kFull, "f.yaml");
  for (const char* key : {"jitter: 0.1", "radius_variation: 0.25", "seed: 12345678901234",
                          "enabled: false", "imbalance_threshold: 1.25", "every: 500"}) {
    EXPECT_NE(f.resolved_yaml.find(key), std::string::npos) << key << "\n" << f.resolved_yaml;
  }
  const Scenario big = parse_scenario_text(
      kMinimal, "b.yaml",
      {"specimen.lattice.seed=9223372036854775807", "partition.imbalance_threshold=.inf"});
  const Scenario big2 = parse_scenario_text(big.resolved_yaml, "b.yaml");
  expect_same(big, big2);
  EXPECT_EQ(big2.specimen.lattice->seed, 9223372036854775807u);
  EXPECT_EQ(big2.partition.imbalance_threshold, kInf);
}

}  // namespace
}  // namespace ddem
