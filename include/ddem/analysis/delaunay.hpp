#pragma once
// Delaunay tetrahedralisation of a point set (Qhull, reentrant C API). Geometry only: this
// layer knows nothing of particles or physics.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ddem/core/vec3.hpp"

namespace ddem {

/// Tetrahedra of the Delaunay triangulation of the convex hull of a point set.
struct Tetrahedralisation {
  /// Vertex indices into the input points, one entry per simplex, positively oriented:
  /// (p1 - p0) . ((p2 - p0) x (p3 - p0)) > 0, or for a flat simplex the orientation Qhull's
  /// topology gives it (facet->toporient), which is what makes the simplices of a conforming
  /// tiling: every interior triangle is shared by two simplices that see it with opposite
  /// orientations.
  std::vector<std::array<std::uint32_t, 4>> tets;
  /// Per simplex: 1 if flat, |6 V| <= flat_tolerance * (longest edge)^3. Option Qt produces
  /// such zero-volume simplices for co-spherical input (a lattice's cubes): where two
  /// neighboring cubes split their common square along different diagonals, a flat simplex
  /// on the square's four corners glues the two splits together.
  std::vector<std::uint8_t> flat;
  std::size_t n_flat = 0;
  /// Input points that are a vertex of no simplex (duplicates, or points lost to Qhull's
  /// precision handling).
  std::size_t n_unused_points = 0;
  double volume = 0;  ///< sum of the simplices' volumes, (input unit)^3

  std::size_t size() const { return tets.size(); }
};

/// Qhull options used by delaunay_tetrahedra: "d" Delaunay, "Qt" triangulated output (every
/// facet a simplex; co-spherical facets are split, possibly into flat pieces), "Qbb" scale the
/// paraboloid coordinate to the range of the others (precision), "Qz" add a point at infinity
/// (precision for co-spherical input, e.g. lattices).
inline constexpr const char* kQhullDelaunayOptions = "qhull d Qt Qbb Qz";

/// Delaunay tetrahedralisation of `points` (at least 4, not all coplanar). Serial and
/// deterministic: the same input gives the same simplices in the same order. Flat simplices
/// (see Tetrahedralisation::flat) are kept and marked. Throws std::runtime_error with Qhull's
/// message if Qhull fails.
Tetrahedralisation delaunay_tetrahedra(const std::vector<Vec3>& points,
                                       double flat_tolerance = 1e-10);

/// Indices (ascending) of the points on the boundary of their convex hull: Qhull's hull
/// vertices and the points it finds coplanar with a hull facet (options "qhull Qc"). A point on
/// the boundary of the hull of a set is on the boundary of the hull of any subset holding it,
/// which is what makes this a filter for a distributed hull. Sets too small or too flat for a
/// 3-d hull (fewer than 5 points, or Qhull refusing them) return every index: all their points
/// are on the boundary anyway.
std::vector<std::size_t> convex_hull_boundary_points(const std::vector<Vec3>& points);

/// Per point of the tetrahedralised set: 1 if it is a vertex of a boundary triangle (a face of
/// exactly one simplex, flat simplices counted), i.e. the point lies on the surface of the
/// tiled convex hull; 0 for interior points. `n_points`: the size of the input point set.
std::vector<std::uint8_t> boundary_vertices(const Tetrahedralisation& mesh, std::size_t n_points);

}  // namespace ddem
