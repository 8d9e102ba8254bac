// Dense random packings (include/ddem/specimen/packing.hpp): radius draws, dilute start, growth
// with FIRE relaxation of linear repulsive overlaps inside rigid walls.
#include "ddem/specimen/packing.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "ddem/core/random.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exchange.hpp"
#include "ddem/parallel/global_sort.hpp"
#include "specimen/packing_relaxer.hpp"

namespace ddem {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kStartSolidFraction = 0.2;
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
// Gap closing (jammed packings only, after the radius exchanges): the attraction range, in
// units of a pair's mean radius (packing_relaxer.cpp has the force law).
constexpr double kGapClosingRange = 0.3;
// Radius exchange rounds after the final relaxation, at most.
constexpr int kExchangeRounds = 40;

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

// Calls visit(r) for every radius of step 1, in draw order.
template <class Visit>
void for_each_radius(const PackingSpec& spec, SplitMix64& rng, Visit&& visit) {
  const RadiusSampler sampler(spec.radius);
  if (spec.count > 0) {
    for (std::int64_t i = 0; i < spec.count; ++i) visit(sampler.draw(rng));
    return;
  }
  const double target = (1.0 - spec.porosity) * domain_volume(spec.domain);
  double solid = 0;
  for (std::int64_t n = 0; solid < target; ++n) {
    if (n >= kMaxParticles)
      throw InputError("specimen.packing.porosity: reaching porosity " + fmt(spec.porosity) +
                       " needs more than " + std::to_string(kMaxParticles) +
                       " particles; expected a smaller domain or larger radii");
    const double r = sampler.draw(rng);
    solid += sphere_volume(r);
    visit(r);
  }
}

std::vector<double> draw_radii(const PackingSpec& spec, SplitMix64& rng) {
  std::vector<double> radii;
  if (spec.count > 0) radii.reserve(static_cast<std::size_t>(spec.count));
  for_each_radius(spec, rng, [&](double r) { radii.push_back(r); });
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

  void report(const detail::PackingRelaxer& relax, bool done) const {
    if (!progress_) return;
    PackingProgress p;
    p.iteration = iterations_;
    p.particles = relax.n_global();
    p.scale = relax.scale();
    p.max_overlap = relax.max_overlap();
    p.seconds = elapsed();
    p.done = done;
    progress_(p);
  }

  void tick(const detail::PackingRelaxer& relax) {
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

/// This rank's particles of the dilute start (steps 1-2) and the sums over all of them. Every
/// rank runs the whole random stream (O(N) time, O(N / P) memory) and keeps the ids of its
/// block [N r / P, N (r + 1) / P): the draws are those of the serial stream, so the start is
/// the same whatever the rank count.
struct PackingStart {
  ParticleStore owned;
  std::int64_t n = 0;
  double mean_radius = 0, max_radius = 0, start_scale = 1;
};

PackingStart draw_start(MPI_Comm comm, const PackingSpec& spec) {
  PackingStart s;
  double radius_sum = 0, solid = 0;
  {  // first pass: the count and the sums, in draw order
    SplitMix64 rng(spec.seed);
    for_each_radius(spec, rng, [&](double r) {
      ++s.n;
      radius_sum += r;
      solid += sphere_volume(r);
      s.max_radius = std::max(s.max_radius, r);
    });
  }
  s.mean_radius = radius_sum / static_cast<double>(s.n);
  s.start_scale =
      std::min(1.0, std::cbrt(kStartSolidFraction / (solid / domain_volume(spec.domain))));
  const IdBlocks blocks{s.n, size_of(comm)};
  const int rank = rank_of(comm);
  const std::int64_t begin = blocks.begin(rank), end = blocks.end(rank);
  ParticleStore& p = s.owned;
  p.resize(static_cast<std::size_t>(end - begin));
  p.n_owned = p.size();
  SplitMix64 rng(spec.seed);
  std::int64_t id = 0;
  for_each_radius(spec, rng, [&](double r) {
    if (id >= begin && id < end) {
      p.gid[static_cast<std::size_t>(id - begin)] = id;
      p.radius[static_cast<std::size_t>(id - begin)] = r;
    }
    ++id;
  });
  // The centres follow the radii in the stream; a centre takes the same draws whatever its
  // radius, so the ids of other blocks are skipped by drawing them for radius 0.
  for (id = 0; id < s.n; ++id) {
    const bool mine = id >= begin && id < end;
    const std::size_t k = mine ? static_cast<std::size_t>(id - begin) : 0;
    const Vec3 x = random_centre(spec.domain, mine ? s.start_scale * p.radius[k] : 0.0, rng);
    if (mine) p.x[k] = x;
  }
  return s;
}

/// Growth stages up to s = 1, each relaxed until overlap-free or jammed, with the growth rate
/// adapted to how long a stage took; the last fifth of the budget is kept for the final
/// relaxation.
bool grow(detail::PackingRelaxer& relax, ProgressTicker& ticker, const PackingSpec& spec,
          double rbar) {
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
bool relax_fully(detail::PackingRelaxer& relax, ProgressTicker& ticker, std::int64_t limit,
                 double rbar) {
  for (;;) {
    relax.compute_forces();
    if (relax.balanced(kFinalBalance, kFinalForce * rbar)) return true;
    if (ticker.iterations() >= limit) return false;
    relax.step();  // from the forces just computed
    ticker.tick(relax);
  }
}

/// Collective, step 7's order: the particles numbered along a cell grid of edge 2 rbar over the
/// global bounding box (z, then y, then x; ties: draw order), so that neighbours in space are
/// near in id, and handed to the ranks of the id blocks.
SpecimenSlice grid_ordered(MPI_Comm comm, const ParticleStore& p, std::int64_t n, double rbar,
                           std::int64_t& peak) {
  double lo[3] = {kInf, kInf, kInf};
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p.x[i][k]);
  for (double& v : lo) v = -v;
  global_max_in_place(comm, lo, 3);
  struct Item {
    std::int64_t key[4];  // cell z, y, x, then the draw-order id
    Vec3 x;
    double radius;
  };
  std::vector<Item> items(p.n_owned);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    Item& it = items[i];
    for (int k = 0; k < 3; ++k)
      it.key[2 - k] = static_cast<std::int64_t>(std::floor((p.x[i][k] + lo[k]) / (2.0 * rbar)));
    it.key[3] = p.gid[i];
    it.x = p.x[i];
    it.radius = p.radius[i];
  }
  const std::int64_t first = sort_globally(comm, items, [](const Item& a, const Item& b) {
    return std::lexicographical_compare(a.key, a.key + 4, b.key, b.key + 4);
  });
  peak = std::max(peak, static_cast<std::int64_t>(items.size()));
  const IdBlocks blocks{n, size_of(comm)};
  std::vector<int> dest(items.size());
  for (std::size_t i = 0; i < items.size(); ++i) {
    items[i].key[3] = first + static_cast<std::int64_t>(i);  // the new id
    dest[i] = blocks.rank_of(items[i].key[3]);
  }
  const std::vector<Item> mine = exchange(comm, items, dest);  // ascending new id
  SpecimenSlice s;
  s.n_global = n;
  for (const Item& it : mine) {
    s.id.push_back(it.key[3]);
    s.x.push_back(it.x);
    s.radius.push_back(it.radius);
  }
  return s;
}

}  // namespace

PackingSliceResult generate_packing_slice(MPI_Comm comm, const PackingSpec& spec,
                                          const PackingProgressCallback& progress,
                                          double progress_interval) {
  validate_packing(spec);
  ProgressTicker ticker(progress, progress_interval);
  PackingStart start = draw_start(comm, spec);
  const double rbar = start.mean_radius;
  PackingSliceResult result;
  result.peak_local_particles = static_cast<std::int64_t>(start.owned.size());
  detail::PackingRelaxer relax(comm, spec.domain, std::move(start.owned), start.n, rbar,
                               start.max_radius);
  relax.set_scale(start.start_scale);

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
  relax.measure_overlaps(result.max_overlap, result.mean_overlap);
  result.peak_local_particles =
      std::max(result.peak_local_particles, static_cast<std::int64_t>(relax.peak_stored()));
  result.particles =
      grid_ordered(comm, relax.particles(), start.n, rbar, result.peak_local_particles);
  result.iterations = ticker.iterations();
  result.seconds = ticker.elapsed();
  ticker.report(relax, true);
  return result;
}

PackingResult generate_packing(const PackingSpec& spec, const PackingProgressCallback& progress,
                               double progress_interval) {
  PackingSliceResult slice =
      generate_packing_slice(MPI_COMM_SELF, spec, progress, progress_interval);
  PackingResult result;
  static_cast<PackingOutcome&>(result) = slice;
  result.particles.x = std::move(slice.particles.x);
  result.particles.radius = std::move(slice.particles.radius);
  return result;
}

}  // namespace ddem
