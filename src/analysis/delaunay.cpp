#include "ddem/analysis/delaunay.hpp"

#include <libqhull_r/qhull_ra.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace ddem {

namespace {

// Owns one reentrant Qhull instance; frees all its memory on scope exit.
class QhullRun {
 public:
  QhullRun() { qh_zero(&qh_, nullptr); }
  ~QhullRun() {
    qh_freeqhull(&qh_, !qh_ALL);
    int curlong = 0, totlong = 0;
    qh_memfreeshort(&qh_, &curlong, &totlong);
  }
  QhullRun(const QhullRun&) = delete;
  QhullRun& operator=(const QhullRun&) = delete;
  qhT* get() { return &qh_; }

 private:
  qhT qh_;
};

double signed_six_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return dot(b - a, cross(c - a, d - a));
}

}  // namespace

Tetrahedralisation delaunay_tetrahedra(const std::vector<Vec3>& points, double flat_tolerance) {
  if (points.size() < 4)
    throw std::runtime_error("delaunay_tetrahedra: need at least 4 points, got " +
                             std::to_string(points.size()));
  std::vector<coordT> coords(3 * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    coords[3 * i] = points[i].x;
    coords[3 * i + 1] = points[i].y;
    coords[3 * i + 2] = points[i].z;
  }
  // Qhull writes its error messages to a stream; keep them for the exception.
  char* message = nullptr;
  std::size_t message_size = 0;
  FILE* err = open_memstream(&message, &message_size);
  Tetrahedralisation out;
  int exitcode = 0;
  {
    QhullRun run;
    qhT* qh = run.get();
    char options[64];
    std::snprintf(options, sizeof options, "%s", kQhullDelaunayOptions);
    exitcode = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), False, options,
                            nullptr, err);
    if (exitcode == 0) {
      std::vector<std::uint8_t> used(points.size(), 0);
      facetT* facet;
      vertexT *vertex, **vertexp;
      FORALLfacets {
        if (facet->upperdelaunay) continue;
        std::array<std::uint32_t, 4> t{};
        int k = 0;
        bool valid = true;
        FOREACHvertex_(facet->vertices) {
          const int id = qh_pointid(qh, vertex->point);
          if (k >= 4 || id < 0 || id >= static_cast<int>(points.size())) {
            valid = false;
            break;
          }
          t[k++] = static_cast<std::uint32_t>(id);
        }
        if (!valid || k != 4)
          throw std::runtime_error(
              "delaunay_tetrahedra: Qhull returned a non-simplicial lower facet despite Qt");
        double edge2 = 0;
        for (int i = 0; i < 4; ++i)
          for (int j = i + 1; j < 4; ++j)
            edge2 = std::max(edge2, norm2(points[t[i]] - points[t[j]]));
        const double six_v =
            signed_six_volume(points[t[0]], points[t[1]], points[t[2]], points[t[3]]);
        const bool flat = !(std::abs(six_v) > flat_tolerance * edge2 * std::sqrt(edge2));
        // Orientation: from the geometry where it is reliable, else from Qhull's topology (for
        // lower Delaunay facets, vertex-set order is positive exactly when toporient is set).
        const bool negative = flat ? !facet->toporient : six_v < 0;
        if (negative) std::swap(t[2], t[3]);
        if (flat) ++out.n_flat;
        out.volume += flat ? 0.0 : std::abs(six_v) / 6.0;
        for (auto v : t) used[v] = 1;
        out.tets.push_back(t);
        out.flat.push_back(flat ? 1 : 0);
      }
      out.n_unused_points =
          static_cast<std::size_t>(std::count(used.begin(), used.end(), std::uint8_t{0}));
    }
  }
  std::fclose(err);
  const std::string text = message ? std::string(message, message_size) : std::string();
  std::free(message);
  if (exitcode != 0)
    throw std::runtime_error("delaunay_tetrahedra: Qhull (" + std::string(kQhullDelaunayOptions) +
                             ") failed with code " + std::to_string(exitcode) + ": " + text);
  return out;
}

std::vector<std::size_t> convex_hull_boundary_points(const std::vector<Vec3>& points) {
  std::vector<std::size_t> all(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) all[i] = i;
  if (points.size() < 5) return all;
  std::vector<coordT> coords(3 * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    coords[3 * i] = points[i].x;
    coords[3 * i + 1] = points[i].y;
    coords[3 * i + 2] = points[i].z;
  }
  FILE* err = std::fopen("/dev/null", "w");  // a refused (flat) set is not an error here
  std::vector<std::uint8_t> on_boundary(points.size(), 0);
  int exitcode = 0;
  {
    QhullRun run;
    qhT* qh = run.get();
    char options[] = "qhull Qc";
    exitcode = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), False, options,
                            nullptr, err);
    if (exitcode == 0) {
      facetT* facet;
      vertexT *vertex, **vertexp;
      pointT *point, **pointp;
      auto mark = [&](pointT* pt) {
        const int id = qh_pointid(qh, pt);
        if (id >= 0 && id < static_cast<int>(points.size())) on_boundary[id] = 1;
      };
      FORALLfacets {
        FOREACHvertex_(facet->vertices) mark(vertex->point);
        if (facet->coplanarset) FOREACHpoint_(facet->coplanarset) mark(point);
      }
    }
  }
  if (err) std::fclose(err);
  if (exitcode != 0) return all;
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (on_boundary[i]) out.push_back(i);
  return out;
}

std::vector<std::uint8_t> boundary_vertices(const Tetrahedralisation& mesh, std::size_t n_points) {
  // Every face as its sorted vertex triple; a triple seen once is on the boundary.
  std::vector<std::array<std::uint32_t, 3>> faces;
  faces.reserve(4 * mesh.size());
  for (const auto& t : mesh.tets)
    for (int skip = 0; skip < 4; ++skip) {
      std::array<std::uint32_t, 3> f{};
      int k = 0;
      for (int v = 0; v < 4; ++v)
        if (v != skip) f[k++] = t[v];
      std::sort(f.begin(), f.end());
      faces.push_back(f);
    }
  std::sort(faces.begin(), faces.end());
  std::vector<std::uint8_t> out(n_points, 0);
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i + 1;
    while (j < faces.size() && faces[j] == faces[i]) ++j;
    if (j - i == 1)
      for (auto v : faces[i]) out[v] = 1;
    i = j;
  }
  return out;
}

}  // namespace ddem
