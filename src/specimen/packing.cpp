// Dense random packings (include/ddem/specimen/packing.hpp): radius draws, dilute start, growth
// with FIRE relaxation of linear repulsive overlaps inside rigid walls.
#include "ddem/specimen/packing.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include "ddem/core/random.hpp"
#include "neighbor/cell_grid.hpp"

namespace ddem {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kStartSolidFraction = 0.2;
constexpr double kWallStiffness = 4.0;  // relative to the pair spring
constexpr std::int64_t kMaxParticles = 20'000'000;

// Relaxation tolerances, relative to the mean radius (forces are overlaps times stiffness 1).
constexpr double kStageOverlap = 1e-4;  // overlap-free enough: largest overlap / smaller radius
constexpr double kStageForce = 1e-6;    // jammed equilibrium: largest net force / mean radius
constexpr double kFinalForce = 1e-5;    // final residual / mean radius
constexpr double kStageBalance = 0.05;  // ... or largest net force / mean contact force
constexpr double kFinalBalance = 0.01;
constexpr std::int64_t kStageBudget = 3000;
constexpr double kGrowthMin = 1e-4, kGrowthMax = 2e-2, kGrowthStart = 1e-2;
// Jammed: a stage ended with a mean overlap of the overlapping pairs above this (relative to the
// mean radius). From then on every stage grows by kGrowthMax: past jamming the packing is an
// over-compressed solid whose energy minimum at s = 1 is what is wanted, and small steps only
// spend stages of kStageBudget iterations that never reach the stage tolerances.
constexpr double kJammedOverlap = 2e-3;
// Gap closing (jammed packings only, after the radius exchanges), in the spirit of the
// gap-minimising objective of Labra & Onate (2009): a pair whose gap g is below kGapClosingRange
// times its mean radius rho_ij is pulled together with the force kGapClosingStrength g up to
// g = kGapClosingPeak rho_ij, falling linearly to zero at the range (pair spring = 1).
constexpr double kGapClosingRange = 0.3, kGapClosingPeak = 0.05, kGapClosingStrength = 3.0;
constexpr double kOverlapCap = 0.35, kCapStiffness = 20.0;
// Wall stiffness during the gap closing: the walls hold the pulled packing with small overlaps,
// so that moving the spheres inside at the end (step 7) adds little to their pair overlaps.
constexpr double kGapClosingWall = 40.0;

// Radius exchanges after the final relaxation: pair list skin (mean radii; exchanges are between
// listed pairs whose radii differ by less than it), the most rounds, the energy gain required.
constexpr double kExchangeSkin = 1.2;
constexpr int kExchangeRounds = 40;
constexpr double kExchangeGain = 0.999;

// FIRE parameters (Bitzek et al. 2006), time in units of sqrt(mass / pair stiffness).
constexpr double kDtStart = 0.05, kDtMax = 0.25;
constexpr int kFireDelay = 5;
constexpr double kFireGrow = 1.1, kFireShrink = 0.5, kAlphaStart = 0.1, kAlphaDecay = 0.99;

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

[[noreturn]] void bad(const std::string& key, const std::string& expected, double got) {
  throw InputError("specimen.packing." + key + ": expected " + expected + ", got " + fmt(got));
}

double sphere_volume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

// One radius from the distribution, truncated to [min, max] by redrawing.
class RadiusSampler {
 public:
  explicit RadiusSampler(const RadiusDistributionSpec& d) : d_(d) {
    if (d.kind == RadiusDistribution::lognormal && d.mean > 0) {
      const double cov = d.std_dev / d.mean;
      log_sigma_ = std::sqrt(std::log1p(cov * cov));
      log_mu_ = std::log(d.mean) - 0.5 * log_sigma_ * log_sigma_;
    }
  }

  double draw(SplitMix64& rng) const {
    if (d_.kind == RadiusDistribution::uniform) return d_.min + (d_.max - d_.min) * rng.uniform();
    for (int attempt = 0; attempt < 10000; ++attempt) {
      const double z = rng.normal();
      const double r = d_.kind == RadiusDistribution::normal ? d_.mean + d_.std_dev * z
                                                             : std::exp(log_mu_ + log_sigma_ * z);
      if (r >= d_.min && r <= d_.max) return r;
    }
    throw InputError("specimen.packing.radius: the " + to_string(d_.kind) + " distribution (mean " +
                     fmt(d_.mean) + " m, std " + fmt(d_.std_dev) +
                     " m) has almost no probability in [min, max] = [" + fmt(d_.min) + ", " +
                     fmt(d_.max) + "] m (10000 draws in a row fell outside)");
  }

 private:
  const RadiusDistributionSpec& d_;
  double log_mu_ = 0, log_sigma_ = 0;
};

// Frictionless soft-sphere relaxation inside the walls.
class Relaxer {
 public:
  Relaxer(const DomainSpec& domain, std::vector<double> radius, std::vector<Vec3> x)
      : domain_(domain), radius_(std::move(radius)), x_(std::move(x)) {
    const std::size_t n = x_.size();
    v_.assign(n, Vec3{});
    f_.assign(n, Vec3{});
    mean_radius_ = std::accumulate(radius_.begin(), radius_.end(), 0.0) / static_cast<double>(n);
    max_radius_ = *std::max_element(radius_.begin(), radius_.end());
    skin_ = 0.3 * mean_radius_;
  }

  void set_scale(double s) {
    scale_ = s;
    v_.assign(v_.size(), Vec3{});
    dt_ = kDtStart;
    alpha_ = kAlphaStart;
    positive_steps_ = 0;
  }
  double scale() const { return scale_; }
  double mean_radius() const { return mean_radius_; }

  /// Short-range attraction of pairs with 0 < gap < range (rho_i + rho_j) s / 2 (0: none). The
  /// pair-list skin grows by the largest range so that every attracting pair stays listed.
  void set_attraction(double range) {
    attraction_ = range;
    skin_ = 0.3 * mean_radius_ + range * max_radius_;
    rebuild_pairs();
    set_scale(scale_);
  }
  const std::vector<Vec3>& positions() const { return x_; }
  const std::vector<double>& radii() const { return radius_; }

  /// One pass of radius exchanges at the current positions: for every listed pair (in list
  /// order) whose radii differ by less than the skin, and neither of which was exchanged in this
  /// pass, the radii are exchanged if that lowers the overlap energy of the two spheres. The
  /// radii stay a permutation of the drawn ones. Returns the number of exchanges.
  std::int64_t exchange_radii() {
    const double saved_skin = skin_;
    skin_ = kExchangeSkin * mean_radius_;
    rebuild_pairs();  // positions = list positions: the list is complete for changes < skin
    const std::size_t n = x_.size();
    std::vector<std::uint32_t> start(n + 1, 0), adjacent(2 * pair_i_.size());
    for (std::size_t p = 0; p < pair_i_.size(); ++p) {
      ++start[pair_i_[p] + 1];
      ++start[pair_j_[p] + 1];
    }
    for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t p = 0; p < pair_i_.size(); ++p) {
      adjacent[fill[pair_i_[p]]++] = pair_j_[p];
      adjacent[fill[pair_j_[p]]++] = pair_i_[p];
    }
    // Overlap energy of sphere a with radius ra, its partner b taken with radius rb.
    const auto energy = [&](std::uint32_t a, double ra, std::uint32_t b, double rb) {
      double e = 0;
      for (std::uint32_t k = start[a]; k < start[a + 1]; ++k) {
        const std::uint32_t q = adjacent[k];
        const double reach = scale_ * (ra + (q == b ? rb : radius_[q]));
        const double d2 = norm2(x_[q] - x_[a]);
        if (d2 >= reach * reach) continue;
        const double overlap = reach - std::sqrt(d2);
        e += 0.5 * overlap * overlap;
      }
      return e + 0.5 * kWallStiffness * norm2(wall_push(x_[a], scale_ * ra));
    };
    std::vector<char> exchanged(n, 0);
    std::int64_t count = 0;
    for (std::size_t p = 0; p < pair_i_.size(); ++p) {
      const std::uint32_t i = pair_i_[p], j = pair_j_[p];
      const double ri = radius_[i], rj = radius_[j];
      if (exchanged[i] || exchanged[j] || ri == rj || scale_ * std::abs(ri - rj) >= skin_) continue;
      const double before = energy(i, ri, j, rj) + energy(j, rj, i, ri);
      if (before == 0) continue;
      const double after = energy(i, rj, j, ri) + energy(j, ri, i, rj);
      if (after < kExchangeGain * before) {
        radius_[i] = rj;
        radius_[j] = ri;
        exchanged[i] = exchanged[j] = 1;
        ++count;
      }
    }
    skin_ = saved_skin;
    rebuild_pairs();
    v_.assign(v_.size(), Vec3{});
    dt_ = kDtStart;
    alpha_ = kAlphaStart;
    positive_steps_ = 0;
    return count;
  }
  double max_force() const { return max_force_; }
  double max_overlap() const { return max_overlap_; }
  /// Mean overlap of the overlapping pairs at the last force computation, m.
  double mean_overlap() const { return mean_overlap_; }
  /// Equilibrium to `relative` of the contact forces, or to `absolute` (m).
  bool balanced(double relative, double absolute) const {
    return max_force_ < std::max(relative * mean_overlap_, absolute);
  }

  /// Computes forces at the current positions (max_force, max_overlap), then one FIRE step.
  void step() {
    compute_forces();
    double power = 0, v2 = 0, f2 = 0;
    for (std::size_t i = 0; i < x_.size(); ++i) power += dot(f_[i], v_[i]);
    if (power > 0) {
      if (++positive_steps_ > kFireDelay) {
        dt_ = std::min(dt_ * kFireGrow, kDtMax);
        alpha_ *= kAlphaDecay;
      }
    } else {
      positive_steps_ = 0;
      dt_ *= kFireShrink;
      alpha_ = kAlphaStart;
      v_.assign(v_.size(), Vec3{});
    }
    for (std::size_t i = 0; i < x_.size(); ++i) {
      v_[i] += dt_ * f_[i];
      v2 += norm2(v_[i]);
      f2 += norm2(f_[i]);
    }
    const double mix = f2 > 0 ? alpha_ * std::sqrt(v2 / f2) : 0.0;
    for (std::size_t i = 0; i < x_.size(); ++i) {
      v_[i] = (1.0 - alpha_) * v_[i] + mix * f_[i];
      x_[i] += dt_ * v_[i];
    }
  }

  void compute_forces() {
    if (needs_rebuild()) rebuild_pairs();
    const std::size_t n = x_.size();
    for (auto& f : f_) f = Vec3{};
    double worst = 0, overlap_sum = 0;
    std::size_t overlapping = 0;
    for (std::size_t p = 0; p < pair_i_.size(); ++p) {
      const std::uint32_t i = pair_i_[p], j = pair_j_[p];
      const Vec3 d = x_[j] - x_[i];
      const double reach = scale_ * (radius_[i] + radius_[j]);
      const double range = 0.5 * attraction_ * reach;
      const double dist2 = norm2(d);
      if (dist2 >= (reach + range) * (reach + range)) continue;
      const double dist = std::sqrt(dist2);
      if (dist >= reach) {  // within the attraction range (only with attraction_ > 0)
        const double gap = dist - reach;
        const double peak = 0.5 * kGapClosingPeak * reach;
        const double force = gap < peak ? gap : peak * (range - gap) / (range - peak);
        const Vec3 pull = (kGapClosingStrength * force / dist) * d;
        f_[i] += pull;
        f_[j] -= pull;
        continue;
      }
      const double overlap = reach - dist;
      worst = std::max(worst, overlap / (scale_ * std::min(radius_[i], radius_[j])));
      overlap_sum += overlap;
      ++overlapping;
      // During the gap closing overlaps beyond kOverlapCap of the smaller radius meet a spring
      // kCapStiffness times stiffer, so that the pulled packing keeps its largest overlaps
      // below the solver's specimen.max_overlap (0.5).
      const double cap = kOverlapCap * scale_ * std::min(radius_[i], radius_[j]);
      const double force =
          attraction_ > 0 && overlap > cap ? overlap + kCapStiffness * (overlap - cap) : overlap;
      if (dist > 0) {
        const Vec3 push = (force / dist) * d;
        f_[i] -= push;
        f_[j] += push;
      } else {  // coincident centres: push apart along x, deterministically
        f_[i].x -= overlap;
        f_[j].x += overlap;
      }
    }
    for (std::size_t i = 0; i < n; ++i)
      f_[i] += (attraction_ > 0 ? kGapClosingWall : kWallStiffness) *
               wall_push(x_[i], scale_ * radius_[i]);
    max_overlap_ = worst;
    mean_overlap_ = overlapping > 0 ? overlap_sum / static_cast<double>(overlapping) : 0.0;
    double fmax2 = 0;
    for (const auto& f : f_) fmax2 = std::max(fmax2, norm2(f));
    max_force_ = std::sqrt(fmax2);
  }

  /// Moves every sphere that protrudes through a wall back inside (along the wall normal).
  void project_inside() {
    for (std::size_t i = 0; i < x_.size(); ++i) x_[i] = inside(x_[i], radius_[i] * scale_);
  }

 private:
  // Overlap vector of a sphere with the walls (towards the inside), m.
  Vec3 wall_push(const Vec3& x, double r) const {
    Vec3 push{};
    if (domain_.shape == DomainSpec::Shape::cylinder) {
      const double dx = x.x - domain_.base.x, dy = x.y - domain_.base.y;
      const double rxy = std::sqrt(dx * dx + dy * dy);
      const double radial = rxy + r - 0.5 * domain_.diameter;
      if (radial > 0 && rxy > 0) {
        push.x -= radial * dx / rxy;
        push.y -= radial * dy / rxy;
      }
      const double z = x.z - domain_.base.z;
      if (z < r) push.z += r - z;
      if (z + r > domain_.height) push.z -= z + r - domain_.height;
    } else {
      for (int k = 0; k < 3; ++k) {
        if (x[k] - r < domain_.min[k]) push[k] += domain_.min[k] - (x[k] - r);
        if (x[k] + r > domain_.max[k]) push[k] -= x[k] + r - domain_.max[k];
      }
    }
    return push;
  }

  // `x` moved the least so that the sphere of radius r lies inside, with the same floating-point
  // tests specimen_statistics uses: sqrt(dx^2 + dy^2) + r <= D / 2, z - r >= bottom, z + r <= top
  // (box: x_k - r >= min_k, x_k + r <= max_k).
  Vec3 inside(Vec3 x, double r) const {
    const auto into = [r](double& c, double lo, double hi) {
      c = std::clamp(c, lo + r, hi - r);
      while (c - r < lo) c = std::nextafter(c, kInf);
      while (c + r > hi) c = std::nextafter(c, -kInf);
    };
    if (domain_.shape == DomainSpec::Shape::cylinder) {
      const double limit = 0.5 * domain_.diameter - r;
      double dx = x.x - domain_.base.x, dy = x.y - domain_.base.y;
      for (double shrink = 1.0; std::sqrt(dx * dx + dy * dy) + r > 0.5 * domain_.diameter;
           shrink *= 1.0 - 0x1.0p-40) {
        const double factor = shrink * limit / std::sqrt(dx * dx + dy * dy);
        x.x = domain_.base.x + dx * factor;
        x.y = domain_.base.y + dy * factor;
        dx = x.x - domain_.base.x;
        dy = x.y - domain_.base.y;
      }
      into(x.z, domain_.base.z, domain_.base.z + domain_.height);
    } else {
      for (int k = 0; k < 3; ++k) into(x[k], domain_.min[k], domain_.max[k]);
    }
    return x;
  }

  bool needs_rebuild() const {
    if (pair_i_.empty() && x_built_.empty()) return true;
    double moved2 = 0;
    for (std::size_t i = 0; i < x_.size(); ++i)
      moved2 = std::max(moved2, norm2(x_[i] - x_built_[i]));
    const double growth = 2.0 * max_radius_ * std::max(0.0, scale_ - scale_built_);
    return 2.0 * std::sqrt(moved2) + growth > skin_ - attraction_ * scale_ * max_radius_;
  }

  void rebuild_pairs() {
    x_built_ = x_;
    scale_built_ = scale_;
    pair_i_.clear();
    pair_j_.clear();
    const detail::CellGrid grid(x_, 2.0 * scale_ * max_radius_ + skin_);
    grid.for_each_candidate_pair([&](std::uint32_t i, std::uint32_t j) {
      const double reach = scale_ * (radius_[i] + radius_[j]) + skin_;
      if (norm2(x_[j] - x_[i]) < reach * reach) {
        pair_i_.push_back(i);
        pair_j_.push_back(j);
      }
    });
  }

  const DomainSpec& domain_;
  std::vector<double> radius_;
  std::vector<Vec3> x_, v_, f_, x_built_;
  std::vector<std::uint32_t> pair_i_, pair_j_;
  double scale_ = 1, scale_built_ = 0, attraction_ = 0;
  double mean_radius_ = 0, max_radius_ = 0, skin_ = 0;
  double dt_ = kDtStart, alpha_ = kAlphaStart;
  int positive_steps_ = 0;
  double max_force_ = 0, max_overlap_ = 0, mean_overlap_ = 0;
};

// Uniform point in the domain with the sphere of radius r inside.
Vec3 random_centre(const DomainSpec& d, double r, SplitMix64& rng) {
  if (d.shape == DomainSpec::Shape::cylinder) {
    const double reach = 0.5 * d.diameter - r;
    double u = 0, v = 0;
    do {
      u = rng.symmetric();
      v = rng.symmetric();
    } while (u * u + v * v >= 1.0);
    const double z = r + (d.height - 2.0 * r) * rng.uniform();
    return {d.base.x + reach * u, d.base.y + reach * v, d.base.z + z};
  }
  Vec3 x;
  for (int k = 0; k < 3; ++k) x[k] = d.min[k] + r + (d.max[k] - d.min[k] - 2.0 * r) * rng.uniform();
  return x;
}

}  // namespace

double domain_volume(const DomainSpec& d) {
  if (d.shape == DomainSpec::Shape::cylinder)
    return 0.25 * kPi * d.diameter * d.diameter * d.height;
  return (d.max.x - d.min.x) * (d.max.y - d.min.y) * (d.max.z - d.min.z);
}

void validate_packing(const PackingSpec& spec) {
  const DomainSpec& d = spec.domain;
  double smallest_extent = 0;
  if (d.shape == DomainSpec::Shape::cylinder) {
    if (!(d.diameter > 0 && std::isfinite(d.diameter)))
      bad("cylinder.diameter", "a number > 0 (m)", d.diameter);
    if (!(d.height > 0 && std::isfinite(d.height)))
      bad("cylinder.height", "a number > 0 (m)", d.height);
    smallest_extent = std::min(d.diameter, d.height);
  } else {
    smallest_extent = kInf;
    for (int k = 0; k < 3; ++k) {
      if (!(d.max[k] > d.min[k]) || !std::isfinite(d.max[k] - d.min[k]))
        bad("box.max", std::string("a corner above box.min along ") + "xyz"[k], d.max[k]);
      smallest_extent = std::min(smallest_extent, d.max[k] - d.min[k]);
    }
  }
  const RadiusDistributionSpec& r = spec.radius;
  if (!(r.min > 0 && std::isfinite(r.min))) bad("radius.min", "a number > 0 (m)", r.min);
  if (!(r.max >= r.min && std::isfinite(r.max)))
    bad("radius.max", "a number >= radius.min = " + fmt(r.min) + " (m)", r.max);
  if (r.kind != RadiusDistribution::uniform) {
    if (!(r.mean > 0 && std::isfinite(r.mean))) bad("radius.mean", "a number > 0 (m)", r.mean);
    if (!(r.std_dev >= 0 && std::isfinite(r.std_dev)))
      bad("radius.std", "a number >= 0 (m)", r.std_dev);
  }
  if (!(2.0 * r.max <= smallest_extent))
    bad("radius.max", "at most half the smallest domain extent " + fmt(smallest_extent) + " m",
        r.max);
  if (spec.count < 0) bad("count", "an integer >= 0", static_cast<double>(spec.count));
  if (spec.count > kMaxParticles)
    bad("count", "at most " + std::to_string(kMaxParticles), static_cast<double>(spec.count));
  if (spec.count == 0 && !(spec.porosity > 0 && spec.porosity < 1))
    bad("porosity", "a number in (0, 1)", spec.porosity);
  if (spec.max_iterations < 1000)
    bad("max_iterations", "an integer >= 1000", static_cast<double>(spec.max_iterations));
}

namespace {

std::vector<double> draw_radii(const PackingSpec& spec, SplitMix64& rng) {
  const RadiusSampler sampler(spec.radius);
  std::vector<double> radii;
  if (spec.count > 0) {
    radii.reserve(static_cast<std::size_t>(spec.count));
    for (std::int64_t i = 0; i < spec.count; ++i) radii.push_back(sampler.draw(rng));
    return radii;
  }
  const double target = (1.0 - spec.porosity) * domain_volume(spec.domain);
  double solid = 0;
  while (solid < target) {
    if (static_cast<std::int64_t>(radii.size()) >= kMaxParticles)
      throw InputError("specimen.packing.porosity: reaching porosity " + fmt(spec.porosity) +
                       " needs more than " + std::to_string(kMaxParticles) +
                       " particles; expected a smaller domain or larger radii");
    radii.push_back(sampler.draw(rng));
    solid += sphere_volume(radii.back());
  }
  return radii;
}

}  // namespace

std::vector<double> draw_packing_radii(const PackingSpec& spec) {
  validate_packing(spec);
  SplitMix64 rng(spec.seed);
  return draw_radii(spec, rng);
}

namespace {

/// Counts relaxation iterations and reports progress at most every `interval` seconds, checking
/// the clock only every 64 iterations so that timing costs nothing next to a step.
class ProgressTicker {
 public:
  using Clock = std::chrono::steady_clock;

  ProgressTicker(const PackingProgressCallback& progress, double interval)
      : progress_(progress), interval_(interval), started_(Clock::now()) {}

  double elapsed() const { return std::chrono::duration<double>(Clock::now() - started_).count(); }
  std::int64_t iterations() const { return iterations_; }

  void report(const Relaxer& relax, bool done) const {
    if (!progress_) return;
    PackingProgress p;
    p.iteration = iterations_;
    p.particles = static_cast<std::int64_t>(relax.radii().size());
    p.scale = relax.scale();
    p.max_overlap = relax.max_overlap();
    p.seconds = elapsed();
    p.done = done;
    progress_(p);
  }

  void tick(const Relaxer& relax) {
    ++iterations_;
    if (progress_ && iterations_ % 64 == 0) {
      const double now = elapsed();
      if (now - last_report_ >= interval_) {
        last_report_ = now;
        report(relax, false);
      }
    }
  }

 private:
  const PackingProgressCallback& progress_;
  double interval_;
  Clock::time_point started_;
  std::int64_t iterations_ = 0;
  double last_report_ = 0;
};

/// The radius scale to start from: spheres shrunk to a dilute solid fraction, so that random
/// centres barely overlap and the growth starts from a gas rather than a jam.
double start_scale_for(const PackingSpec& spec, const std::vector<double>& radius) {
  double solid = 0;
  for (double r : radius) solid += sphere_volume(r);
  const double solid_fraction = solid / domain_volume(spec.domain);
  return std::min(1.0, std::cbrt(kStartSolidFraction / solid_fraction));
}

/// Random centres inside the domain for the shrunk radii, drawn in particle order after the
/// radii, so that the RNG sequence stays that of the seed.
std::vector<Vec3> random_centres(const DomainSpec& domain, const std::vector<double>& radius,
                                 double start_scale, SplitMix64& rng) {
  const std::size_t n = radius.size();
  std::vector<Vec3> x;
  x.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    x.push_back(random_centre(domain, start_scale * radius[i], rng));
  return x;
}

/// Growth stages up to s = 1, each relaxed until overlap-free or jammed, with the growth rate
/// adapted to how long a stage took; the last fifth of the budget is kept for the final
/// relaxation.
bool grow(Relaxer& relax, ProgressTicker& ticker, const PackingSpec& spec, double rbar) {
  const std::int64_t growth_budget = spec.max_iterations - spec.max_iterations / 5;
  double growth = kGrowthStart;
  bool jammed = false;
  while (relax.scale() < 1.0) {
    std::int64_t stage = 0;
    for (; stage < kStageBudget && ticker.iterations() < growth_budget; ++stage) {
      relax.step();
      ticker.tick(relax);
      if (relax.max_overlap() < kStageOverlap || relax.balanced(kStageBalance, kStageForce * rbar))
        break;
    }
    if (ticker.iterations() >= growth_budget) {
      relax.set_scale(1.0);
      return true;  // the budget ran out: treat as jammed (compressed in one step)
    }
    jammed = jammed || relax.mean_overlap() > kJammedOverlap * rbar;
    if (jammed)
      growth = kGrowthMax;
    else if (stage < 100)
      growth = std::min(growth * 1.5, kGrowthMax);
    else if (stage >= kStageBudget / 2)
      growth = std::max(growth * 0.5, kGrowthMin);
    relax.set_scale(std::min(1.0, relax.scale() * (1.0 + growth)));
  }
  return jammed;
}

/// Relaxes at the final scale until balanced (true) or `limit` iterations are reached (false).
bool relax_fully(Relaxer& relax, ProgressTicker& ticker, std::int64_t limit, double rbar) {
  for (;;) {
    relax.compute_forces();
    if (relax.balanced(kFinalBalance, kFinalForce * rbar)) return true;
    if (ticker.iterations() >= limit) return false;
    relax.step();
    ticker.tick(relax);
  }
}

/// The particles ordered along a cell grid of edge 2 rbar: z, then y, then x (ties: draw
/// order), so that neighbours in space are near in index and decomposition is cheap.
SpecimenParticles grid_ordered(const Relaxer& relax, double rbar) {
  const std::vector<Vec3>& pos = relax.positions();
  const std::size_t n = pos.size();
  Vec3 lo = pos[0];
  for (const Vec3& p : pos)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]);
  std::vector<std::array<long long, 3>> key(n);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k)
      key[i][k] = static_cast<long long>(std::floor((pos[i][k] - lo[k]) / (2.0 * rbar)));
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (key[a][2] != key[b][2]) return key[a][2] < key[b][2];
    if (key[a][1] != key[b][1]) return key[a][1] < key[b][1];
    return key[a][0] < key[b][0];
  });
  SpecimenParticles s;
  s.x.reserve(n);
  s.radius.reserve(n);
  for (std::size_t i : order) {
    s.x.push_back(pos[i]);
    s.radius.push_back(relax.radii()[i]);
  }
  return s;
}

/// The final overlaps of the ordered particles (largest and mean, relative to the smaller
/// radius), measured on the result itself so that they describe what the caller gets.
void measure_overlaps(PackingResult& result, double rmax) {
  const SpecimenParticles& s = result.particles;
  double worst = 0, sum = 0;
  std::int64_t overlapping = 0;
  detail::CellGrid(s.x, 2.0 * rmax).for_each_candidate_pair([&](std::uint32_t i, std::uint32_t j) {
    const double reach = s.radius[i] + s.radius[j];
    const double d2 = norm2(s.x[j] - s.x[i]);
    if (d2 >= reach * reach) return;
    const double ratio = (reach - std::sqrt(d2)) / std::min(s.radius[i], s.radius[j]);
    worst = std::max(worst, ratio);
    sum += ratio;
    ++overlapping;
  });
  result.max_overlap = worst;
  result.mean_overlap = overlapping > 0 ? sum / static_cast<double>(overlapping) : 0.0;
}

}  // namespace

PackingResult generate_packing(const PackingSpec& spec, const PackingProgressCallback& progress,
                               double progress_interval) {
  validate_packing(spec);
  ProgressTicker ticker(progress, progress_interval);

  SplitMix64 rng(spec.seed);
  const std::vector<double> radius = draw_radii(spec, rng);
  const double start_scale = start_scale_for(spec, radius);
  Relaxer relax(spec.domain, radius, random_centres(spec.domain, radius, start_scale, rng));
  relax.set_scale(start_scale);
  const double rbar = relax.mean_radius();

  PackingResult result;
  const bool jammed = grow(relax, ticker, spec, rbar);
  result.jammed = jammed;
  result.converged = relax_fully(relax, ticker, spec.max_iterations, rbar);
  // Radius exchanges, each round followed by a full relaxation, until none lowers the energy.
  for (int round = 0; round < kExchangeRounds && ticker.iterations() < spec.max_iterations;
       ++round) {
    const std::int64_t exchanges = relax.exchange_radii();
    result.exchanges += exchanges;
    if (exchanges == 0) break;
    result.converged = relax_fully(relax, ticker, spec.max_iterations, rbar);
  }
  if (jammed && spec.gap_closing) {  // gap closing, its own budget (a fifth of max_iterations)
    relax.set_attraction(kGapClosingRange);
    result.converged =
        relax_fully(relax, ticker, ticker.iterations() + spec.max_iterations / 5, rbar);
    result.gap_closing = true;
  }
  relax.project_inside();

  result.particles = grid_ordered(relax, rbar);
  measure_overlaps(result, *std::max_element(radius.begin(), radius.end()));
  result.iterations = ticker.iterations();
  result.seconds = ticker.elapsed();
  ticker.report(relax, true);
  return result;
}

}  // namespace ddem
