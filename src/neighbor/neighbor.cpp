#include "ddem/neighbor/neighbor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ddem {

namespace {

void sort_canonical(std::vector<CandidatePair>& pairs, const ParticleStore& p) {
  std::sort(pairs.begin(), pairs.end(), [&](const CandidatePair& l, const CandidatePair& r) {
    return p.gid[l.a] != p.gid[r.a] ? p.gid[l.a] < p.gid[r.a] : p.gid[l.b] < p.gid[r.b];
  });
}

// Appends (i, j) canonically if they are within search distance and at least one is owned.
inline void consider(const ParticleStore& p, std::size_t i, std::size_t j, double strain_margin,
                     double skin, std::vector<CandidatePair>& out) {
  if (i >= p.n_owned && j >= p.n_owned) return;
  const double cut = search_distance(p.radius[i], p.radius[j], strain_margin, skin);
  if (norm2(p.x[j] - p.x[i]) >= cut * cut) return;
  if (p.gid[i] < p.gid[j])
    out.push_back({static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j)});
  else
    out.push_back({static_cast<std::uint32_t>(j), static_cast<std::uint32_t>(i)});
}

}  // namespace

namespace {

// The binning grid: cells at least `cell` wide over the particles' bounding box.
struct Grid {
  Vec3 lo;
  std::int64_t dims[3] = {1, 1, 1};
  double inv[3] = {0, 0, 0};  // cells per metre along each axis
  std::int64_t n_cells() const { return dims[0] * dims[1] * dims[2]; }
  std::int64_t cell_of(const Vec3& x, int k) const {
    // Clamped as a double first: a NaN or far position never reaches an undefined cast.
    const double c = (x[k] - lo[k]) * inv[k];
    if (!(c >= 0)) return 0;
    return c < static_cast<double>(dims[k] - 1) ? static_cast<std::int64_t>(c) : dims[k] - 1;
  }
  std::int64_t index(const Vec3& x) const {
    return (cell_of(x, 2) * dims[1] + cell_of(x, 1)) * dims[0] + cell_of(x, 0);
  }
};

Grid make_grid(const ParticleStore& p, double strain_margin, double skin) {
  const std::size_t n = p.size();
  Vec3 lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
          std::numeric_limits<double>::max()};
  Vec3 hi = -lo;
  double rho_max = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p.x[i][k]);
      hi[k] = std::max(hi[k], p.x[i][k]);
    }
    rho_max = std::max(rho_max, p.radius[i]);
  }
  const double cell = search_distance(rho_max, rho_max, strain_margin, skin);
  // Cells at least `cell` wide, at most about 8 N + 64 of them in all (particles flung far away
  // must not make the grid explode); counted in floating point so that nothing overflows.
  double want[3];
  for (int k = 0; k < 3; ++k) {
    const double extent = hi[k] - lo[k];
    if (!std::isfinite(extent)) throw std::runtime_error("neighbor search: non-finite position");
    want[k] = std::max(1.0, std::floor(extent / cell));
  }
  const double max_cells = 8.0 * static_cast<double>(n) + 64.0;
  const double total = want[0] * want[1] * want[2];
  if (total > max_cells) {
    const double shrink = std::cbrt(total / max_cells);
    for (auto& w : want) w = std::max(1.0, std::floor(w / shrink));
  }
  // One axis may still want more than max_cells (a particle far away along it): bounded in
  // floating point before the conversion, which is then exact.
  for (auto& w : want) w = std::min(w, max_cells);
  while (want[0] * want[1] * want[2] > max_cells)
    for (auto& w : want) w = std::max(1.0, std::floor(w / 2));
  Grid g;
  g.lo = lo;
  for (int k = 0; k < 3; ++k) g.dims[k] = static_cast<std::int64_t>(want[k]);
  while (g.dims[0] * g.dims[1] * g.dims[2] > static_cast<std::int64_t>(max_cells))
    for (auto& d : g.dims) d = std::max<std::int64_t>(1, d / 2);
  for (int k = 0; k < 3; ++k) g.inv[k] = g.dims[k] / std::max(hi[k] - lo[k], cell);
  return g;
}

}  // namespace

std::vector<CandidatePair> find_candidate_pairs(const ParticleStore& p, double strain_margin,
                                                double skin, std::size_t max_pairs,
                                                bool* overflow) {
  std::vector<CandidatePair> out;
  if (overflow) *overflow = false;
  const std::size_t n = p.size();
  if (n < 2) return out;
  const Grid g = make_grid(p, strain_margin, skin);
  const auto& dims = g.dims;

  // Counting sort of particles into cells.
  const std::int64_t n_cells = g.n_cells();
  std::vector<std::uint32_t> start(n_cells + 1, 0), cell_index(n), order(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t c = g.index(p.x[i]);
    cell_index[i] = static_cast<std::uint32_t>(c);
    ++start[c + 1];
  }
  for (std::int64_t c = 0; c < n_cells; ++c) start[c + 1] += start[c];
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      order[fill[cell_index[i]]++] = static_cast<std::uint32_t>(i);
  }

  out.reserve(std::min<std::size_t>(8 * n, max_pairs));
  for (std::int64_t cz = 0; cz < dims[2]; ++cz)
    for (std::int64_t cy = 0; cy < dims[1]; ++cy)
      for (std::int64_t cx = 0; cx < dims[0]; ++cx) {
        const std::int64_t c = (cz * dims[1] + cy) * dims[0] + cx;
        // Half stencil: this cell with itself, and the 13 forward neighbors.
        for (std::int64_t dz = 0; dz <= 1; ++dz)
          for (std::int64_t dy = (dz == 0 ? 0 : -1); dy <= 1; ++dy)
            for (std::int64_t dx = (dz == 0 && dy == 0 ? 0 : -1); dx <= 1; ++dx) {
              const std::int64_t nx = cx + dx, ny = cy + dy, nz = cz + dz;
              if (nx < 0 || ny < 0 || nx >= dims[0] || ny >= dims[1] || nz >= dims[2]) continue;
              const std::int64_t d = (nz * dims[1] + ny) * dims[0] + nx;
              for (std::uint32_t s = start[c]; s < start[c + 1]; ++s) {
                const std::uint32_t i = order[s];
                const std::uint32_t t0 = (d == c) ? s + 1 : start[d];
                for (std::uint32_t t = t0; t < start[d + 1]; ++t) {
                  consider(p, i, order[t], strain_margin, skin, out);
                  if (out.size() > max_pairs) {  // one too many: stop, report, keep the cap
                    out.pop_back();
                    if (overflow) *overflow = true;
                    return out;
                  }
                }
              }
            }
      }
  sort_canonical(out, p);
  return out;
}

std::vector<CandidatePair> find_candidate_pairs_brute_force(const ParticleStore& p,
                                                            double strain_margin, double skin) {
  std::vector<CandidatePair> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) consider(p, i, j, strain_margin, skin, out);
  sort_canonical(out, p);
  return out;
}

void VerletTracker::record(const ParticleStore& p, double skin, double strain_margin,
                           bool strains_change) {
  x_build_ = p.x;
  half_skin2_ = 0.25 * skin * skin;
  strain_margin_ = strain_margin;
  strain_margin2_ = strain_margin * strain_margin;
  strains_change_ = strains_change;
}

bool VerletTracker::stale(const ParticleStore& p) const {
  // Owned particles only: each rank answers for its own, ghosts are someone's owned.
  const Vec3* x_build = build_positions(p.n_owned);
  if (!x_build) return true;
  double max_move2 = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const double move2 = norm2(p.x[i] - x_build[i]);
    max_move2 = move2 > max_move2 ? move2 : max_move2;  // a NaN move is left to the energy check
  }
  return stale_after(max_move2, p);
}

bool VerletTracker::stale_after(double max_move2, const ParticleStore& p) const {
  if (!build_positions(p.n_owned) || max_move2 > half_skin2_) return true;
  if (!strains_change_) return false;
  // Every particle's test, no early exit: the loop vectorises (an exit per particle did not).
  int beyond = 0;
  const Sym3* strain = p.strain.data();
  for (std::size_t i = 0; i < p.n_owned; ++i)
    beyond |= ddot(strain[i], strain[i]) > strain_margin2_ ? 1 : 0;  // |eps| > margin
  return beyond != 0;
}

}  // namespace ddem
