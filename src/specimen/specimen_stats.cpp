// Specimen statistics (include/ddem/specimen/specimen_stats.hpp).
#include "ddem/specimen/specimen_stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "neighbor/cell_grid.hpp"
#include "ddem/specimen/packing.hpp"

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

DomainSpec bounding_box_of_spheres(const SpecimenParticles& s) {
  if (s.size() == 0) throw InputError("specimen statistics: expected at least one particle");
  DomainSpec d;
  d.shape = DomainSpec::Shape::box;
  d.min = s.x[0] - Vec3{s.radius[0], s.radius[0], s.radius[0]};
  d.max = s.x[0] + Vec3{s.radius[0], s.radius[0], s.radius[0]};
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      d.min[k] = std::min(d.min[k], s.x[i][k] - s.radius[i]);
      d.max[k] = std::max(d.max[k], s.x[i][k] + s.radius[i]);
    }
  return d;
}

DomainSpec bounding_cylinder_of_spheres(const SpecimenParticles& s) {
  const DomainSpec box = bounding_box_of_spheres(s);
  DomainSpec d;
  d.shape = DomainSpec::Shape::cylinder;
  d.base = {0.5 * (box.min.x + box.max.x), 0.5 * (box.min.y + box.max.y), box.min.z};
  d.height = box.max.z - box.min.z;
  double reach = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double dx = s.x[i].x - d.base.x, dy = s.x[i].y - d.base.y;
    reach = std::max(reach, std::sqrt(dx * dx + dy * dy) + s.radius[i]);
  }
  d.diameter = 2.0 * reach;
  return d;
}

SpecimenStatistics specimen_statistics(const SpecimenParticles& s, const DomainSpec& domain,
                                       double gap_tolerance) {
  if (s.size() == 0) throw InputError("specimen statistics: expected at least one particle");
  if (!(gap_tolerance >= 0 && std::isfinite(gap_tolerance)))
    throw InputError("specimen statistics: gap tolerance: expected a number >= 0, got " +
                     std::to_string(gap_tolerance));
  SpecimenStatistics st;
  const std::size_t n = s.size();
  st.particles = static_cast<std::int64_t>(n);
  st.gap_tolerance = gap_tolerance;
  st.min_radius = st.max_radius = s.radius[0];
  double sum = 0;
  for (double r : s.radius) {
    sum += r;
    st.min_radius = std::min(st.min_radius, r);
    st.max_radius = std::max(st.max_radius, r);
    st.solid_volume += 4.0 / 3.0 * kPi * r * r * r;
  }
  st.mean_radius = sum / static_cast<double>(n);
  double squares = 0;
  for (double r : s.radius) squares += (r - st.mean_radius) * (r - st.mean_radius);
  st.std_dev = std::sqrt(squares / static_cast<double>(n));
  st.cov = st.std_dev / st.mean_radius;
  st.radius_ratio = st.max_radius / st.min_radius;

  // Every counted pair is closer than (rho_i + rho_j)(1 + tol / 2) <= 2 rho_max (1 + tol / 2).
  const double edge = 2.0 * st.max_radius * (1.0 + 0.5 * gap_tolerance);
  double overlap_sum = 0;
  detail::CellGrid(s.x, edge).for_each_candidate_pair([&](std::uint32_t i, std::uint32_t j) {
    const double ri = s.radius[i], rj = s.radius[j];
    const double gap = norm(s.x[j] - s.x[i]) - ri - rj;
    if (gap > gap_tolerance * 0.5 * (ri + rj)) return;
    ++st.contacts;
    if (gap < 0) {
      const double ratio = -gap / std::min(ri, rj);
      ++st.overlapping;
      overlap_sum += ratio;
      st.max_overlap = std::max(st.max_overlap, ratio);
      // The lens common to two spheres at distance d (sum of its two caps).
      const double d = ri + rj + gap, h = -gap;
      st.lens_volume +=
          kPi * h * h * (d * d + 2 * d * (ri + rj) - 3 * (ri - rj) * (ri - rj)) / (12 * d);
    }
  });
  st.coordination = 2.0 * static_cast<double>(st.contacts) / static_cast<double>(n);
  st.mean_overlap = st.overlapping > 0 ? overlap_sum / static_cast<double>(st.overlapping) : 0.0;

  st.domain = domain;
  st.domain_volume = domain_volume(domain);
  st.porosity = 1.0 - st.solid_volume / st.domain_volume;
  st.porosity_overlaps_once = 1.0 - (st.solid_volume - st.lens_volume) / st.domain_volume;
  for (std::size_t i = 0; i < n; ++i) st.outside += inside(domain, s.x[i], s.radius[i]) ? 0 : 1;
  return st;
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
