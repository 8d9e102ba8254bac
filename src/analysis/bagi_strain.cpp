#include "ddem/analysis/bagi_strain.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>

#include "ddem/parallel/collective.hpp"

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

// ---------------------------------------------------------------------------------------------

namespace {

// Gathers (gid, value) of the owned particles of every rank to rank 0, sorted by gid. On other
// ranks the outputs are left empty.
void gather_by_gid(MPI_Comm comm, const ParticleStore& p, const std::vector<Vec3>& values,
                   std::vector<std::int64_t>& gids, std::vector<Vec3>& sorted) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const int n_local = static_cast<int>(p.n_owned);
  std::vector<int> counts(rank == 0 ? size : 0), displs(counts.size(), 0);
  MPI_Gather(&n_local, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  std::vector<double> local(3 * p.n_owned);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    local[3 * i] = values[i].x;
    local[3 * i + 1] = values[i].y;
    local[3 * i + 2] = values[i].z;
  }
  std::size_t total = 0;
  if (rank == 0) {
    for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
    total = static_cast<std::size_t>(displs[size - 1] + counts[size - 1]);
  }
  std::vector<std::int64_t> gid(total);
  MPI_Gatherv(p.gid.data(), n_local, MPI_INT64_T, gid.data(), counts.data(), displs.data(),
              MPI_INT64_T, 0, comm);
  for (auto& c : counts) c *= 3;
  for (auto& d : displs) d *= 3;
  std::vector<double> all(3 * total);
  MPI_Gatherv(local.data(), 3 * n_local, MPI_DOUBLE, all.data(), counts.data(), displs.data(),
              MPI_DOUBLE, 0, comm);
  gids.clear();
  sorted.clear();
  if (rank != 0) return;
  std::vector<std::size_t> order(total);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t l, std::size_t r) { return gid[l] < gid[r]; });
  gids.resize(total);
  sorted.resize(total);
  for (std::size_t q = 0; q < total; ++q) {
    const std::size_t s = order[q];
    gids[q] = gid[s];
    sorted[q] = {all[3 * s], all[3 * s + 1], all[3 * s + 2]};
  }
}

}  // namespace

ParallelBagiStrain::ParallelBagiStrain(MPI_Comm comm, const ParticleStore& p,
                                       const BagiOptions& options)
    : comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  std::vector<Vec3> x0;
  gather_by_gid(comm_, p, p.x0, gids_, x0);
  std::string error;
  if (rank_ == 0) {
    try {
      serial_.emplace_back(x0, options);
      const BagiStrain& b = serial_.front();
      stats_ = {static_cast<std::int64_t>(b.n_points()),
                static_cast<std::int64_t>(b.n_cells()),
                static_cast<std::int64_t>(b.n_flat_cells()),
                static_cast<std::int64_t>(b.n_flat_used()),
                static_cast<std::int64_t>(b.n_unused_points()),
                b.volume()};
    } catch (const std::exception& e) {
      error = e.what();
      if (error.empty()) error = "ParallelBagiStrain: triangulation failed";
    }
  }
  error = broadcast_error(comm_, std::move(error));
  if (!error.empty()) throw std::runtime_error(error);
  std::int64_t counts[5] = {stats_.n_points, stats_.n_cells, stats_.n_flat, stats_.n_flat_used,
                            stats_.n_unused_points};
  MPI_Bcast(counts, 5, MPI_INT64_T, 0, comm_);
  MPI_Bcast(&stats_.volume, 1, MPI_DOUBLE, 0, comm_);
  stats_ = {counts[0], counts[1], counts[2], counts[3], counts[4], stats_.volume};
}

Mat3 ParallelBagiStrain::displacement_gradient(const ParticleStore& p) const {
  std::vector<Vec3> u(p.n_owned);
  for (std::size_t i = 0; i < p.n_owned; ++i) u[i] = p.x[i] - p.x0[i];
  std::vector<std::int64_t> gids;
  std::vector<Vec3> sorted;
  gather_by_gid(comm_, p, u, gids, sorted);
  std::string error;
  Mat3 g;
  if (rank_ == 0) {
    if (gids != gids_)
      error = "ParallelBagiStrain: the owned particles' global ids (" +
              std::to_string(gids.size()) + ") are not the set the triangulation was built on (" +
              std::to_string(gids_.size()) + ")";
    else
      g = serial_.front().displacement_gradient(sorted);
  }
  error = broadcast_error(comm_, std::move(error));
  if (!error.empty()) throw std::runtime_error(error);
  double buf[9];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) buf[3 * a + b] = g(a, b);
  MPI_Bcast(buf, 9, MPI_DOUBLE, 0, comm_);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) g(a, b) = buf[3 * a + b];
  return g;
}

}  // namespace ddem
