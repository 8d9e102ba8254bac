#pragma once
// Internal (not installed): a uniform cell grid for enumerating close pairs of points, shared by
// the packing generator and the specimen statistics. Serial and deterministic: pairs come in a
// fixed order that depends only on the positions and the cell size.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "ddem/core/vec3.hpp"

namespace ddem::detail {

class CellGrid {
 public:
  /// Bins `x` into cubic cells of edge at least `cell_size` (m, > 0) over the points' bounding
  /// box. The edge grows if the grid would have more than 8 N + 64 cells.
  CellGrid(const std::vector<Vec3>& x, double cell_size) {
    const std::size_t n = x.size();
    if (n == 0) return;
    lo_ = hi_ = x[0];
    for (const Vec3& p : x)
      for (int k = 0; k < 3; ++k) {
        lo_[k] = std::min(lo_[k], p[k]);
        hi_[k] = std::max(hi_[k], p[k]);
      }
    edge_ = cell_size;
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(hi_[k] - lo_[k]))
        throw std::invalid_argument("CellGrid: the points span more than a double can hold");
    const double max_cells = 8.0 * static_cast<double>(n) + 64.0;
    for (;;) {
      double cells = 1;
      for (int k = 0; k < 3; ++k) {
        dims_[k] = static_cast<int>(std::min(std::floor((hi_[k] - lo_[k]) / edge_), 1e6)) + 1;
        cells *= dims_[k];
      }
      if (cells <= max_cells) break;
      edge_ *= 1.25;
    }
    const std::size_t cells = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
    start_.assign(cells + 1, 0);
    cell_of_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      cell_of_[i] = cell_index(x[i]);
      ++start_[cell_of_[i] + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
    items_.resize(n);
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) items_[fill[cell_of_[i]]++] = static_cast<std::uint32_t>(i);
  }

  /// Calls visit(i, j) with i < j once for every pair of points in the same or adjacent cells
  /// (every pair closer than the cell edge is among them).
  template <class Visit>
  void for_each_candidate_pair(Visit&& visit) const {
    if (items_.empty()) return;
    for (int cz = 0; cz < dims_[2]; ++cz)
      for (int cy = 0; cy < dims_[1]; ++cy)
        for (int cx = 0; cx < dims_[0]; ++cx) {
          const std::size_t c = flat(cx, cy, cz);
          for (std::uint32_t a = start_[c]; a < start_[c + 1]; ++a)
            for (std::uint32_t b = a + 1; b < start_[c + 1]; ++b) emit(items_[a], items_[b], visit);
          // Half of the 26 neighbors: those later in (z, y, x) order.
          for (int dz = 0; dz <= 1; ++dz)
            for (int dy = dz == 0 ? 0 : -1; dy <= 1; ++dy)
              for (int dx = (dz == 0 && dy == 0) ? 1 : -1; dx <= 1; ++dx) {
                const int nx = cx + dx, ny = cy + dy, nz = cz + dz;
                if (nx < 0 || ny < 0 || nx >= dims_[0] || ny >= dims_[1] || nz >= dims_[2])
                  continue;
                const std::size_t d = flat(nx, ny, nz);
                for (std::uint32_t a = start_[c]; a < start_[c + 1]; ++a)
                  for (std::uint32_t b = start_[d]; b < start_[d + 1]; ++b)
                    emit(items_[a], items_[b], visit);
              }
        }
  }

 private:
  template <class Visit>
  static void emit(std::uint32_t i, std::uint32_t j, Visit& visit) {
    if (i < j)
      visit(i, j);
    else
      visit(j, i);
  }
  std::size_t flat(int cx, int cy, int cz) const {
    return (static_cast<std::size_t>(cz) * dims_[1] + cy) * dims_[0] + cx;
  }
  std::size_t cell_index(const Vec3& p) const {
    int c[3];
    for (int k = 0; k < 3; ++k) {
      // Clamped as a double first: a NaN or far point never reaches an undefined cast.
      const double f = std::floor((p[k] - lo_[k]) / edge_);
      c[k] = !(f >= 0) ? 0 : f < dims_[k] - 1 ? static_cast<int>(f) : dims_[k] - 1;
    }
    return flat(c[0], c[1], c[2]);
  }

  Vec3 lo_{}, hi_{};
  double edge_ = 1;
  int dims_[3] = {1, 1, 1};
  std::vector<std::uint32_t> start_, items_;
  std::vector<std::size_t> cell_of_;
};

}  // namespace ddem::detail
