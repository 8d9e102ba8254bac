// The distributed frictionless relaxation of the packing generator (packing_relaxer.hpp).
#include "specimen/packing_relaxer.hpp"

#include <algorithm>
#include <cmath>

#include "ddem/parallel/cell_partition.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exact_sum.hpp"
#include "ddem/parallel/migration.hpp"
#include "neighbor/cell_grid.hpp"

namespace ddem::detail {

namespace {

constexpr double kWallStiffness = 4.0;  // relative to the pair spring
// Gap closing (packing.hpp, step 6): a pair whose gap g is below the attraction range is pulled
// with kGapClosingStrength g up to g = kGapClosingPeak rho_ij, then linearly less to zero at
// the range; overlaps beyond kOverlapCap of the smaller radius meet a kCapStiffness times
// stiffer spring, and the walls are kGapClosingWall times the pair spring.
constexpr double kGapClosingPeak = 0.05, kGapClosingStrength = 3.0;
constexpr double kOverlapCap = 0.35, kCapStiffness = 20.0;
constexpr double kGapClosingWall = 40.0;
constexpr double kSkin = 0.3;  // pair-list skin, mean radii
// Radius exchanges: pair-list skin (mean radii; exchanges are between listed pairs whose radii
// differ by less than it), the energy ratio required, the most selection sweeps per round.
constexpr double kExchangeSkin = 1.2;
constexpr double kExchangeGain = 0.999;
constexpr int kExchangeSweeps = 64;
// FIRE (Bitzek et al. 2006), time in units of sqrt(mass / pair stiffness).
constexpr double kDtStart = 0.05, kDtMax = 0.25;
constexpr int kFireDelay = 5;
constexpr double kFireGrow = 1.1, kFireShrink = 0.5, kAlphaStart = 0.1, kAlphaDecay = 0.99;

// Overlap vector of a sphere of radius r at x with the walls (towards the inside), m.
Vec3 wall_push(const DomainSpec& domain, const Vec3& x, double r) {
  Vec3 push{};
  if (domain.shape == DomainSpec::Shape::cylinder) {
    const double dx = x.x - domain.base.x, dy = x.y - domain.base.y;
    const double rxy = std::sqrt(dx * dx + dy * dy);
    const double radial = rxy + r - 0.5 * domain.diameter;
    if (radial > 0 && rxy > 0) {
      push.x -= radial * dx / rxy;
      push.y -= radial * dy / rxy;
    }
    const double z = x.z - domain.base.z;
    if (z < r) push.z += r - z;
    if (z + r > domain.height) push.z -= z + r - domain.height;
  } else {
    for (int k = 0; k < 3; ++k) {
      if (x[k] - r < domain.min[k]) push[k] += domain.min[k] - (x[k] - r);
      if (x[k] + r > domain.max[k]) push[k] -= x[k] + r - domain.max[k];
    }
  }
  return push;
}

// `x` moved the least so that the sphere of radius r lies inside, with the same floating-point
// tests specimen_statistics uses: sqrt(dx^2 + dy^2) + r <= D / 2, z - r >= bottom, z + r <= top
// (box: x_k - r >= min_k, x_k + r <= max_k).
Vec3 moved_inside(const DomainSpec& domain, Vec3 x, double r) {
  const auto into = [r](double& c, double lo, double hi) {
    c = std::clamp(c, lo + r, hi - r);
    while (c - r < lo) c = std::nextafter(c, kInf);
    while (c + r > hi) c = std::nextafter(c, -kInf);
  };
  if (domain.shape == DomainSpec::Shape::cylinder) {
    const double limit = 0.5 * domain.diameter - r;
    double dx = x.x - domain.base.x, dy = x.y - domain.base.y;
    for (double shrink = 1.0; std::sqrt(dx * dx + dy * dy) + r > 0.5 * domain.diameter;
         shrink *= 1.0 - 0x1.0p-40) {
      const double factor = shrink * limit / std::sqrt(dx * dx + dy * dy);
      x.x = domain.base.x + dx * factor;
      x.y = domain.base.y + dy * factor;
      dx = x.x - domain.base.x;
      dy = x.y - domain.base.y;
    }
    into(x.z, domain.base.z, domain.base.z + domain.height);
  } else {
    for (int k = 0; k < 3; ++k) into(x[k], domain.min[k], domain.max[k]);
  }
  return x;
}

// The force on b of the pair (a, b) at centre offset d = x_b - x_a, or false if the pair does
// not interact. `overlap` is set for an overlapping pair (else 0).
struct PairForce {
  Vec3 on_b{};
  double overlap = 0;
};
bool pair_force(const Vec3& d, double ra, double rb, double scale, double attraction,
                PairForce& out) {
  const double reach = scale * (ra + rb);
  const double range = 0.5 * attraction * reach;
  const double dist2 = norm2(d);
  if (dist2 >= (reach + range) * (reach + range)) return false;
  const double dist = std::sqrt(dist2);
  if (dist >= reach) {  // within the attraction range (only with attraction > 0)
    const double gap = dist - reach;
    const double peak = 0.5 * kGapClosingPeak * reach;
    const double force = gap < peak ? gap : peak * (range - gap) / (range - peak);
    out.on_b = -((kGapClosingStrength * force / dist) * d);
    out.overlap = 0;
    return true;
  }
  const double overlap = reach - dist;
  out.overlap = overlap;
  // During the gap closing overlaps beyond kOverlapCap of the smaller radius meet a spring
  // kCapStiffness times stiffer, so that the pulled packing keeps its largest overlaps below
  // the solver's specimen.max_overlap (0.5).
  const double cap = kOverlapCap * scale * std::min(ra, rb);
  const double force =
      attraction > 0 && overlap > cap ? overlap + kCapStiffness * (overlap - cap) : overlap;
  if (dist > 0)
    out.on_b = (force / dist) * d;
  else  // coincident centres: push apart along x, deterministically
    out.on_b = {overlap, 0, 0};
  return true;
}

// Key of a radius exchange: larger gain first, then the lower (gid_a, gid_b). Three doubles
// per particle in the halo buffers (gids below 2^53 are exact); gain 0 means none.
struct ExchangeKey {
  double gain = 0, gid_a = -1, gid_b = -1;
  bool better_than(const ExchangeKey& o) const {
    if (gain != o.gain) return gain > o.gain;
    if (gid_a != o.gid_a) return gid_a < o.gid_a;
    return gid_b < o.gid_b;
  }
  bool operator==(const ExchangeKey& o) const {
    return gain == o.gain && gid_a == o.gid_a && gid_b == o.gid_b;
  }
};
ExchangeKey key_at(const std::vector<double>& keys, std::size_t i) {
  return {keys[3 * i], keys[3 * i + 1], keys[3 * i + 2]};
}
void keep_better(std::vector<double>& keys, std::size_t i, const ExchangeKey& k) {
  if (k.better_than(key_at(keys, i))) {
    keys[3 * i] = k.gain;
    keys[3 * i + 1] = k.gid_a;
    keys[3 * i + 2] = k.gid_b;
  }
}

}  // namespace

PackingRelaxer::PackingRelaxer(MPI_Comm comm, const DomainSpec& domain, ParticleStore owned,
                               std::int64_t n_global, double mean_radius, double max_radius)
    : comm_(comm),
      domain_(domain),
      p_(std::move(owned)),
      halo_(comm),
      n_global_(n_global),
      mean_radius_(mean_radius),
      max_radius_(max_radius),
      skin_(kSkin * mean_radius) {}

void PackingRelaxer::set_scale(double s) {
  scale_ = s;
  for (std::size_t i = 0; i < p_.n_owned; ++i) p_.v[i] = Vec3{};
  dt_ = kDtStart;
  alpha_ = kAlphaStart;
  positive_steps_ = 0;
  forces_current_ = false;
}

void PackingRelaxer::set_attraction(double range) {
  attraction_ = range;
  skin_ = kSkin * mean_radius_ + range * max_radius_;
  rebuild(cutoff(), false);
  set_scale(scale_);
}

// Collective: redistributes the owned particles if they have moved far enough, builds the
// ghost layer of width `range` and lists the pairs within cutoff() (with ghost-ghost pairs if
// asked).
void PackingRelaxer::rebuild(double range, bool ghost_pairs) {
  p_.truncate_to_owned();
  // The owners change only once some particle has moved a cutoff since they last did (x0 is
  // the position then): a halo works for any distribution, and migrating costs more than it
  // gains until the ranks' regions have blurred.
  double moved2 = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) moved2 = std::max(moved2, norm2(p_.x[i] - p_.x0[i]));
  if (!distributed_ || global_max(comm_, moved2) > cutoff() * cutoff()) redistribute();
  halo_.build(p_, range);
  peak_stored_ = std::max(peak_stored_, p_.size());
  x_built_.assign(p_.x.begin(), p_.x.begin() + static_cast<std::ptrdiff_t>(p_.n_owned));
  scale_built_ = scale_;
  built_ = true;
  forces_current_ = false;
  list_pairs(ghost_pairs);
}

// Collective: the owned particles along the cell curve (migrate_particles), then in cell order
// on each rank (the results do not depend on the local order: the pair and neighbour loops
// then walk memory nearly in sequence); x0 = x.
void PackingRelaxer::redistribute() {
  if (size_of(comm_) > 1) {
    order_owned([this](std::size_t i) { return p_.gid[i]; });  // migration wants gid order
    const ddem::CellGrid grid = make_cell_grid(comm_, p_, n_global_);
    migrate_particles(comm_, p_, curve_destinations(comm_, p_, grid));
  }
  distributed_ = true;
  if (p_.n_owned == 0) return;
  Vec3 lo = p_.x[0], hi = p_.x[0];
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p_.x[i][k]);
      hi[k] = std::max(hi[k], p_.x[i][k]);
    }
  const double edge = cutoff();
  std::int64_t dims[3];
  for (int k = 0; k < 3; ++k)
    dims[k] = static_cast<std::int64_t>(std::min((hi[k] - lo[k]) / edge, 1e6)) + 1;
  order_owned([&](std::size_t i) {
    std::int64_t c[3];
    for (int k = 0; k < 3; ++k)
      c[k] = std::min(static_cast<std::int64_t>((p_.x[i][k] - lo[k]) / edge), dims[k] - 1);
    return (c[2] * dims[1] + c[1]) * dims[0] + c[0];
  });
  std::copy(p_.x.begin(), p_.x.begin() + static_cast<std::ptrdiff_t>(p_.n_owned), p_.x0.begin());
}

template <class Key>
void PackingRelaxer::order_owned(Key key) {
  std::vector<std::pair<std::int64_t, std::int64_t>> keyed(p_.n_owned);  // (key, gid)
  for (std::size_t i = 0; i < p_.n_owned; ++i) keyed[i] = {key(i), p_.gid[i]};
  std::vector<std::size_t> order(p_.n_owned);
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return keyed[a] < keyed[b]; });
  bool sorted = true;
  for (std::size_t i = 0; i < order.size() && sorted; ++i) sorted = order[i] == i;
  if (!sorted) p_.select(order);
}

void PackingRelaxer::list_pairs(bool ghost_pairs) {
  pairs_.clear();
  const std::size_t owned = p_.n_owned;
  const std::size_t listed = ghost_pairs ? p_.size() : owned;  // particles with neighbours
  if (p_.size() > 0) {
    const CellGrid grid(p_.x, cutoff());
    grid.for_each_candidate_pair([&](std::uint32_t i, std::uint32_t j) {
      if (!ghost_pairs && i >= owned && j >= owned) return;
      const double reach = scale_ * (p_.radius[i] + p_.radius[j]) + skin_;
      if (norm2(p_.x[j] - p_.x[i]) >= reach * reach) return;
      if (p_.gid[i] < p_.gid[j])
        pairs_.push_back({i, j});
      else
        pairs_.push_back({j, i});
    });
  }
  // Neighbours of every listed particle, sorted by partner gid.
  adjacent_.assign(listed + 1, 0);
  for (const Pair& q : pairs_) {
    if (q.a < listed) ++adjacent_[q.a + 1];
    if (q.b < listed) ++adjacent_[q.b + 1];
  }
  for (std::size_t i = 0; i < listed; ++i) adjacent_[i + 1] += adjacent_[i];
  neighbours_.resize(adjacent_[listed]);
  std::vector<std::uint32_t> fill(adjacent_.begin(), adjacent_.end() - 1);
  for (std::uint32_t k = 0; k < pairs_.size(); ++k) {
    const Pair& q = pairs_[k];
    if (q.a < listed) neighbours_[fill[q.a]++] = {p_.gid[q.b], k, q.b};
    if (q.b < listed) neighbours_[fill[q.b]++] = {p_.gid[q.a], k, q.a};
  }
  for (std::size_t i = 0; i < listed; ++i)
    std::sort(neighbours_.begin() + adjacent_[i], neighbours_.begin() + adjacent_[i + 1],
              [](const Neighbour& x, const Neighbour& y) { return x.gid < y.gid; });
  terms_.resize(pairs_.size());
}

// The list is stale once a pair may have come within reach unlisted: twice the largest
// displacement since the rebuild plus the growth of the largest reach exceed the skin.
bool PackingRelaxer::stale(double moved2) const {
  const double growth = 2.0 * max_radius_ * std::max(0.0, scale_ - scale_built_);
  return 2.0 * std::sqrt(moved2) + growth > skin_ - attraction_ * scale_ * max_radius_;
}

// The forces on the owned particles from the current list; returns the largest |F|^2 and the
// largest overlap / smaller radius of this rank.
std::pair<double, double> PackingRelaxer::local_forces() {
  double worst = 0;
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    const Pair q = pairs_[k];
    PairForce f;
    PairTerm& t = terms_[k];
    if (!pair_force(p_.x[q.b] - p_.x[q.a], p_.radius[q.a], p_.radius[q.b], scale_, attraction_,
                    f)) {
      t = {Vec3{}, -1.0};  // out of range: a zero term (listed pairs do not depend on ranks)
      continue;
    }
    t.on_b = f.on_b;
    t.overlap = f.overlap;
    if (f.overlap > 0)
      worst = std::max(worst, f.overlap / (scale_ * std::min(p_.radius[q.a], p_.radius[q.b])));
  }
  const double wall = attraction_ > 0 ? kGapClosingWall : kWallStiffness;
  double fmax2 = 0;
  // Per owned particle: the overlaps of the pairs it heads (its a end: the partner's gid is
  // larger), in partner gid order, so that the rank's contribution to the mean overlap does not
  // depend on the pair list.
  overlap_sum_.resize(p_.n_owned);
  overlap_count_.resize(p_.n_owned);
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    Vec3 f{};
    const std::int64_t me = p_.gid[i];
    double heads_sum = 0;
    std::int32_t heads_count = 0;
    for (std::uint32_t e = adjacent_[i]; e < adjacent_[i + 1]; ++e) {  // no branches
      const Neighbour& n = neighbours_[e];
      const PairTerm& t = terms_[n.pair];
      const bool heads = n.gid > me;
      f += (heads ? -1.0 : 1.0) * t.on_b;
      const bool counted = heads && t.overlap > 0;
      heads_sum += counted ? t.overlap : 0.0;
      heads_count += counted ? 1 : 0;
    }
    overlap_sum_[i] = heads_sum;
    overlap_count_[i] = heads_count;
    f += wall * wall_push(domain_, p_.x[i], scale_ * p_.radius[i]);
    p_.force[i] = f;
    fmax2 = std::max(fmax2, norm2(f));
  }
  return {fmax2, worst};
}

// Collective, two reductions: the maxima (force, overlap, speed, per-particle overlap sum and
// the displacement since the rebuild, which decides whether the list was stale: then it is
// rebuilt and the forces computed again), then one exact sum of everything FIRE's next step
// needs, whichever way its power test goes.
void PackingRelaxer::compute_forces() {
  if (!built_) rebuild(cutoff(), false);
  double maxima[5];
  for (;;) {
    const auto [fmax2, worst] = local_forces();
    maxima[0] = fmax2;
    maxima[1] = worst;
    maxima[2] = maxima[3] = maxima[4] = 0;
    for (std::size_t i = 0; i < p_.n_owned; ++i) {
      maxima[2] = std::max(maxima[2], norm2(p_.v[i]));
      maxima[3] = std::max(maxima[3], overlap_sum_[i]);
      maxima[4] = std::max(maxima[4], norm2(p_.x[i] - x_built_[i]));
    }
    global_max_in_place(comm_, maxima, 5);
    if (!stale(maxima[4])) break;
    rebuild(cutoff(), false);
  }
  max_force_ = std::sqrt(maxima[0]);
  max_overlap_ = maxima[1];
  max_speed_ = std::sqrt(maxima[2]);
  // The dt step() takes if the power is positive (the same update as there).
  const double dt_if_positive =
      positive_steps_ + 1 > kFireDelay ? std::min(dt_ * kFireGrow, kDtMax) : dt_;
  // Bounds (2x for the roundings): the largest per-particle overlap sum; |F . v| <= |F| |v|;
  // |v + dt F| <= |v| + dt |F|.
  const double speed = max_speed_ + dt_if_positive * max_force_;
  ExactSum sums(std::vector<double>{maxima[3], ExactSum::kIntegerBound,
                                    2.0 * max_force_ * max_speed_, 2.0 * speed * speed,
                                    2.0 * maxima[0]});
  std::int64_t overlapping = 0;  // an integer sum: exact in any order, added once per rank
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const Vec3& f = p_.force[i];
    sums.add(0, overlap_sum_[i]);
    overlapping += overlap_count_[i];
    sums.add(2, dot(f, p_.v[i]));
    sums.add(3, norm2(p_.v[i] + dt_if_positive * f));
    sums.add(4, norm2(f));
  }
  sums.add(1, static_cast<double>(overlapping));
  const std::vector<double> total = sums.global(comm_);
  mean_overlap_ = total[1] > 0 ? total[0] / total[1] : 0.0;
  power_ = total[2];
  speed2_if_positive_ = total[3];
  force2_ = total[4];
  forces_current_ = true;
}

void PackingRelaxer::step() {
  if (!forces_current_) compute_forces();
  double v2 = 0;  // sum of |v|^2 after the kick v += dt F
  if (power_ > 0) {
    if (++positive_steps_ > kFireDelay) {
      dt_ = std::min(dt_ * kFireGrow, kDtMax);
      alpha_ *= kAlphaDecay;
    }
    v2 = speed2_if_positive_;  // summed with this dt_ by compute_forces
  } else {
    positive_steps_ = 0;
    dt_ *= kFireShrink;
    alpha_ = kAlphaStart;
    for (std::size_t i = 0; i < p_.n_owned; ++i) p_.v[i] = Vec3{};
    v2 = dt_ * dt_ * force2_;
  }
  const double mix = force2_ > 0 ? alpha_ * std::sqrt(v2 / force2_) : 0.0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    p_.v[i] += dt_ * p_.force[i];
    p_.v[i] = (1.0 - alpha_) * p_.v[i] + mix * p_.force[i];
    p_.x[i] += dt_ * p_.v[i];
  }
  halo_.refresh_motion(p_);
  forces_current_ = false;
}

void PackingRelaxer::project_inside() {
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    p_.x[i] = moved_inside(domain_, p_.x[i], p_.radius[i] * scale_);
  halo_.refresh_motion(p_);
  forces_current_ = false;
}

void PackingRelaxer::measure_overlaps(double& largest, double& mean) {
  rebuild(cutoff(), false);
  double worst = 0;
  ExactSum sums(std::vector<double>{2.0, ExactSum::kIntegerBound});  // overlap / smaller radius < 2
  for (const Pair& q : pairs_) {
    const double reach = p_.radius[q.a] + p_.radius[q.b];
    const double d2 = norm2(p_.x[q.b] - p_.x[q.a]);
    if (d2 >= reach * reach) continue;
    const double ratio = (reach - std::sqrt(d2)) / std::min(p_.radius[q.a], p_.radius[q.b]);
    worst = std::max(worst, ratio);
    if (q.a < p_.n_owned) {
      sums.add(0, ratio);
      sums.add(1, 1.0);
    }
  }
  largest = global_max(comm_, worst);
  const std::vector<double> total = sums.global(comm_);
  mean = total[1] > 0 ? total[0] / total[1] : 0.0;
}

// Overlap energy of sphere a with radius ra, its neighbour b taken with radius rb, at the
// current scale, summed over a's neighbours in increasing gid (the same bits on every rank).
double PackingRelaxer::exchange_energy(std::uint32_t a, double ra, std::uint32_t b,
                                       double rb) const {
  double e = 0;
  for (std::uint32_t k = adjacent_[a]; k < adjacent_[a + 1]; ++k) {
    const std::uint32_t q = neighbours_[k].local;
    const double reach = scale_ * (ra + (q == b ? rb : p_.radius[q]));
    const double d2 = norm2(p_.x[q] - p_.x[a]);
    if (d2 >= reach * reach) continue;
    const double overlap = reach - std::sqrt(d2);
    e += 0.5 * overlap * overlap;
  }
  return e + 0.5 * kWallStiffness * norm2(wall_push(domain_, p_.x[a], scale_ * ra));
}

// Radius exchanges (packing.hpp, step 5). A serial sweep in list order would depend on the
// decomposition; instead each sweep takes every candidate exchange whose key (gain, gids) is
// the best within two pair-list hops of both its spheres. Two such exchanges never share a
// sphere nor a neighbour, so each lowers the energy by exactly the gain it was chosen for, and
// the choice depends on the gains and gids alone. Sweeps repeat (a sphere at most once per
// round) until none is left.
std::int64_t PackingRelaxer::exchange_radii() {
  const double saved_skin = skin_;
  skin_ = kExchangeSkin * mean_radius_;
  // Ghosts within two cutoffs: every neighbour of a ghost neighbour is here too, so that the
  // energy of either sphere of a pair is complete on both of its ranks.
  rebuild(2.0 * cutoff(), true);
  ExchangeState state;
  state.exchanged.assign(p_.size(), 0.0);
  state.gain.assign(pairs_.size(), 0.0);
  state.dirty.assign(p_.size(), 1);
  std::int64_t count = 0;
  for (int sweep = 0; sweep < kExchangeSweeps; ++sweep) {
    const std::int64_t made = exchange_sweep(state);
    count += made;
    if (made == 0) break;
  }
  skin_ = saved_skin;
  rebuild(cutoff(), false);
  set_scale(scale_);
  return count;
}

std::int64_t PackingRelaxer::exchange_sweep(ExchangeState& state) {
  const std::size_t n = p_.size(), owned = p_.n_owned;
  std::vector<double>& exchanged = state.exchanged;
  struct Candidate {
    std::uint32_t pair;
    ExchangeKey key;
  };
  std::vector<Candidate> candidates;
  std::vector<double> touch(3 * n, 0.0), near(3 * n, 0.0);
  for (std::size_t i = 0; i < n; ++i) touch[3 * i + 1] = touch[3 * i + 2] = -1;
  for (std::uint32_t k = 0; k < pairs_.size(); ++k) {
    const auto [a, b] = pairs_[k];
    if (a >= owned && b >= owned) continue;
    if (exchanged[a] != 0 || exchanged[b] != 0) continue;
    if (state.dirty[a] != 0 || state.dirty[b] != 0) state.gain[k] = exchange_gain(a, b);
    if (state.gain[k] == 0) continue;
    const ExchangeKey key{state.gain[k], static_cast<double>(p_.gid[a]),
                          static_cast<double>(p_.gid[b])};
    candidates.push_back({k, key});
    if (a < owned) keep_better(touch, a, key);
    if (b < owned) keep_better(touch, b, key);
  }
  halo_.refresh_blocks(p_, touch, 3);  // the best exchange touching each sphere
  near = touch;
  for (std::size_t i = 0; i < owned; ++i)
    for (std::uint32_t e = adjacent_[i]; e < adjacent_[i + 1]; ++e)
      keep_better(near, i, key_at(touch, neighbours_[e].local));
  halo_.refresh_blocks(p_, near, 3);  // ... touching each sphere or one of its neighbours
  const std::vector<double> before = exchanged;
  std::int64_t made = 0;
  for (const Candidate& c : candidates) {
    const auto [a, b] = pairs_[c.pair];
    if (!(key_at(near, a) == c.key && key_at(near, b) == c.key)) continue;
    const double ra = p_.radius[a], rb = p_.radius[b];
    if (a < owned) {
      p_.radius[a] = rb;
      exchanged[a] = 1;
      ++made;  // counted once, by the owner of the a end
    }
    if (b < owned) {
      p_.radius[b] = ra;
      exchanged[b] = 1;
    }
  }
  made = static_cast<std::int64_t>(global_sum(comm_, static_cast<double>(made)));
  halo_.refresh_values(p_, p_.radius);
  halo_.refresh_values(p_, exchanged);
  // Gains to compute again: those of pairs with a sphere whose neighbourhood changed radius.
  state.dirty.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (exchanged[i] == before[i]) continue;
    state.dirty[i] = 1;
    for (std::uint32_t e = adjacent_[i]; e < adjacent_[i + 1]; ++e)
      state.dirty[neighbours_[e].local] = 1;
  }
  return made;
}

// The energy an exchange of the radii of a and b saves, or 0 if it is no candidate (equal
// radii, radii further apart than the skin, no overlap, or a saving below kExchangeGain).
double PackingRelaxer::exchange_gain(std::uint32_t a, std::uint32_t b) const {
  const double ra = p_.radius[a], rb = p_.radius[b];
  if (ra == rb || scale_ * std::abs(ra - rb) >= skin_) return 0;
  const double before = exchange_energy(a, ra, b, rb) + exchange_energy(b, rb, a, ra);
  if (before == 0) return 0;
  const double after = exchange_energy(a, rb, b, ra) + exchange_energy(b, ra, a, rb);
  return after < kExchangeGain * before ? before - after : 0.0;
}

}  // namespace ddem::detail
