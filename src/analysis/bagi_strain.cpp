#include "ddem/analysis/bagi_strain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exact_sum.hpp"

namespace ddem {

BagiStrain::BagiStrain(const std::vector<Vec3>& x0, const BagiOptions& options)
    : n_points_(x0.size()) {
  const Tetrahedralisation mesh = delaunay_tetrahedra(x0, options.flat_tolerance);
  n_flat_ = mesh.n_flat;
  n_unused_ = mesh.n_unused_points;
  for (std::size_t k = 0; k < mesh.size(); ++k) {
    const auto& t = mesh.tets[k];
    const bool flat = mesh.flat[k] != 0;
    if (flat && options.flat_cells == FlatCells::skip) continue;
    const Vec3 &p0 = x0[t[0]], &p1 = x0[t[1]], &p2 = x0[t[2]], &p3 = x0[t[3]];
    if (options.region && !options.region(0.25 * (p0 + p1 + p2 + p3))) continue;
    const Vec3 e1 = p1 - p0, e2 = p2 - p0, e3 = p3 - p0;
    const std::array<Vec3, 3> c{(1.0 / 6.0) * cross(e2, e3), (1.0 / 6.0) * cross(e3, e1),
                                (1.0 / 6.0) * cross(e1, e2)};
    if (!flat) volume_ += dot(e1, c[0]);  // positive orientation: V = e1 . (e2 x e3) / 6
    if (flat) ++n_flat_used_;
    vertices_.push_back(t);
    cofactors_.push_back(c);
  }
  if (!(volume_ > 0))
    throw std::runtime_error("BagiStrain: no cell with a volume to average over (" +
                             std::to_string(vertices_.size()) + " cells selected of " +
                             std::to_string(mesh.size()) + ")");
}

Mat3 BagiStrain::displacement_gradient(const std::vector<Vec3>& u) const {
  if (u.size() != n_points_)
    throw std::invalid_argument("BagiStrain: " + std::to_string(u.size()) + " displacements for " +
                                std::to_string(n_points_) + " points");
  Mat3 g;
  for (std::size_t k = 0; k < vertices_.size(); ++k) {
    const auto& t = vertices_[k];
    const Vec3& u0 = u[t[0]];
    for (int i = 0; i < 3; ++i) {
      const Vec3 d = u[t[i + 1]] - u0;
      const Vec3& c = cofactors_[k][i];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) g(a, b) += d[a] * c[b];
    }
  }
  const double inv_v = 1.0 / volume_;
  for (auto& row : g.m)
    for (auto& e : row) e *= inv_v;
  return g;
}

std::vector<Vec3> BagiStrain::point_weights() const {
  std::vector<Vec3> w(n_points_, Vec3{0, 0, 0});
  for (std::size_t k = 0; k < vertices_.size(); ++k) {
    const auto& t = vertices_[k];
    for (int i = 0; i < 3; ++i) {
      w[t[i + 1]] += cofactors_[k][i];
      w[t[0]] -= cofactors_[k][i];
    }
  }
  return w;
}

// ---------------------------------------------------------------------------------------------

namespace {

struct Candidate {  // a point of a rank's hull boundary, gathered to rank 0
  std::int64_t gid;
  Vec3 x0;
};

std::uint64_t mix(std::uint64_t z) {  // SplitMix64's finaliser
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

ParallelBagiStrain::IdSignature ParallelBagiStrain::id_signature(MPI_Comm comm,
                                                                 const ParticleStore& p) {
  std::uint64_t s[3] = {p.n_owned, 0, 0};
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    s[1] += static_cast<std::uint64_t>(p.gid[i]);
    s[2] += mix(static_cast<std::uint64_t>(p.gid[i]));
  }
  // Unsigned sums wrap around: associative, so the same on any decomposition.
  MPI_Allreduce(MPI_IN_PLACE, s, 3, MPI_UINT64_T, MPI_SUM, comm);
  return {s[0], s[1], s[2]};
}

ParallelBagiStrain::ParallelBagiStrain(MPI_Comm comm, const ParticleStore& p, double flat_tolerance)
    : comm_(comm) {
  ids_ = id_signature(comm_, p);
  stats_.n_points = static_cast<std::int64_t>(ids_.count);
  const std::vector<Vec3> local(p.x0.begin(), p.x0.begin() + p.n_owned);
  std::vector<Candidate> mine;
  for (std::size_t i : convex_hull_boundary_points(local)) mine.push_back({p.gid[i], p.x0[i]});
  std::vector<Candidate> all = gather_to_root(comm_, mine);
  std::string error;
  if (rank_of(comm_) == 0) {
    try {
      std::sort(all.begin(), all.end(),
                [](const Candidate& l, const Candidate& r) { return l.gid < r.gid; });
      std::vector<std::int64_t> gids(all.size());
      std::vector<Vec3> x0(all.size());
      for (std::size_t q = 0; q < all.size(); ++q) gids[q] = all[q].gid, x0[q] = all[q].x0;
      stats_.n_candidates = static_cast<std::int64_t>(all.size());
      build_on_root(std::move(gids), std::move(x0), flat_tolerance);
    } catch (const std::exception& e) {
      error = e.what();
      if (error.empty()) error = "ParallelBagiStrain: triangulation failed";
    }
  }
  error = broadcast_error(comm_, std::move(error));
  if (!error.empty()) throw std::runtime_error(error);
  broadcast_from_root(comm_, surface_gids_);
  broadcast_from_root(comm_, surface_weights_);
  std::vector<Stats> stats{stats_};
  broadcast_from_root(comm_, stats);
  stats_ = stats.front();
  std::vector<double> w{max_weight_};
  broadcast_from_root(comm_, w);
  max_weight_ = w.front();
}

// Rank 0: from the candidates (ascending ids), the surface points and their weights.
void ParallelBagiStrain::build_on_root(std::vector<std::int64_t> gids, std::vector<Vec3> x0,
                                       double flat_tolerance) {
  if (std::adjacent_find(gids.begin(), gids.end()) != gids.end())
    throw std::runtime_error("ParallelBagiStrain: a global id is owned by two ranks");
  // Which candidates lie on the global hull's surface: the vertices of the boundary triangles
  // of their tetrahedralisation (a candidate set that depends on the decomposition, a surface
  // set that does not).
  const std::vector<std::uint8_t> on_surface =
      boundary_vertices(delaunay_tetrahedra(x0, flat_tolerance), x0.size());
  std::vector<Vec3> surface;
  for (std::size_t q = 0; q < gids.size(); ++q)
    if (on_surface[q]) {
      surface_gids_.push_back(gids[q]);
      surface.push_back(x0[q]);
    }
  BagiOptions options;
  options.flat_tolerance = flat_tolerance;
  const BagiStrain bagi(surface, options);
  surface_weights_ = bagi.point_weights();
  for (const Vec3& w : surface_weights_)
    max_weight_ = std::max({max_weight_, std::abs(w.x), std::abs(w.y), std::abs(w.z)});
  stats_.n_surface_points = static_cast<std::int64_t>(surface.size());
  stats_.n_cells = static_cast<std::int64_t>(bagi.n_cells());
  stats_.volume = bagi.volume();
}

Mat3 ParallelBagiStrain::displacement_gradient(const ParticleStore& p) const {
  if (!(id_signature(comm_, p) == ids_))
    throw std::runtime_error(
        "ParallelBagiStrain: the owned particles' global ids are not the set the surface "
        "weights were built on (" +
        std::to_string(stats_.n_points) + " particles)");
  // The owned surface particles, and the largest term for the exact sum's scale.
  std::vector<std::pair<Vec3, Vec3>> terms;  // (u_p, w_p)
  double largest = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const auto it = std::lower_bound(surface_gids_.begin(), surface_gids_.end(), p.gid[i]);
    if (it == surface_gids_.end() || *it != p.gid[i]) continue;
    const Vec3 u = p.x[i] - p.x0[i];
    terms.emplace_back(u, surface_weights_[it - surface_gids_.begin()]);
    largest = std::max({largest, std::abs(u.x), std::abs(u.y), std::abs(u.z)});
  }
  largest = global_max(comm_, largest);
  Mat3 g;
  if (!std::isfinite(largest) || !std::isfinite(largest * max_weight_)) {
    for (auto& row : g.m) row.fill(std::numeric_limits<double>::quiet_NaN());
    return g;
  }
  ExactSum sum(9, largest * max_weight_);
  for (const auto& [u, w] : terms)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) sum.add(3 * a + b, u[a] * w[b]);
  const std::vector<double> total = sum.global(comm_);
  const double inv_v = 1.0 / stats_.volume;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) g(a, b) = total[3 * a + b] * inv_v;
  return g;
}

}  // namespace ddem
