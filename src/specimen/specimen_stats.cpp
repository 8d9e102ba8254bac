// Specimen statistics (include/ddem/specimen/specimen_stats.hpp).
#include "ddem/specimen/specimen_stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "ddem/core/particles.hpp"
#include "ddem/parallel/exact_sum.hpp"
#include "ddem/parallel/halo.hpp"
#include "ddem/specimen/packing.hpp"
#include "neighbor/cell_grid.hpp"

namespace ddem {

namespace {

constexpr double kPi = 3.14159265358979323846;

bool inside(const DomainSpec& d, const Vec3& x, double r) {
  if (d.shape == DomainSpec::Shape::cylinder) {
    const double dx = x.x - d.base.x, dy = x.y - d.base.y;
    return std::sqrt(dx * dx + dy * dy) + r <= 0.5 * d.diameter && x.z - r >= d.base.z &&
           x.z + r <= d.base.z + d.height;
  }
  for (int k = 0; k < 3; ++k)
    if (x[k] - r < d.min[k] || x[k] + r > d.max[k]) return false;
  return true;
}

}  // namespace

namespace {

// A serial particle list as a slice of one process (ids by position).
SpecimenSlice whole(const SpecimenParticles& s) {
  SpecimenSlice slice;
  slice.x = s.x;
  slice.radius = s.radius;
  slice.id.resize(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) slice.id[i] = static_cast<std::int64_t>(i);
  slice.n_global = static_cast<std::int64_t>(s.size());
  return slice;
}

std::int64_t global_count(MPI_Comm comm, const SpecimenSlice& slice) {
  std::int64_t n = static_cast<std::int64_t>(slice.size());
  MPI_Allreduce(MPI_IN_PLACE, &n, 1, MPI_INT64_T, MPI_SUM, comm);
  if (n == 0) throw InputError("specimen statistics: expected at least one particle");
  return n;
}

}  // namespace

DomainSpec bounding_box_of_spheres(MPI_Comm comm, const SpecimenSlice& s) {
  global_count(comm, s);
  // Minima as maxima of negatives: one reduction for the six bounds.
  double bounds[6];
  for (int k = 0; k < 6; ++k) bounds[k] = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      bounds[k] = std::max(bounds[k], -(s.x[i][k] - s.radius[i]));
      bounds[3 + k] = std::max(bounds[3 + k], s.x[i][k] + s.radius[i]);
    }
  MPI_Allreduce(MPI_IN_PLACE, bounds, 6, MPI_DOUBLE, MPI_MAX, comm);
  DomainSpec d;
  d.shape = DomainSpec::Shape::box;
  d.min = {-bounds[0], -bounds[1], -bounds[2]};
  d.max = {bounds[3], bounds[4], bounds[5]};
  return d;
}

DomainSpec bounding_cylinder_of_spheres(MPI_Comm comm, const SpecimenSlice& s) {
  const DomainSpec box = bounding_box_of_spheres(comm, s);
  DomainSpec d;
  d.shape = DomainSpec::Shape::cylinder;
  d.base = {0.5 * (box.min.x + box.max.x), 0.5 * (box.min.y + box.max.y), box.min.z};
  d.height = box.max.z - box.min.z;
  double reach = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double dx = s.x[i].x - d.base.x, dy = s.x[i].y - d.base.y;
    reach = std::max(reach, std::sqrt(dx * dx + dy * dy) + s.radius[i]);
  }
  MPI_Allreduce(MPI_IN_PLACE, &reach, 1, MPI_DOUBLE, MPI_MAX, comm);
  d.diameter = 2.0 * reach;
  return d;
}

DomainSpec bounding_box_of_spheres(const SpecimenParticles& s) {
  return bounding_box_of_spheres(MPI_COMM_SELF, whole(s));
}

DomainSpec bounding_cylinder_of_spheres(const SpecimenParticles& s) {
  return bounding_cylinder_of_spheres(MPI_COMM_SELF, whole(s));
}

namespace {

// The radius distribution and the solid volume (exact sums).
void radius_statistics(MPI_Comm comm, const SpecimenSlice& s, SpecimenStatistics& st) {
  double extremes[2] = {-std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};  // -min, max
  for (double r : s.radius) {
    extremes[0] = std::max(extremes[0], -r);
    extremes[1] = std::max(extremes[1], r);
  }
  MPI_Allreduce(MPI_IN_PLACE, extremes, 2, MPI_DOUBLE, MPI_MAX, comm);
  st.min_radius = -extremes[0];
  st.max_radius = extremes[1];
  const double r_max = st.max_radius;
  ExactSum sums(std::vector<double>{r_max, 4.0 / 3.0 * kPi * r_max * r_max * r_max});
  for (double r : s.radius) {
    sums.add(0, r);
    sums.add(1, 4.0 / 3.0 * kPi * r * r * r);
  }
  const std::vector<double> total = sums.global(comm);
  const double n = static_cast<double>(st.particles);
  st.mean_radius = total[0] / n;
  st.solid_volume = total[1];
  ExactSum squares(1, r_max * r_max);  // |r - mean| <= r_max
  for (double r : s.radius) squares.add(0, (r - st.mean_radius) * (r - st.mean_radius));
  st.std_dev = std::sqrt(squares.global(comm)[0] / n);
  st.cov = st.std_dev / st.mean_radius;
  st.radius_ratio = st.max_radius / st.min_radius;
}

// Contacts and overlaps. Pairs across ranks: ghosts within the largest counted distance, every
// pair counted by the rank owning its lower id. Every counted pair is closer than
// (rho_i + rho_j)(1 + tol / 2) <= 2 rho_max (1 + tol / 2).
void pair_statistics(MPI_Comm comm, const SpecimenSlice& s, SpecimenStatistics& st) {
  const double edge = 2.0 * st.max_radius * (1.0 + 0.5 * st.gap_tolerance);
  ParticleStore p;
  p.resize(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) p.set_at_rest(i, s.id[i], s.x[i], s.radius[i], 1.0);
  p.n_owned = s.size();
  Halo halo(comm);
  halo.build(p, edge);
  // Bounds: an overlap ratio is below (rho_i + rho_j) / min(rho_i, rho_j) <= 2 rho_max / rho_min,
  // a lens below the smaller sphere (twice that for the round-off).
  const double r_max = st.max_radius;
  ExactSum sums(std::vector<double>{ExactSum::kIntegerBound, ExactSum::kIntegerBound,
                                    2.0 * r_max / st.min_radius,
                                    8.0 / 3.0 * kPi * r_max * r_max * r_max});
  double max_overlap = 0;
  detail::CellGrid(p.x, edge).for_each_candidate_pair([&](std::uint32_t i, std::uint32_t j) {
    if ((p.gid[i] < p.gid[j] ? i : j) >= p.n_owned) return;  // the other rank counts it
    const double ri = p.radius[i], rj = p.radius[j];
    const double gap = norm(p.x[j] - p.x[i]) - ri - rj;
    if (gap > st.gap_tolerance * 0.5 * (ri + rj)) return;
    sums.add(0, 1.0);
    if (gap >= 0) return;
    const double ratio = -gap / std::min(ri, rj);
    sums.add(1, 1.0);
    sums.add(2, ratio);
    max_overlap = std::max(max_overlap, ratio);
    // The lens common to two spheres at distance d (sum of its two caps).
    const double d = ri + rj + gap, h = -gap;
    sums.add(3, kPi * h * h * (d * d + 2 * d * (ri + rj) - 3 * (ri - rj) * (ri - rj)) / (12 * d));
  });
  const std::vector<double> total = sums.global(comm);
  MPI_Allreduce(MPI_IN_PLACE, &max_overlap, 1, MPI_DOUBLE, MPI_MAX, comm);
  st.contacts = static_cast<std::int64_t>(total[0]);
  st.overlapping = static_cast<std::int64_t>(total[1]);
  st.max_overlap = max_overlap;
  st.lens_volume = total[3];
  st.coordination = 2.0 * static_cast<double>(st.contacts) / static_cast<double>(st.particles);
  st.mean_overlap = st.overlapping > 0 ? total[2] / static_cast<double>(st.overlapping) : 0.0;
}

}  // namespace

// Every sum is exact (ExactSum): the same bits on any number of ranks and any distribution.
SpecimenStatistics specimen_statistics(MPI_Comm comm, const SpecimenSlice& s,
                                       const DomainSpec& domain, double gap_tolerance) {
  if (!(gap_tolerance >= 0 && std::isfinite(gap_tolerance)))
    throw InputError("specimen statistics: gap tolerance: expected a number >= 0, got " +
                     std::to_string(gap_tolerance));
  SpecimenStatistics st;
  st.particles = global_count(comm, s);
  st.gap_tolerance = gap_tolerance;
  radius_statistics(comm, s, st);
  pair_statistics(comm, s, st);
  st.domain = domain;
  st.domain_volume = domain_volume(domain);
  st.porosity = 1.0 - st.solid_volume / st.domain_volume;
  st.porosity_overlaps_once = 1.0 - (st.solid_volume - st.lens_volume) / st.domain_volume;
  std::int64_t outside = 0;
  for (std::size_t i = 0; i < s.size(); ++i) outside += inside(domain, s.x[i], s.radius[i]) ? 0 : 1;
  MPI_Allreduce(MPI_IN_PLACE, &outside, 1, MPI_INT64_T, MPI_SUM, comm);
  st.outside = outside;
  return st;
}

SpecimenStatistics specimen_statistics(const SpecimenParticles& s, const DomainSpec& domain,
                                       double gap_tolerance) {
  return specimen_statistics(MPI_COMM_SELF, whole(s), domain, gap_tolerance);
}

std::string format_statistics(const SpecimenStatistics& st) {
  std::string out;
  char line[256];
  auto row = [&](const std::string& name, const char* format, auto value) {
    out += "  " + name + std::string(name.size() < 40 ? 40 - name.size() : 1, ' ');
    std::snprintf(line, sizeof line, format, value);
    out += line;
    out += '\n';
  };
  const DomainSpec& d = st.domain;
  if (d.shape == DomainSpec::Shape::cylinder) {
    std::snprintf(line, sizeof line,
                  "  domain: cylinder D = %.6g mm, H = %.6g mm, bottom centre (%.6g, %.6g, %.6g) "
                  "mm, V = %.6g mm^3\n",
                  d.diameter * 1e3, d.height * 1e3, d.base.x * 1e3, d.base.y * 1e3, d.base.z * 1e3,
                  st.domain_volume * 1e9);
  } else {
    std::snprintf(line, sizeof line,
                  "  domain: box [%.6g, %.6g] x [%.6g, %.6g] x [%.6g, %.6g] mm, V = %.6g mm^3\n",
                  d.min.x * 1e3, d.max.x * 1e3, d.min.y * 1e3, d.max.y * 1e3, d.min.z * 1e3,
                  d.max.z * 1e3, st.domain_volume * 1e9);
  }
  out += line;
  row("Number of particles, N_p", "%lld", static_cast<long long>(st.particles));
  row("Mean radius (mm)", "%.6f", st.mean_radius * 1e3);
  row("Minimum radius (mm)", "%.6f", st.min_radius * 1e3);
  row("Maximum radius (mm)", "%.6f", st.max_radius * 1e3);
  row("rho_max / rho_min", "%.6f", st.radius_ratio);
  row("SD (mm)", "%.6f", st.std_dev * 1e3);
  row("Coefficient of variation, COV", "%.6f", st.cov);
  char tolerance[32];
  std::snprintf(tolerance, sizeof tolerance, "%g", st.gap_tolerance);
  row(std::string("Number of contacts, N_c (gap tol ") + tolerance + ")", "%lld",
      static_cast<long long>(st.contacts));
  row("Coordination number, n_c", "%.6f", st.coordination);
  row("Porosity, e", "%.6f", st.porosity);
  row("Porosity, overlaps counted once", "%.6f", st.porosity_overlaps_once);
  row("Overlapping pairs", "%lld", static_cast<long long>(st.overlapping));
  row("Max overlap / smaller radius", "%.6f", st.max_overlap);
  row("Mean overlap / smaller radius", "%.6f", st.mean_overlap);
  row("Spheres not inside the domain", "%lld", static_cast<long long>(st.outside));
  return out;
}

}  // namespace ddem
