// Dense random packings (include/ddem/specimen/packing.hpp), their scenario block
// (specimen.packing) and the specimen statistics (include/ddem/specimen/specimen_stats.hpp) against
// closed forms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>
#include <vector>

#include "ddem/specimen/packing.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/specimen/specimen_stats.hpp"

namespace ddem {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Specimen 1's radius distribution (Table 2) in a cylinder of diameter = height = d.
PackingSpec specimen1_cylinder(double d, double porosity) {
  PackingSpec p;
  p.domain.shape = DomainSpec::Shape::cylinder;
  p.domain.diameter = d;
  p.domain.height = d;
  p.radius.kind = RadiusDistribution::normal;
  p.radius.mean = 1.116637e-3;
  p.radius.std_dev = 0.240521e-3;
  p.radius.min = 0.39e-3;
  p.radius.max = 2.031e-3;
  p.porosity = porosity;
  return p;
}

PackingSpec small_box(std::uint64_t seed, double porosity = 0.38) {
  PackingSpec p;
  p.domain.shape = DomainSpec::Shape::box;
  p.domain.min = {-1e-3, 2e-3, 0};
  p.domain.max = {7e-3, 9e-3, 8e-3};
  p.radius.kind = RadiusDistribution::lognormal;
  p.radius.mean = 0.5e-3;
  p.radius.std_dev = 0.1e-3;
  p.radius.min = 0.25e-3;
  p.radius.max = 1e-3;
  p.porosity = porosity;
  p.seed = seed;
  return p;
}

bool bitwise_equal(const SpecimenParticles& a, const SpecimenParticles& b) {
  return a.size() == b.size() &&
         std::memcmp(a.x.data(), b.x.data(), a.size() * sizeof(Vec3)) == 0 &&
         std::memcmp(a.radius.data(), b.radius.data(), a.size() * sizeof(double)) == 0;
}

struct Moments {
  double mean, std_dev;
};

Moments moments(const std::vector<double>& v) {
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double sq = 0;
  for (double x : v) sq += (x - mean) * (x - mean);
  return {mean, std::sqrt(sq / static_cast<double>(v.size()))};
}

// ---- determinism

TEST(Packing, SameSeedBitwiseSameDifferentSeedDiffers) {
  const PackingResult a = generate_packing(small_box(7));
  const PackingResult b = generate_packing(small_box(7));
  ASSERT_GT(a.particles.size(), 500u);
  EXPECT_TRUE(bitwise_equal(a.particles, b.particles));
  const PackingResult c = generate_packing(small_box(8));
  EXPECT_FALSE(bitwise_equal(a.particles, c.particles));
  // build_specimen (what every rank calls) gives the same specimen.
  SpecimenSpec spec;
  spec.packing = small_box(7);
  EXPECT_TRUE(bitwise_equal(build_specimen(spec), a.particles));
}

// ---- radii

// Sample moments of 20000 draws against the requested distribution. The truncation to [min, max]
// lies beyond 5 standard deviations for normal and removes well under 0.1% of the lognormal
// mass here, so the parent's moments apply: the mean within 0.3% (about 6 standard errors), the
// standard deviation within 3%.
TEST(Packing, RadiusDistributionsMatchRequestedMoments) {
  PackingSpec p = small_box(3);
  p.count = 20000;
  p.domain.max = {1, 1, 1};  // large enough for any count: only the radii are drawn here
  p.radius = {RadiusDistribution::normal, 1e-3, 0.1e-3, 0.5e-3, 1.5e-3};
  const auto normal = draw_packing_radii(p);
  ASSERT_EQ(normal.size(), 20000u);
  Moments m = moments(normal);
  EXPECT_NEAR(m.mean, 1e-3, 3e-6);
  EXPECT_NEAR(m.std_dev, 0.1e-3, 3e-6);

  p.radius = {RadiusDistribution::lognormal, 1e-3, 0.3e-3, 0.1e-3, 10e-3};
  const auto lognormal = draw_packing_radii(p);
  m = moments(lognormal);
  EXPECT_NEAR(m.mean, 1e-3, 3e-6 * 3);
  EXPECT_NEAR(m.std_dev, 0.3e-3, 0.03 * 0.3e-3);
  // Lognormal is skewed to the right: the median lies below the mean, at mean / sqrt(1 + cov^2).
  std::vector<double> sorted = lognormal;
  std::nth_element(sorted.begin(), sorted.begin() + 10000, sorted.end());
  EXPECT_NEAR(sorted[10000], 1e-3 / std::sqrt(1.09), 0.01e-3);

  p.radius = {RadiusDistribution::uniform, 0, 0, 0.5e-3, 1.5e-3};
  const auto uniform = draw_packing_radii(p);
  m = moments(uniform);
  EXPECT_NEAR(m.mean, 1e-3, 0.01e-3);
  EXPECT_NEAR(m.std_dev, 1e-3 / std::sqrt(12.0), 0.02 * 1e-3 / std::sqrt(12.0));

  for (const auto* v : {&normal, &lognormal, &uniform}) {
    EXPECT_GE(*std::min_element(v->begin(), v->end()), v == &lognormal ? 0.1e-3 : 0.5e-3);
    EXPECT_LE(*std::max_element(v->begin(), v->end()), v == &lognormal ? 10e-3 : 1.5e-3);
  }
}

// Tight truncation: every radius within [min, max]; the solid volume just reaches the target.
TEST(Packing, RadiiWithinBoundsAndPorosityTarget) {
  PackingSpec p = small_box(11, 0.4);
  p.radius = {RadiusDistribution::normal, 0.5e-3, 0.3e-3, 0.4e-3,
              0.7e-3};  // most of the parent is cut away
  const PackingResult r = generate_packing(p);
  const auto& rad = r.particles.radius;
  EXPECT_GE(*std::min_element(rad.begin(), rad.end()), 0.4e-3);
  EXPECT_LE(*std::max_element(rad.begin(), rad.end()), 0.7e-3);
  const auto st = specimen_statistics(r.particles, p.domain, 0.05);
  const double last = 4.0 / 3.0 * kPi * std::pow(0.7e-3, 3) / domain_volume(p.domain);
  EXPECT_LE(st.porosity, 0.4);
  EXPECT_GT(st.porosity, 0.4 - last);
  // A fixed count instead of a porosity.
  p.count = 321;
  EXPECT_EQ(generate_packing(p).particles.size(), 321u);
}

// ---- geometry

// Loose packings (porosity 0.45, well above jamming) relax to overlaps below 1e-3 of the
// smaller radius, and every sphere lies inside the walls.
TEST(Packing, LoosePackingHasNoOverlapsAndStaysInside) {
  const PackingSpec box = small_box(5, 0.45);
  const PackingResult b = generate_packing(box);
  EXPECT_LT(b.max_overlap, 1e-3);
  const auto sb = specimen_statistics(b.particles, box.domain, 0.0);
  EXPECT_EQ(sb.outside, 0);
  EXPECT_LT(sb.max_overlap, 1e-3);
  EXPECT_NEAR(sb.max_overlap, b.max_overlap, 1e-12);

  PackingSpec cyl = specimen1_cylinder(16e-3, 0.45);
  cyl.domain.base = {1e-3, -2e-3, 0.5e-3};  // the library accepts any bottom centre
  const PackingResult c = generate_packing(cyl);
  EXPECT_LT(c.max_overlap, 1e-3);
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    const Vec3 x = c.particles.x[i];
    const double r = c.particles.radius[i];
    const double dx = x.x - 1e-3, dy = x.y + 2e-3;
    ASSERT_LE(std::sqrt(dx * dx + dy * dy) + r, 8e-3) << i;
    ASSERT_GE(x.z - r, 0.5e-3) << i;
    ASSERT_LE(x.z + r, 16.5e-3) << i;
  }
  EXPECT_EQ(specimen_statistics(c.particles, cyl.domain, 0.0).outside, 0);
  // Below jamming: neither the jammed growth nor the gap closing.
  EXPECT_FALSE(b.jammed);
  EXPECT_FALSE(b.gap_closing);
  EXPECT_FALSE(c.jammed);
}

// ---- dense packings (Table 2 porosity)

// Specimen 1's radius distribution scaled by 0.6 in a D = H = 12 mm cylinder (about 740
// particles) at Table 2's porosity 0.246246.
PackingSpec dense_small_specimen1() {
  PackingSpec p = specimen1_cylinder(12e-3, 0.246246);
  p.radius.mean *= 0.6;
  p.radius.std_dev *= 0.6;
  p.radius.min *= 0.6;
  p.radius.max *= 0.6;
  return p;
}

// Contacts per particle (gap <= tol (rho_i + rho_j) / 2), brute force.
std::vector<int> contact_degrees(const SpecimenParticles& s, double tol) {
  std::vector<int> degree(s.size(), 0);
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j) {
      const double gap = norm(s.x[j] - s.x[i]) - s.radius[i] - s.radius[j];
      if (gap <= tol * 0.5 * (s.radius[i] + s.radius[j])) ++degree[i], ++degree[j];
    }
  return degree;
}

// The dense path: porosity fixed by the draws (within the last sphere's volume below the
// target), jammed growth and gap closing taken, every sphere inside, and the bulk (spheres whose
// surface is at least 2 mean radii from every wall) at n_c >= 9.5 with contacts counted at a gap
// of 5% of the pair's mean radius: the issue-15 target (measured 10.6; the whole small specimen
// 9.24, its wall layer 8.6). The gap closing pulls pairs with gaps of 5-20% of their mean radius
// together: fewer than 0.3 of them per particle remain (measured 0.10; 1.0 without the gap
// closing). Mean overlap below 13% of the smaller radius (measured 11.7%), largest below 45%.
TEST(Packing, DenseSmallSpecimen1ReachesTable2PorosityAndCoordination) {
  const PackingSpec p = dense_small_specimen1();
  const PackingResult r = generate_packing(p);
  EXPECT_TRUE(r.jammed);
  EXPECT_TRUE(r.gap_closing);
  EXPECT_TRUE(r.converged);
  const auto st = specimen_statistics(r.particles, p.domain, 0.05);
  const double last = 4.0 / 3.0 * kPi * std::pow(p.radius.max, 3) / domain_volume(p.domain);
  EXPECT_LE(st.porosity, 0.246246);
  EXPECT_GT(st.porosity, 0.246246 - last);
  EXPECT_EQ(st.outside, 0);
  EXPECT_LT(st.mean_overlap, 0.13);
  // Below the solver's default specimen.max_overlap 0.5 (the overlap cap of the gap closing).
  EXPECT_LT(st.max_overlap, 0.45);
  const std::vector<int> degree = contact_degrees(r.particles, 0.05);
  long long sum = 0;
  EXPECT_EQ(std::accumulate(degree.begin(), degree.end(), sum), 2 * st.contacts);
  const double clear = 2.0 * st.mean_radius;
  double interior_sum = 0;
  int interior = 0;
  for (std::size_t i = 0; i < r.particles.size(); ++i) {
    const Vec3 x = r.particles.x[i];
    const double rho = r.particles.radius[i];
    if (std::hypot(x.x, x.y) + rho <= 6e-3 - clear && x.z - rho >= clear &&
        x.z + rho <= 12e-3 - clear) {
      interior_sum += degree[i];
      ++interior;
    }
  }
  ASSERT_GT(interior, 100);
  EXPECT_GE(interior_sum / interior, 9.5);
  int open_pairs = 0;
  const SpecimenParticles& s = r.particles;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j) {
      const double rel =
          (norm(s.x[j] - s.x[i]) - s.radius[i] - s.radius[j]) / (0.5 * (s.radius[i] + s.radius[j]));
      if (rel > 0.05 && rel < 0.2) ++open_pairs;
    }
  EXPECT_LT(static_cast<double>(open_pairs) / static_cast<double>(s.size()), 0.3);
  // The dense path is deterministic too.
  EXPECT_TRUE(bitwise_equal(generate_packing(p).particles, r.particles));

  // specimen.packing.gap_closing: false stops at the frictionless energy minimum: no gap
  // closing, fewer contacts at 5% and more near-gap pairs, the same radii and porosity.
  PackingSpec plain = p;
  plain.gap_closing = false;
  const PackingResult q = generate_packing(plain);
  EXPECT_TRUE(q.jammed);
  EXPECT_FALSE(q.gap_closing);
  const auto sq = specimen_statistics(q.particles, p.domain, 0.05);
  EXPECT_NEAR(sq.porosity, st.porosity, 1e-12);  // the same radii, summed in another order
  EXPECT_LT(sq.contacts, st.contacts);
}

// A small specimen-1 cylinder (D = H = 20 mm, about 600 particles) at porosity 0.36: walls take a
// larger share here than in the 50 mm specimen, so it is compressed past jamming and gets the
// gap closing. Stated figures (measured: 0.253 max / 0.061 mean overlap, n_c 8.32 at 5%; before
// the gap closing 0.155 / 0.036 and 6.80): n_c >= 8, max overlap < 0.3 and mean overlap < 0.07
// of the smaller radius, all spheres inside. The radius exchanges keep the radii a permutation
// of the drawn ones.
TEST(Packing, SmallSpecimen1CylinderReachesStatedDensity) {
  const PackingSpec p = specimen1_cylinder(20e-3, 0.36);
  int calls = 0;
  bool last_done = false;
  const PackingResult r = generate_packing(
      p,
      [&](const PackingProgress& q) {
        ++calls;
        last_done = q.done;
        EXPECT_GT(q.scale, 0.0);
        EXPECT_LE(q.scale, 1.0);
      },
      0.0);
  EXPECT_GE(calls, 2);
  EXPECT_TRUE(last_done);
  EXPECT_TRUE(r.converged);
  const auto st = specimen_statistics(r.particles, p.domain, 0.05);
  EXPECT_GT(st.particles, 500);
  EXPECT_LE(st.porosity, 0.36);
  EXPECT_GT(st.porosity, 0.355);
  EXPECT_GE(st.coordination, 8.0);
  EXPECT_LT(st.max_overlap, 0.3);
  EXPECT_LT(st.mean_overlap, 0.07);
  EXPECT_TRUE(r.gap_closing);
  EXPECT_EQ(st.outside, 0);
  EXPECT_GT(r.exchanges, 0);
  std::vector<double> drawn = draw_packing_radii(p), used = r.particles.radius;
  std::sort(drawn.begin(), drawn.end());
  std::sort(used.begin(), used.end());
  EXPECT_EQ(drawn, used);
}

TEST(Packing, InvalidSpecsAreRejected) {
  PackingSpec p = specimen1_cylinder(3e-3, 0.36);  // 2 rho_max = 4.06 mm > 3 mm
  try {
    generate_packing(p);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("specimen.packing.radius.max"), std::string::npos);
  }
  p = specimen1_cylinder(20e-3, 1.0);
  EXPECT_THROW(generate_packing(p), InputError);
  p = specimen1_cylinder(20e-3, 0.36);
  p.radius = {RadiusDistribution::normal, 1e-3, 1e-6, 1.5e-3, 1.6e-3};  // no mass in [min, max]
  try {
    draw_packing_radii(p);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("almost no probability"), std::string::npos);
  }
}

// ---- statistics against closed forms

// Simple cubic n x n x n, touching: 3 n^2 (n - 1) contacts, porosity 1 - pi/6 in the spheres'
// bounding box, no overlaps; with the tolerance above the second-neighbor gap (2 sqrt 2 - 2)
// = 0.83 rho the face diagonals count as well: + 6 n (n - 1)^2.
TEST(SpecimenStatistics, SimpleCubicClosedForms) {
  const int n = 6;
  const double rho = 0.5e-3;
  LatticeSpec l;
  l.counts = {n, n, n};
  l.radius = rho;
  const SpecimenParticles s = generate_lattice(l);
  const auto st = specimen_statistics(s, bounding_box_of_spheres(s), 1e-6);
  EXPECT_EQ(st.particles, n * n * n);
  EXPECT_EQ(st.contacts, 3 * n * n * (n - 1));
  EXPECT_DOUBLE_EQ(st.coordination, 2.0 * 3 * n * n * (n - 1) / (n * n * n));
  EXPECT_NEAR(st.porosity, 1 - kPi / 6, 1e-12);
  EXPECT_EQ(st.outside, 0);
  EXPECT_EQ(st.overlapping, 0);
  EXPECT_DOUBLE_EQ(st.mean_radius, rho);
  EXPECT_NEAR(st.std_dev, 0.0, 1e-15 * rho);
  EXPECT_DOUBLE_EQ(st.radius_ratio, 1.0);
  const auto wide = specimen_statistics(s, bounding_box_of_spheres(s), 0.9);
  EXPECT_EQ(wide.contacts, 3 * n * n * (n - 1) + 6 * n * (n - 1) * (n - 1));
  // The bounding box is [-6 rho, 6 rho]^2 x [-rho, 11 rho] for placement centred_xy.
  const DomainSpec box = bounding_box_of_spheres(s);
  EXPECT_NEAR(box.min.x, -6 * rho, 1e-15);
  EXPECT_NEAR(box.max.z, 11 * rho, 1e-15);
  // Inferred cylinder: axis through the x-y centre, diameter 2 (|corner| + rho).
  const DomainSpec cyl = bounding_cylinder_of_spheres(s);
  EXPECT_NEAR(cyl.diameter, 2 * (5 * std::sqrt(2.0) * rho + rho), 1e-15);
  EXPECT_NEAR(cyl.height, 12 * rho, 1e-15);
  EXPECT_NEAR(domain_volume(cyl), kPi / 4 * cyl.diameter * cyl.diameter * 12 * rho, 1e-20);
}

// Four spheres by hand: radii 1, 2, 3, 4 mm on the x axis.
TEST(SpecimenStatistics, HandComputedRadiiContactsOverlaps) {
  SpecimenParticles s;
  s.radius = {1e-3, 2e-3, 3e-3, 4e-3};
  // gaps: 0-1 touching (0), 1-2 overlap 0.5 mm, 2-3 gap 0.3 mm (tolerance 0.1: 0.35 mm counts).
  s.x = {{0, 0, 0}, {3e-3, 0, 0}, {7.5e-3, 0, 0}, {14.8e-3, 0, 0}};
  DomainSpec box;
  box.shape = DomainSpec::Shape::box;
  box.min = {-1e-3, -4e-3, -4e-3};
  box.max = {18.8e-3, 4e-3, 4e-3};  // sphere 3 just fits; x extent 19.8 mm
  const auto st = specimen_statistics(s, box, 0.1);
  EXPECT_DOUBLE_EQ(st.mean_radius, 2.5e-3);
  EXPECT_DOUBLE_EQ(st.min_radius, 1e-3);
  EXPECT_DOUBLE_EQ(st.max_radius, 4e-3);
  EXPECT_DOUBLE_EQ(st.radius_ratio, 4.0);
  EXPECT_NEAR(st.std_dev, std::sqrt(1.25) * 1e-3, 1e-18);  // (2.25 + 0.25 + 0.25 + 2.25) / 4
  EXPECT_NEAR(st.cov, std::sqrt(1.25) / 2.5, 1e-15);
  EXPECT_EQ(st.contacts, 3);
  EXPECT_DOUBLE_EQ(st.coordination, 1.5);
  EXPECT_EQ(st.overlapping, 1);
  EXPECT_NEAR(st.max_overlap, 0.5 / 2.0, 1e-12);  // relative to the smaller radius, 2 mm
  EXPECT_NEAR(st.mean_overlap, 0.25, 1e-12);
  EXPECT_EQ(specimen_statistics(s, box, 0.05).contacts, 2);  // 0.3 > 0.05 * 3.5 = 0.175 mm
  const double solid = 4.0 / 3.0 * kPi * (1 + 8 + 27 + 64) * 1e-9;
  EXPECT_NEAR(st.porosity, 1 - solid / (19.8e-3 * 8e-3 * 8e-3), 1e-12);
  // The lens of spheres 1 and 2 (radii 2, 3 mm, d = 4.5 mm) as two caps of heights h1, h2.
  const double d = 4.5e-3, r1 = 2e-3, r2 = 3e-3;
  const double h1 = (r2 - r1 + d) * (r2 + r1 - d) / (2 * d),
               h2 = (r1 - r2 + d) * (r1 + r2 - d) / (2 * d);
  const double lens = kPi * h1 * h1 * (3 * r1 - h1) / 3 + kPi * h2 * h2 * (3 * r2 - h2) / 3;
  EXPECT_NEAR(st.lens_volume, lens, 1e-12 * lens);
  EXPECT_NEAR(st.porosity_overlaps_once, 1 - (solid - lens) / (19.8e-3 * 8e-3 * 8e-3), 1e-12);
  EXPECT_EQ(st.outside, 0);
  box.max.x = 18.7e-3;
  EXPECT_EQ(specimen_statistics(s, box, 0.1).outside, 1);
  EXPECT_NE(format_statistics(st).find("Coordination number, n_c"), std::string::npos);
}

// ---- scenario block

const std::string kRest = "material: {density: 2500, kn: 1.0e8}\ntime: {end: 0.01}\n";

Scenario packing_scenario(const std::string& block) {
  return parse_scenario_text("specimen:\n  packing:\n" + block + kRest, "p.yaml");
}

std::string packing_error(const std::string& block) {
  try {
    packing_scenario(block);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(PackingScenario, ParsesCylinderAndBoxWithDefaults) {
  const Scenario s = packing_scenario(
      "    cylinder: {diameter: 0.05, height: 0.04}\n"
      "    radius: {distribution: normal, mean: 1.1e-3, cov: 0.2, min: 0.4e-3, max: 2e-3}\n");
  ASSERT_TRUE(s.specimen.packing);
  const PackingSpec& p = *s.specimen.packing;
  EXPECT_EQ(p.domain.shape, DomainSpec::Shape::cylinder);
  EXPECT_EQ(p.domain.diameter, 0.05);
  EXPECT_EQ(p.domain.height, 0.04);
  EXPECT_EQ(p.radius.kind, RadiusDistribution::normal);
  EXPECT_DOUBLE_EQ(p.radius.std_dev, 0.2 * 1.1e-3);
  EXPECT_EQ(p.porosity, 0.36);
  EXPECT_EQ(p.count, 0);
  EXPECT_EQ(p.seed, 1u);
  EXPECT_NE(s.resolved_yaml.find("packing"), std::string::npos);
  // The resolved YAML reads back to the same spec.
  const Scenario again = parse_scenario_text(s.resolved_yaml, "resolved.yaml");
  ASSERT_TRUE(again.specimen.packing);
  EXPECT_EQ(again.specimen.packing->radius.std_dev, p.radius.std_dev);
  EXPECT_EQ(again.specimen.packing->domain.height, 0.04);

  const Scenario b = packing_scenario(
      "    box: {min: [0, 0, 0], max: [0.01, 0.02, 0.03]}\n"
      "    radius: {distribution: uniform, min: 0.4e-3, max: 0.6e-3}\n"
      "    count: 500\n    seed: 9\n    max_iterations: 5000\n");
  const PackingSpec& q = *b.specimen.packing;
  EXPECT_EQ(q.domain.shape, DomainSpec::Shape::box);
  EXPECT_EQ(q.domain.max.z, 0.03);
  EXPECT_EQ(q.count, 500);
  EXPECT_EQ(q.seed, 9u);
  EXPECT_EQ(q.max_iterations, 5000);
  EXPECT_EQ(build_specimen(b.specimen).size(), 500u);
}

TEST(PackingScenario, StrictErrors) {
  const std::string cyl = "    cylinder: {diameter: 0.02, height: 0.02}\n";
  const std::string rad = "    radius: {mean: 1e-3, std: 1e-4, min: 0.5e-3, max: 1.5e-3}\n";
  auto has = [](const std::string& msg, std::initializer_list<std::string> parts) {
    for (const auto& p : parts)
      EXPECT_NE(msg.find(p), std::string::npos) << msg << "\n  lacks " << p;
  };
  has(packing_error(cyl + rad + "    porosty: 0.3\n"),
      {"p.yaml:5: ", "key 'specimen.packing.porosty'", "unknown key"});
  has(packing_error(rad), {"p.yaml:2: ", "key 'specimen.packing'", "[cylinder, box]", "neither"});
  has(packing_error(cyl + "    box: {min: [0, 0, 0], max: [1, 1, 1]}\n" + rad),
      {"p.yaml:4: ", "specimen.packing.box", "got both"});
  has(packing_error("    cylinder: {diameter: -1, height: 0.02}\n" + rad),
      {"p.yaml:3: ", "specimen.packing.cylinder.diameter", "expected a number > 0"});
  has(packing_error("    cylinder: {diameter: 0.02, heigth: 0.02}\n" + rad),
      {"specimen.packing.cylinder.heigth", "unknown key"});
  has(packing_error("    box: {min: [0, 0, 0], max: [1, -1, 1]}\n" + rad),
      {"specimen.packing.box.max", "expected a corner above min"});
  has(packing_error(cyl + rad + "    porosity: 1.5\n"),
      {"p.yaml:5: ", "specimen.packing.porosity", "(0, 1)"});
  has(packing_error(cyl + rad + "    porosity: 0.3\n    count: 10\n"),
      {"specimen.packing.count", "only one of the keys [porosity, count]"});
  has(packing_error(cyl + rad + "    count: 0\n"), {"specimen.packing.count", "integer >= 1"});
  has(packing_error(cyl + rad + "    seed: \"3\"\n"), {"specimen.packing.seed", "integer"});
  has(packing_error(cyl + "    radius: {mean: 1e-3, min: 0.5e-3, max: 1.5e-3}\n"),
      {"specimen.packing.radius", "[std, cov]", "neither"});
  has(packing_error(cyl +
                    "    radius: {mean: 1e-3, std: 1e-4, cov: 0.1, min: 0.5e-3, max: 1.5e-3}\n"),
      {"specimen.packing.radius.cov", "[std, cov]", "both"});
  has(packing_error(cyl + "    radius: {distribution: gamma, mean: 1e-3, std: 1e-4, min: 0.5e-3, "
                          "max: 1.5e-3}\n"),
      {"specimen.packing.radius.distribution", "uniform | normal | lognormal"});
  has(packing_error(cyl + "    radius: {distribution: uniform, mean: 1e-3, min: 0.5e-3, "
                          "max: 1.5e-3}\n"),
      {"specimen.packing.radius.mean", "uniform"});
  has(packing_error(cyl + "    radius: {mean: 1e-3, std: 1e-4, min: 0.5e-3, max: 0.4e-3}\n"),
      {"specimen.packing.radius.max", ">= radius.min"});
  has(packing_error(cyl + "    radius: {mean: 2e-3, std: 1e-4, min: 0.5e-3, max: 1.5e-3}\n"),
      {"specimen.packing.radius.mean", "[radius.min, radius.max]"});
  has(packing_error(cyl + "    radius: {mean: 1e-3, std: 1e-4, min: 0.5e-3, max: 15e-3}\n"),
      {"specimen.packing.radius.max", "half the smallest domain extent"});
  has(packing_error(cyl + rad + "    max_iterations: 10\n"),
      {"specimen.packing.max_iterations", "integer >= 1000"});
  std::string both = "(no error)";
  try {
    parse_scenario_text(
        "specimen:\n  lattice: {counts: [1, 1, 1], radius: 1}\n  packing:\n" + cyl + rad + kRest,
        "p.yaml");
  } catch (const InputError& e) {
    both = e.what();
  }
  has(both, {"p.yaml:3: ", "exactly one of the keys [lattice, packing, file]", "got both"});
}

}  // namespace
}  // namespace ddem
