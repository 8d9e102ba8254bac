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

  /// Per reference point, the weight w_p (m^2) with which its displacement enters the cell sum:
  /// V grad u = sum_p u_p (x) w_p. With the flat cells kept and no region, w_p vanishes (up to
  /// round-off) for points inside the hull.
  std::vector<Vec3> point_weights() const;

 private:
  std::size_t n_points_ = 0, n_flat_ = 0, n_flat_used_ = 0, n_unused_ = 0;
  double volume_ = 0;
  std::vector<std::array<std::uint32_t, 4>> vertices_;
  std::vector<std::array<Vec3, 3>> cofactors_;  // c_i / 6 per cell, m^2
};

/// Bagi strain of a distributed particle set, collective over `comm` (never MPI_COMM_WORLD
/// implicitly), in O(N/P) per evaluation and bit for bit the same on any number of ranks.
///
/// Why it needs no global triangulation: with the flat cells kept, the cell sum of Eq. 43 over a
/// conforming tiling of the convex hull telescopes to the boundary integral
///   V grad u = \oint u (x) n dA
/// of the interpolated field (see the top of this file), so only the points on the hull
/// surface carry weight: grad u = (1/V) sum_{p on the surface} u_p (x) w_p, with w_p the sum of
/// the cofactor terms of the cells at p. The set-up finds those points without ever holding all
/// N on one rank: every rank keeps the boundary points of the hull of its own particles (a
/// point of the global hull surface is on the hull of every subset that holds it), rank 0
/// gathers these candidates, tetrahedralises them to learn which lie on the global surface,
/// then tetrahedralises the surface points alone, in global-id order, for w_p and V. The
/// surface set and its order do not depend on the decomposition, so neither do w_p and V.
/// Every evaluation sums u_p (x) w_p over the owned surface particles with ExactSum (bit for
/// bit independent of the rank count) and one reduction: no gather.
///
/// Memory: every rank keeps the table of surface points (global id, w_p: 32 bytes each, about
/// 6 N^(2/3) entries for a compact specimen). The set-up gathers on rank 0 the boundary points of
/// the ranks' hulls: some 6 (N/P)^(2/3) per rank on a lattice, much fewer on a packing.
/// The inner-region and flat-cell options of BagiStrain are serial only: they need the cells
/// inside the specimen.
class ParallelBagiStrain {
 public:
  /// Collective. `flat_tolerance`: see Tetrahedralisation::flat. Throws std::runtime_error on
  /// every rank if a triangulation fails on rank 0 or the global ids are not unique.
  ParallelBagiStrain(MPI_Comm comm, const ParticleStore& p, double flat_tolerance = 1e-10);

  /// Collective: average displacement gradient of the current displacements p.x - p.x0 of the
  /// owned particles (the same global ids as at construction, on any ranks), on every rank.
  /// Throws std::runtime_error on every rank if the owned particles are not that set. NaN
  /// entries if a displacement is not finite.
  Mat3 displacement_gradient(const ParticleStore& p) const;
  /// Collective: the macroscopic strain (Eq. 43), on every rank.
  Sym3 strain(const ParticleStore& p) const { return symmetric_part(displacement_gradient(p)); }

  /// Mesh statistics, on every rank.
  struct Stats {
    std::int64_t n_points = 0;          ///< particles of the specimen
    std::int64_t n_candidates = 0;      ///< boundary points of the ranks' hulls, gathered once
    std::int64_t n_surface_points = 0;  ///< points on the hull surface: those with a weight
    std::int64_t n_cells = 0;           ///< cells of the surface points' tetrahedralisation
    double volume = 0;                  ///< V of Eq. 43: the convex hull's, m^3
  };
  const Stats& stats() const { return stats_; }

  /// Global ids (ascending) and weights w_p (m^2) of the surface points, on every rank.
  const std::vector<std::int64_t>& surface_gids() const { return surface_gids_; }
  const std::vector<Vec3>& surface_weights() const { return surface_weights_; }

 private:
  struct IdSignature {  // count and two wrap-around sums of the global ids: a set fingerprint
    std::uint64_t count = 0, sum = 0, mixed = 0;
    bool operator==(const IdSignature&) const = default;
  };
  static IdSignature id_signature(MPI_Comm comm, const ParticleStore& p);
  void build_on_root(std::vector<std::int64_t> gids, std::vector<Vec3> x0, double flat_tolerance);

  MPI_Comm comm_;
  Stats stats_;
  IdSignature ids_;
  std::vector<std::int64_t> surface_gids_;
  std::vector<Vec3> surface_weights_;
  double max_weight_ = 0;  // max |component| of the weights, m^2
};

}  // namespace ddem
