#pragma once
// Bagi's macroscopic strain of a particle assembly (paper Section 4.1, Eq. 43; Bagi 1996):
// a Delaunay tetrahedralisation of the particle centres in the reference configuration (t = 0),
// then the displacement gradient as the volume-weighted average of the cells' linear-
// interpolation gradients,
//   grad u = (1/V) sum_k V_k grad u^k,   V = sum_k V_k,
// and the small strain as its symmetric part. The triangulation is computed once; the strain is
// evaluated for any displacement field of the same points.
//
// Each cell's term is evaluated without inverting its edge matrix, in the form of Bagi's
// complementary area vectors: with edges e_i = X_i - X_0 and nodal displacement differences
// d_i = u_i - u_0 (i = 1, 2, 3) of a positively oriented cell,
//   V_k grad u^k = (1/6) sum_i d_i (x) c_i,   c_1 = e_2 x e_3, c_2 = e_3 x e_1, c_3 = e_1 x e_2,
// (-c_i / 2 is the outward area vector of the face opposite vertex i). This stays bounded for
// slivers, and it is defined for flat cells too: there V_k = 0 but V_k grad u^k (the limit of a
// cell flattening) is the jump between the two diagonal splits of a square that the flat cell
// glues together. Keeping those terms makes the sum over cells telescope exactly to the
// boundary integral (1/V) \oint u (x) n dA of the interpolated field (Bagi's identity), as it
// must for a conforming tiling; dropping them (FlatCells::skip) breaks that identity for
// non-affine fields on lattices. For any affine field u = H X every cell gives H, flat or not.
#include <mpi.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "ddem/analysis/delaunay.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/core/vec3.hpp"

namespace ddem {

/// Full 3x3 tensor, m[a][b]; as a displacement gradient m[a][b] = d u_a / d X_b (-).
struct Mat3 {
  std::array<std::array<double, 3>, 3> m{};
  constexpr double operator()(int a, int b) const { return m[a][b]; }
  constexpr double& operator()(int a, int b) { return m[a][b]; }
};

/// Symmetric part (M + M^T) / 2: the small strain of a displacement gradient (tensor shears).
constexpr Sym3 symmetric_part(const Mat3& g) {
  return {g(0, 0),
          g(1, 1),
          g(2, 2),
          0.5 * (g(0, 1) + g(1, 0)),
          0.5 * (g(1, 2) + g(2, 1)),
          0.5 * (g(0, 2) + g(2, 0))};
}

/// What to do with flat (zero-volume) cells of the tetrahedralisation.
enum class FlatCells {
  include,  ///< keep their (finite) V_k grad u^k term: exact boundary-integral identity
  skip,     ///< drop them, Eq. 43 read literally with V_k = 0
};

struct BagiOptions {
  FlatCells flat_cells = FlatCells::include;
  /// Restriction to an inner region, to exclude boundary effects: only cells whose centroid in
  /// the reference configuration satisfies the predicate are averaged, over their own volume.
  /// Empty: the whole specimen (the convex hull of the centres).
  std::function<bool(const Vec3&)> region;
  double flat_tolerance = 1e-10;  ///< see Tetrahedralisation::flat
};

/// Serial Bagi strain over a fixed point set (the reference positions X, m).
class BagiStrain {
 public:
  /// Triangulates x0 (Qhull, see delaunay_tetrahedra). Throws std::runtime_error if Qhull
  /// fails or no cell with volume is left (e.g. an empty region).
  explicit BagiStrain(const std::vector<Vec3>& x0, const BagiOptions& options = {});

  /// Average displacement gradient (Eq. 43 before symmetrisation) of the displacements u
  /// (m, one per reference point, same order), -.
  Mat3 displacement_gradient(const std::vector<Vec3>& u) const;
  /// Small macroscopic strain: the symmetric part of displacement_gradient (Eq. 43), -.
  Sym3 strain(const std::vector<Vec3>& u) const { return symmetric_part(displacement_gradient(u)); }

  std::size_t n_points() const { return n_points_; }
  std::size_t n_cells() const { return vertices_.size(); }  ///< cells averaged (flat ones too)
  std::size_t n_flat_cells() const { return n_flat_; }      ///< flat cells of the whole mesh
  std::size_t n_flat_used() const { return n_flat_used_; }  ///< ... of which averaged
  std::size_t n_unused_points() const { return n_unused_; }
  double volume() const { return volume_; }  ///< V of Eq. 43, m^3

 private:
  std::size_t n_points_ = 0, n_flat_ = 0, n_flat_used_ = 0, n_unused_ = 0;
  double volume_ = 0;
  std::vector<std::array<std::uint32_t, 4>> vertices_;
  std::vector<std::array<Vec3, 3>> cofactors_;  // c_i / 6 per cell, m^2
};

/// Bagi strain of a distributed particle set, collective over `comm` (never MPI_COMM_WORLD
/// implicitly). The reference positions x0 of the owned particles are gathered to rank 0 in
/// global-id order, where the triangulation is built once; every evaluation gathers the
/// displacements x - x0 by global id to rank 0, evaluates there and broadcasts, so the result
/// is bit for bit the same on any number of ranks.
class ParallelBagiStrain {
 public:
  /// Collective. `options.region` is called on rank 0 only. Throws std::runtime_error on every
  /// rank if the triangulation fails on rank 0.
  ParallelBagiStrain(MPI_Comm comm, const ParticleStore& p, const BagiOptions& options = {});

  /// Collective: average displacement gradient of the current displacements p.x - p.x0 of the
  /// owned particles (the same global ids as at construction, on any ranks), on every rank.
  Mat3 displacement_gradient(const ParticleStore& p) const;
  /// Collective: the macroscopic strain (Eq. 43), on every rank.
  Sym3 strain(const ParticleStore& p) const { return symmetric_part(displacement_gradient(p)); }

  /// Mesh statistics, on every rank.
  struct Stats {
    std::int64_t n_points = 0, n_cells = 0, n_flat = 0, n_flat_used = 0, n_unused_points = 0;
    double volume = 0;  ///< m^3
  };
  const Stats& stats() const { return stats_; }

 private:
  MPI_Comm comm_;
  int rank_ = 0;
  Stats stats_;
  std::vector<std::int64_t> gids_;  // rank 0: the global ids, ascending (point i of serial_)
  std::vector<BagiStrain> serial_;  // rank 0 only (one element)
};

}  // namespace ddem
