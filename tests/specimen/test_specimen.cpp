// Specimen construction (include/ddem/specimen/specimen.hpp): lattice counts, spacing, placement
// and nearest-neighbor distances (paper Section 5.1 simple cubic, Section 6.2 BCC specimen of 1386
// particles), and the CSV reader with its error messages.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "ddem/specimen/specimen.hpp"
#include "test_paths.hpp"

namespace ddem {
namespace {

LatticeSpec lattice(const std::string& type, std::array<int, 3> counts, double rho,
                    double spacing = 0, const std::string& placement = "centred_xy") {
  LatticeSpec l;
  l.type = parse_choice<LatticeType>(type).value();
  l.counts = counts;
  l.radius = rho;
  l.spacing = spacing;
  l.placement = parse_choice<Placement>(placement).value();
  return l;
}

struct Bounds {
  Vec3 lo, hi;
};

Bounds bounds(const SpecimenParticles& s) {
  Bounds b{s.x.at(0), s.x.at(0)};
  for (const auto& x : s.x)
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = std::min(b.lo[k], x[k]);
      b.hi[k] = std::max(b.hi[k], x[k]);
    }
  return b;
}

// Smallest centre distance over all pairs, and per particle the number of neighbors at that
// distance (within rel_tol).
double min_distance(const SpecimenParticles& s) {
  double d = std::numeric_limits<double>::max();
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j) d = std::min(d, norm(s.x[j] - s.x[i]));
  return d;
}

std::vector<int> neighbor_counts(const SpecimenParticles& s, double dist, double rel_tol) {
  std::vector<int> c(s.size(), 0);
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j)
      if (std::abs(norm(s.x[j] - s.x[i]) - dist) <= rel_tol * dist) {
        ++c[i];
        ++c[j];
      }
  return c;
}

// Number of particles per distinct z (layers), keyed by z rounded to 1e-9 m.
std::map<long long, int> layers(const SpecimenParticles& s) {
  std::map<long long, int> m;
  for (const auto& x : s.x) ++m[std::llround(x.z * 1e9)];
  return m;
}

// Simple cubic 3 x 4 x 5 at spacing 2.5 mm, centred_xy: 60 particles, exactly the lattice points
// {(i a - 2.5, j a - 3.75, k a) mm}, x-y centre at 0, bottom z = 0, all radii rho.
TEST(GenerateLattice, SimpleCubicCountsSpacingCentredXY) {
  const double rho = 1e-3, a = 2.5e-3;
  const SpecimenParticles s = generate_lattice(lattice("simple_cubic", {3, 4, 5}, rho, a));
  ASSERT_EQ(s.size(), 60u);
  ASSERT_EQ(s.radius.size(), 60u);
  for (double r : s.radius) EXPECT_EQ(r, rho);
  const Bounds b = bounds(s);
  EXPECT_NEAR(0.5 * (b.lo.x + b.hi.x), 0.0, 1e-15);
  EXPECT_NEAR(0.5 * (b.lo.y + b.hi.y), 0.0, 1e-15);
  EXPECT_NEAR(b.lo.z, 0.0, 1e-15);
  EXPECT_NEAR(b.hi.x - b.lo.x, 2 * a, 1e-15);
  EXPECT_NEAR(b.hi.y - b.lo.y, 3 * a, 1e-15);
  EXPECT_NEAR(b.hi.z - b.lo.z, 4 * a, 1e-15);
  // Every expected lattice point is present exactly once.
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 3; ++i) {
        const Vec3 e{i * a - a, j * a - 1.5 * a, k * a};
        const auto hits = std::count_if(s.x.begin(), s.x.end(),
                                        [&](const Vec3& x) { return norm(x - e) < 1e-12; });
        EXPECT_EQ(hits, 1) << i << " " << j << " " << k;
      }
  EXPECT_NEAR(min_distance(s), a, 1e-15);
}

// Default spacing 2 rho (touching, Section 5.1); the paper's 9 x 9 x 20 column has 1620
// particles and its mid planes x = 0, y = 0 carry particles (odd counts, centred).
TEST(GenerateLattice, SimpleCubicDefaultSpacingPaperColumn) {
  const double rho = 1e-3;
  const SpecimenParticles s = generate_lattice(lattice("simple_cubic", {9, 9, 20}, rho));
  ASSERT_EQ(s.size(), 1620u);
  const Bounds b = bounds(s);
  EXPECT_NEAR(b.hi.x, 8 * rho, 1e-15);
  EXPECT_NEAR(b.lo.x, -8 * rho, 1e-15);
  EXPECT_NEAR(b.hi.z, 38 * rho, 1e-14);
  const auto on_x0 =
      std::count_if(s.x.begin(), s.x.end(), [](const Vec3& x) { return std::abs(x.x) < 1e-12; });
  EXPECT_EQ(on_x0, 9 * 20);
  const auto l = layers(s);
  EXPECT_EQ(l.size(), 20u);
  for (const auto& [z, n] : l) EXPECT_EQ(n, 81) << z;
}

// "origin" placement: the lowest corner at the given origin.
TEST(GenerateLattice, OriginPlacement) {
  LatticeSpec l = lattice("simple_cubic", {2, 3, 2}, 0.5e-3, 0, "origin");
  l.origin = {1.0, -2.0, 0.25};
  const Bounds b = bounds(generate_lattice(l));
  EXPECT_NEAR(b.lo.x, 1.0, 1e-15);
  EXPECT_NEAR(b.lo.y, -2.0, 1e-15);
  EXPECT_NEAR(b.lo.z, 0.25, 1e-15);
  EXPECT_NEAR(b.hi.y, -2.0 + 2e-3, 1e-15);
}

// BCC with counts [9, 9, 10] (paper Section 6.2): 1386 = 10 layers of 81 + 9 layers of 64;
// nearest distance 2 rho (touching along body diagonals, cell 4 rho / sqrt 3), each cell centre
// touching its 8 corners.
TEST(GenerateLattice, BodyCentredCubicPaperSpecimen) {
  const double rho = 1e-3;
  const SpecimenParticles s = generate_lattice(lattice("body_centred_cubic", {9, 9, 10}, rho));
  ASSERT_EQ(s.size(), 1386u);
  const auto l = layers(s);
  ASSERT_EQ(l.size(), 19u);
  int n81 = 0, n64 = 0;
  for (const auto& [z, n] : l) {
    n81 += n == 81;
    n64 += n == 64;
  }
  EXPECT_EQ(n81, 10);
  EXPECT_EQ(n64, 9);
  EXPECT_NEAR(min_distance(s), 2 * rho, 1e-12 * rho);
  const auto nb = neighbor_counts(s, 2 * rho, 1e-9);
  EXPECT_EQ(*std::max_element(nb.begin(), nb.end()), 8);
  // Every cell centre (8 x 8 x 9) and every interior corner site (7 x 7 x 8) has 8.
  EXPECT_EQ(std::count(nb.begin(), nb.end(), 8), 8 * 8 * 9 + 7 * 7 * 8);
  const Bounds b = bounds(s);
  EXPECT_NEAR(b.lo.z, 0.0, 1e-15);
  EXPECT_NEAR(0.5 * (b.lo.x + b.hi.x), 0.0, 1e-15);
  EXPECT_NEAR(b.hi.x - b.lo.x, 8 * 4 * rho / std::sqrt(3.0), 1e-14);
}

// FCC with counts [3, 3, 3]: 63 sites (even-parity points of the 5 x 5 x 5 half-grid); nearest
// distance a / sqrt 2 = 2 rho with the default cell 2 sqrt 2 rho; interior sites have 12.
TEST(GenerateLattice, FaceCentredCubicNearestDistance) {
  const double rho = 0.7e-3;
  const SpecimenParticles s = generate_lattice(lattice("face_centred_cubic", {3, 3, 3}, rho));
  ASSERT_EQ(s.size(), 63u);
  EXPECT_NEAR(min_distance(s), 2 * rho, 1e-12 * rho);
  const auto nb = neighbor_counts(s, 2 * rho, 1e-9);
  EXPECT_EQ(*std::max_element(nb.begin(), nb.end()), 12);
  // Unit cell [2, 2, 2]: 8 corners + 6 face centres.
  EXPECT_EQ(generate_lattice(lattice("face_centred_cubic", {2, 2, 2}, rho)).size(), 14u);
}

// Unknown lattice type (a value outside the enum): InputError.
TEST(GenerateLattice, UnknownTypeThrows) {
  LatticeSpec l = lattice("simple_cubic", {2, 2, 2}, 1e-3);
  l.type = static_cast<LatticeType>(99);
  EXPECT_THROW(generate_lattice(l), InputError);
}

// ---------------------------------------------------------------- randomised lattices

// The documented generator, written out again from its description (specimen.hpp): splitmix64
// with state = seed, u = 2 ((x >> 11) 2^-53) - 1, four draws per particle: r, x, y, z.
struct ReferenceSplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    state += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double u() { return 2.0 * (static_cast<double>(next() >> 11) * 0x1.0p-53) - 1.0; }
};

LatticeSpec random_lattice(const std::string& type, std::array<int, 3> counts, double rho,
                           double spacing, double jitter, double variation, std::uint64_t seed,
                           const std::string& placement = "origin") {
  LatticeSpec l = lattice(type, counts, rho, spacing, placement);
  l.jitter = jitter;
  l.radius_variation = variation;
  l.seed = seed;
  return l;
}

bool same(const SpecimenParticles& a, const SpecimenParticles& b) {
  return a.x == b.x && a.radius == b.radius;
}

// The reference stream itself is splitmix64: the published first outputs for seed 0
// (Vigna, prng.di.unimi.it/splitmix64.c).
TEST(RandomisedLattice, ReferenceGeneratorIsSplitMix64) {
  ReferenceSplitMix64 g{0};
  EXPECT_EQ(g.next(), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(g.next(), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(g.next(), 0x06C45D188009454Full);
}

// Golden check: the first particle's radius is rho * fma(v, u_0, 1) with u_0 the first draw of
// splitmix64(seed), exactly; with jitter, its centre moves by fma(j a, u_k, .) with the next three.
TEST(RandomisedLattice, FirstParticleMatchesTheDocumentedGenerator) {
  const double rho = 1e-3, a = 2.1e-3, v = 0.3, j = 0.2;
  for (const std::uint64_t seed : {std::uint64_t{1}, std::uint64_t{42}, ~std::uint64_t{0}}) {
    ReferenceSplitMix64 g{seed};
    const double ur = g.u();
    const SpecimenParticles s =
        generate_lattice(random_lattice("simple_cubic", {1, 1, 1}, rho, a, j, v, seed));
    ASSERT_EQ(s.size(), 1u);
    EXPECT_EQ(s.radius[0], rho * std::fma(v, ur, 1.0)) << seed;
    EXPECT_NE(s.radius[0], rho);
    // One particle placed at the origin: the jitter is removed again by the placement.
    EXPECT_EQ(s.x[0], (Vec3{0, 0, 0}));
    // With two particles along x the second one's jitter is visible relative to the first.
    ReferenceSplitMix64 h{seed};
    double u[8];
    for (double& x : u) x = h.u();
    const SpecimenParticles t =
        generate_lattice(random_lattice("simple_cubic", {2, 1, 1}, rho, a, j, v, seed));
    const double p0x = std::fma(j * a, u[1], 0.0), p1x = std::fma(j * a, u[5], a);
    const double p0y = std::fma(j * a, u[2], 0.0), p1y = std::fma(j * a, u[6], 0.0);
    EXPECT_EQ(t.x[1].x - t.x[0].x, (p1x - std::min(p0x, p1x)) - (p0x - std::min(p0x, p1x)));
    EXPECT_EQ(t.x[0].y, p0y - std::min(p0y, p1y));
    EXPECT_EQ(t.x[1].y, p1y - std::min(p0y, p1y));
    EXPECT_EQ(t.radius[0], s.radius[0]);
    EXPECT_EQ(t.radius[1], rho * std::fma(v, u[4], 1.0));
  }
}

// jitter 0 and radius_variation 0: the perfect lattice, bit for bit, whatever the seed.
TEST(RandomisedLattice, OffMeansThePerfectLatticeExactly) {
  const double rho = 1e-3, a = 2.5e-3;
  const SpecimenParticles s =
      generate_lattice(random_lattice("simple_cubic", {3, 4, 5}, rho, a, 0, 0, 987654321));
  ASSERT_EQ(s.size(), 60u);
  std::size_t n = 0;
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 3; ++i, ++n) {
        EXPECT_EQ(s.x[n], (Vec3{i * a, j * a, k * a})) << n;
        EXPECT_EQ(s.radius[n], rho) << n;
      }
  for (const char* type : {"simple_cubic", "body_centred_cubic", "face_centred_cubic"})
    for (const char* placement : {"origin", "centred_xy"}) {
      EXPECT_TRUE(
          same(generate_lattice(lattice(type, {3, 3, 4}, rho, 0, placement)),
               generate_lattice(random_lattice(type, {3, 3, 4}, rho, 0, 0, 0, 5, placement))))
          << type << " " << placement;
    }
}

// Jitter j: every centre within j * spacing (per coordinate) of its lattice site, some displaced;
// spacing is the SC centre distance or the BCC/FCC cell size. Checked twice: without the
// reference generator (the placement shift is common to all particles, so per coordinate the
// displacements spread over at most 2 j a), and with it (local jittered sites, then placement).
TEST(RandomisedLattice, JitterStaysWithinItsBound) {
  const double rho = 1e-3, j = 0.3;
  for (const char* type : {"simple_cubic", "body_centred_cubic", "face_centred_cubic"}) {
    const LatticeSpec perfect_spec = lattice(type, {5, 4, 6}, rho, 0, "origin");
    const SpecimenParticles perfect = generate_lattice(perfect_spec);
    const double a = std::string(type) == "simple_cubic"         ? 2 * rho
                     : std::string(type) == "body_centred_cubic" ? 4 * rho / std::sqrt(3.0)
                                                                 : 2 * std::sqrt(2.0) * rho;
    const LatticeSpec spec = random_lattice(type, {5, 4, 6}, rho, 0, j, 0, 2024);
    const SpecimenParticles s = generate_lattice(spec);
    ASSERT_EQ(s.size(), perfect.size());
    EXPECT_EQ(s.radius, perfect.radius);  // variation 0: radii untouched
    // Placement holds for the jittered centres: lowest corner of the bounding box at the origin.
    const Bounds b = bounds(s);
    EXPECT_EQ(b.lo, (Vec3{0, 0, 0})) << type;
    for (int k = 0; k < 3; ++k) {
      double lo = kInf, hi = -kInf;
      for (std::size_t i = 0; i < s.size(); ++i) {
        const double d = s.x[i][k] - perfect.x[i][k];
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
      EXPECT_LE(hi - lo, 2 * j * a * (1 + 1e-12)) << type << " axis " << k;
      EXPECT_GT(hi - lo, 0.5 * j * a) << type << " axis " << k;  // displaced, and broadly
    }
    // With the reference generator: local sites perfect + fma(j a, u, .), then the shift.
    ReferenceSplitMix64 g{2024};
    std::vector<Vec3> local(s.size());
    Vec3 lo{kInf, kInf, kInf};
    int displaced = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      g.u();  // radius factor, drawn even though radius_variation is 0
      for (int k = 0; k < 3; ++k) {
        local[i][k] = std::fma(j * a, g.u(), perfect.x[i][k]);
        EXPECT_LE(std::abs(local[i][k] - perfect.x[i][k]), j * a) << type << " " << i;
        lo[k] = std::min(lo[k], local[i][k]);
      }
      displaced += local[i] != perfect.x[i];
    }
    EXPECT_GT(displaced, 0);
    for (std::size_t i = 0; i < s.size(); ++i) EXPECT_EQ(s.x[i], local[i] + (Vec3{} - lo)) << i;
  }
  // centred_xy with jitter: x-y centre of the bounding box at 0, lowest centre at z = 0.
  const Bounds c = bounds(
      generate_lattice(random_lattice("simple_cubic", {4, 5, 6}, rho, 0, j, 0.1, 3, "centred_xy")));
  EXPECT_NEAR(0.5 * (c.lo.x + c.hi.x), 0.0, 1e-15);
  EXPECT_NEAR(0.5 * (c.lo.y + c.hi.y), 0.0, 1e-15);
  EXPECT_EQ(c.lo.z, 0.0);
}

// radius_variation v: radii in [rho (1 - v), rho (1 + v)], mean within 5 % of rho (1000
// particles), centres untouched when jitter is 0.
TEST(RandomisedLattice, RadiusVariationRangeAndMean) {
  const double rho = 1e-3, v = 0.4;
  const SpecimenParticles perfect =
      generate_lattice(lattice("simple_cubic", {10, 10, 10}, rho, 2.5e-3, "origin"));
  const SpecimenParticles s =
      generate_lattice(random_lattice("simple_cubic", {10, 10, 10}, rho, 2.5e-3, 0, v, 7));
  ASSERT_EQ(s.size(), 1000u);
  EXPECT_EQ(s.x, perfect.x);
  double sum = 0, lo = kInf, hi = 0;
  for (double r : s.radius) {
    EXPECT_GE(r, rho * (1 - v));
    EXPECT_LE(r, rho * (1 + v));
    sum += r;
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  EXPECT_NEAR(sum / 1000, rho, 0.05 * rho);
  EXPECT_GT(hi - lo, v * rho);  // actually spread, not a constant factor
}

// Four draws per particle whatever is on: turning one option on leaves the other's values alone.
TEST(RandomisedLattice, OptionsDrawIndependently) {
  const double rho = 1e-3;
  const auto make = [&](double j, double v) {
    return generate_lattice(random_lattice("body_centred_cubic", {4, 4, 4}, rho, 0, j, v, 11));
  };
  const SpecimenParticles both = make(0.2, 0.3), jitter_only = make(0.2, 0),
                          radii_only = make(0, 0.3);
  EXPECT_EQ(both.x, jitter_only.x);
  EXPECT_EQ(both.radius, radii_only.radius);
}

// Same seed: bitwise identical; another seed: different centres and radii.
TEST(RandomisedLattice, SeedDeterminesTheSpecimen) {
  const auto make = [](std::uint64_t seed) {
    return generate_lattice(
        random_lattice("face_centred_cubic", {4, 4, 4}, 1e-3, 0, 0.1, 0.2, seed, "centred_xy"));
  };
  const SpecimenParticles a = make(99), b = make(99), c = make(100), z = make(0);
  EXPECT_TRUE(same(a, b));
  EXPECT_NE(a.x, c.x);
  EXPECT_NE(a.radius, c.radius);
  EXPECT_NE(a.radius, z.radius);
  // Via build_specimen too (what every rank calls).
  SpecimenSpec spec;
  spec.lattice =
      random_lattice("face_centred_cubic", {4, 4, 4}, 1e-3, 0, 0.1, 0.2, 99, "centred_xy");
  EXPECT_TRUE(same(build_specimen(spec), a));
}

// Out-of-range options given directly (not through the scenario parser): InputError.
TEST(RandomisedLattice, OutOfRangeThrows) {
  for (const auto& [j, v] : std::vector<std::pair<double, double>>{
           {0.5, 0}, {-0.1, 0}, {0, 1}, {0, -0.5}, {std::nan(""), 0}}) {
    EXPECT_THROW(generate_lattice(random_lattice("simple_cubic", {2, 2, 2}, 1e-3, 0, j, v, 1)),
                 InputError)
        << j << " " << v;
  }
}

// ---------------------------------------------------------------- CSV reader

std::string write_file(const std::string& name, const std::string& text) {
  static const std::string dir = test::scratch_dir("specimen");
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// Message of the InputError thrown by reading `path` ("" if none was thrown).
std::string error_of(const std::string& path) {
  try {
    read_particle_csv(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Header line, comments, blank lines, spaces and CRLF are accepted; 4 columns keep file order.
TEST(ReadParticleCsv, HeaderCommentsFourColumns) {
  const std::string path = write_file("four.csv",
                                      "x,y,z,radius\n"
                                      "# a comment\n"
                                      "\n"
                                      "0, 0, 0, 1e-3\r\n"
                                      "  # indented comment\n"
                                      "2.0e-3,0.5,-1,0.75e-3\n"
                                      " 4e-3 , 1 , 2 , 2e-3 \n");
  const SpecimenParticles s = read_particle_csv(path);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.x[0], (Vec3{0, 0, 0}));
  EXPECT_EQ(s.x[1], (Vec3{2.0e-3, 0.5, -1}));
  EXPECT_EQ(s.x[2], (Vec3{4e-3, 1, 2}));
  EXPECT_EQ(s.radius[0], 1e-3);
  EXPECT_EQ(s.radius[1], 0.75e-3);
  EXPECT_EQ(s.radius[2], 2e-3);
  // Without a header the first row is data.
  const SpecimenParticles t = read_particle_csv(write_file("nohead.csv", "1,2,3,0.5\n"));
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t.x[0], (Vec3{1, 2, 3}));
}

// 5 columns: ids are a permutation of 0..N-1 and the particles come back in id order.
TEST(ReadParticleCsv, IdsReorder) {
  const std::string path = write_file("ids.csv",
                                      "x,y,z,radius,id\n"
                                      "0,0,0,1,2\n"
                                      "1,0,0,2,0\n"
                                      "2,0,0,3,3\n"
                                      "3,0,0,4,1\n");
  const SpecimenParticles s = read_particle_csv(path);
  ASSERT_EQ(s.size(), 4u);
  const double xs[] = {1, 3, 0, 2}, rs[] = {2, 4, 1, 3};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(s.x[i].x, xs[i]) << i;
    EXPECT_EQ(s.radius[i], rs[i]) << i;
  }
}

// Each error names file:line of the offending row (specimen.hpp contract).
TEST(ReadParticleCsv, RowErrorsNameFileAndLine) {
  struct Case {
    const char* name;
    const char* text;
    int line;
  };
  const Case cases[] = {
      {"malformed.csv", "x,y,z,r\n0,0,0,1\n0,0,zero,1\n", 3},
      {"garbage.csv", "0,0,0,1\n# c\nnot,a,row,at all\n", 3},
      {"three.csv", "x,y,z,r\n0,0,0\n", 2},
      {"six.csv", "0,0,0,1,0,9\n", 1},
      {"mixed.csv", "0,0,0,1\n1,1,1,1,1\n", 2},
      {"radius0.csv", "0,0,0,1\n\n1,1,1,0\n", 3},
      {"radiusneg.csv", "x,y,z,r\n1,1,1,-1e-3\n", 2},
      {"idfrac.csv", "0,0,0,1,0\n1,0,0,1,0.5\n", 2},
      {"idneg.csv", "0,0,0,1,-1\n", 1},
      {"emptycell.csv", "0,0,0,1\n0,0,,1\n", 2},
  };
  for (const auto& c : cases) {
    const std::string path = write_file(c.name, c.text);
    const std::string msg = error_of(path);
    EXPECT_NE(msg.find(path + ":" + std::to_string(c.line)), std::string::npos)
        << c.name << ": '" << msg << "'";
  }
}

// Repeated and out-of-range ids are InputErrors; specimen.hpp promises "file and line for
// malformed rows, non-positive radii, or bad ids", so the message must name the row's line.
TEST(ReadParticleCsv, BadIdErrorsNameFileAndLine) {
  struct Case {
    const char* name;
    const char* text;
    int line;
  };
  const Case cases[] = {
      {"idrepeat.csv", "x,y,z,r,id\n0,0,0,1,0\n1,0,0,1,1\n2,0,0,1,1\n", 4},
      {"idrange.csv", "0,0,0,1,0\n1,0,0,1,5\n", 2},
  };
  for (const auto& c : cases) {
    const std::string path = write_file(c.name, c.text);
    const std::string msg = error_of(path);
    EXPECT_NE(msg.find(path), std::string::npos) << c.name << ": '" << msg << "'";
    EXPECT_NE(msg.find(path + ":" + std::to_string(c.line)), std::string::npos)
        << c.name << ": '" << msg << "'";
  }
}

// Missing file, empty file, header/comments only: InputError naming the file.
TEST(ReadParticleCsv, MissingAndEmptyFiles) {
  const std::string missing = write_file("exists.csv", "0,0,0,1\n") + ".missing";
  EXPECT_NE(error_of(missing).find(missing), std::string::npos);
  const std::pair<const char*, const char*> files[] = {
      {"empty.csv", ""}, {"headeronly.csv", "x,y,z,radius\n# nothing\n\n"}};
  for (const auto& [name, text] : files) {
    const std::string path = write_file(name, text);
    const std::string msg = error_of(path);
    EXPECT_NE(msg.find(path), std::string::npos) << name << ": '" << msg << "'";
  }
}

// The in-memory reader (the fuzz target's entry) is the file reader's rules on the text.
TEST(ParseParticleCsv, SameAsTheFileReader) {
  const std::string text = "x,y,z,radius,id\n# c\n1,0,0,2,1\r\n0,0,0,1,0\n";
  const SpecimenParticles a = parse_particle_csv(text, "mem.csv");
  const SpecimenParticles b = read_particle_csv(write_file("same.csv", text));
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(a.x[i], b.x[i]);
    EXPECT_EQ(a.radius[i], b.radius[i]);
  }
  EXPECT_EQ(a.radius[0], 1.0);
}

// Messages name the column and quote the cell as written.
TEST(ParseParticleCsv, MessagesNameTheColumn) {
  auto error = [](const std::string& text) {
    try {
      parse_particle_csv(text, "m.csv");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error("x,y,z,r\n0,0,abc,1\n"),
            "m.csv:2: column 3 (z): expected a number, got 'abc' (rows are x,y,z,radius[,id])");
  EXPECT_EQ(error("0,0,0,-1e-3\n"),
            "m.csv:1: column 4 (radius): expected a number > 0 (m), "
            "got '-1e-3'");
  EXPECT_EQ(error("0,0,0,1\n0,nan,0,1\n"),
            "m.csv:2: column 2 (y): expected a finite number, got 'nan'");
  EXPECT_EQ(error("0,0,0,1\n1,0,0,1,\n"),
            "m.csv:2: column 5 (id): expected a number, got '' (rows are x,y,z,radius[,id])");
  EXPECT_EQ(error("0,0,0,1,0\n1,0,0,1,1.5\n"),
            "m.csv:2: column 5 (id): expected an integer in [0, 2^53], got '1.5'");
  // Found by fuzzing: an id beyond long long's range was converted anyway (undefined).
  EXPECT_EQ(error("0,0,0,1,1e300\n"),
            "m.csv:1: column 5 (id): expected an integer in [0, 2^53], got '1e300'");
  const std::string long_cell(100, '7');
  EXPECT_EQ(error("0,0,0,1\n0,0,0,x" + long_cell + "\n"),
            "m.csv:2: column 4 (radius): expected a number, got 'x" + long_cell.substr(0, 39) +
                "...' (rows are x,y,z,radius[,id])");
}

// build_specimen dispatches to the lattice or the file.
TEST(BuildSpecimen, LatticeOrFile) {
  SpecimenSpec a;
  a.lattice = lattice("simple_cubic", {2, 2, 2}, 1e-3);
  EXPECT_EQ(build_specimen(a).size(), 8u);
  SpecimenSpec b;
  b.file = write_file("build.csv", "0,0,0,1\n5,0,0,1\n");
  EXPECT_EQ(build_specimen(b).size(), 2u);
}

// Slices (issue 12): the particles with ids in [begin, end), generated alone, are bit for bit
// those of the whole lattice, for every type, randomised, with both placements; the placement
// needs the bounding box of all slices, which the test reduces by hand as the ranks would.
TEST(LatticeSlice, SlicesAreTheWholeLatticeBitForBit) {
  for (const char* type : {"simple_cubic", "body_centred_cubic", "face_centred_cubic"})
    for (const char* placement : {"centred_xy", "origin"}) {
      const LatticeSpec spec = random_lattice(type, {5, 4, 6}, 1e-3, 0, 0.2, 0.1, 77, placement);
      const SpecimenParticles whole = generate_lattice(spec);
      const std::int64_t n = lattice_size(spec);
      ASSERT_EQ(n, static_cast<std::int64_t>(whole.size())) << type;
      for (int parts : {1, 2, 3, 7}) {
        // Pass 1: each slice's box; pass 2: each slice placed with the box of all.
        Vec3 lo{1e300, 1e300, 1e300}, hi = -lo;
        for (int r = 0; r < parts; ++r)
          generate_lattice_slice(spec, n * r / parts, n * (r + 1) / parts, [&](Vec3& l, Vec3& h) {
            for (int k = 0; k < 3; ++k)
              lo[k] = std::min(lo[k], l[k]), hi[k] = std::max(hi[k], h[k]);
          });
        std::int64_t next = 0;
        for (int r = 0; r < parts; ++r) {
          const SpecimenSlice s = generate_lattice_slice(spec, n * r / parts, n * (r + 1) / parts,
                                                         [&](Vec3& l, Vec3& h) {
                                                           l = lo;
                                                           h = hi;
                                                         });
          EXPECT_EQ(s.n_global, n);
          for (std::size_t i = 0; i < s.size(); ++i, ++next) {
            ASSERT_EQ(s.id[i], next) << type << " " << parts;
            const auto w = static_cast<std::size_t>(next);
            ASSERT_TRUE(s.x[i] == whole.x[w] && s.radius[i] == whole.radius[w])
                << type << " " << placement << " parts " << parts << " id " << next;
          }
        }
        EXPECT_EQ(next, n);
      }
    }
}

}  // namespace
}  // namespace ddem
