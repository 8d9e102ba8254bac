#include "ddem/analysis/micro_macro.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "ddem/parallel/collective.hpp"

namespace ddem::micro {

namespace {
constexpr double kPi = 3.14159265358979323846;

// The k_t / k_n factor of Eq. 44 and 48.
double voigt_stiffness_factor(double r) { return (2.0 + 3.0 * r) / (4.0 + r); }
}  // namespace

Sym3 particle_stress_sum(const ParticleStore& p) {
  Sym3 s;
  for (std::size_t i = 0; i < p.n_owned; ++i) s += sphere_volume(p.radius[i]) * p.stress[i];
  return s;
}

AverageStress average_stress(MPI_Comm comm, const ParticleStore& p, const Sym3& branch_stress,
                             double volume) {
  if (!(volume > 0))
    throw std::invalid_argument("average_stress: the volume must be > 0, got " +
                                std::to_string(volume));
  const Sym3& a = branch_stress;
  const Sym3 b = particle_stress_sum(p);
  double g[12] = {a.xx, a.yy, a.zz, a.xy, a.yz, a.xz, b.xx, b.yy, b.zz, b.xy, b.yz, b.xz};
  global_sum_in_place(comm, g, 12);
  const double inv = 1.0 / volume;
  return {inv * Sym3{g[0], g[1], g[2], g[3], g[4], g[5]},
          inv * Sym3{g[6], g[7], g[8], g[9], g[10], g[11]}};
}

double uniaxial_stress(double force, double diameter) {
  return force / (0.25 * kPi * diameter * diameter);
}

AxialRadialStrain axial_radial_strain(const Sym3& strain) {
  AxialRadialStrain out;
  out.axial = strain.zz;
  out.radial = 0.5 * (strain.xx + strain.yy);
  out.poisson =
      out.axial != 0.0 ? -out.radial / out.axial : std::numeric_limits<double>::quiet_NaN();
  return out;
}

double axial_strain_from_shortening(double shortening, double height) {
  return -shortening / height;
}

double voigt_youngs_modulus(double kn, double kt_over_kn, double n_contacts, double volume,
                            double mean_square_radius) {
  return 4.0 * n_contacts * mean_square_radius * kn / (3.0 * volume) *
         voigt_stiffness_factor(kt_over_kn);
}

double voigt_poisson_ratio(double kt_over_kn) { return (1.0 - kt_over_kn) / (4.0 + kt_over_kn); }

double voigt_youngs_modulus_packing(double kn, double kt_over_kn, double coordination,
                                    double porosity, double radius) {
  return coordination * (1.0 - porosity) * kn / (2.0 * kPi * radius) *
         voigt_stiffness_factor(kt_over_kn);
}

double coordination_number(double n_contacts, double n_particles) {
  return 2.0 * n_contacts / n_particles;
}

double volume_from_porosity(double n_particles, double radius, double porosity) {
  return 4.0 * kPi * n_particles * radius * radius * radius / (3.0 * (1.0 - porosity));
}

double mean_square_radius(const std::vector<double>& radii) {
  if (radii.empty()) throw std::invalid_argument("mean_square_radius: no radii");
  double s = 0;
  for (double r : radii) s += r * r;
  return s / static_cast<double>(radii.size());
}

double mean_radius(const std::vector<double>& radii) {
  if (radii.empty()) throw std::invalid_argument("mean_radius: no radii");
  return std::accumulate(radii.begin(), radii.end(), 0.0) / static_cast<double>(radii.size());
}

double dimensionless_youngs_modulus(double E, double mean_radius, double kn, double coordination,
                                    double porosity) {
  return E * mean_radius / (kn * coordination * (1.0 - porosity));
}

double voigt_phi_E(double kt_over_kn) { return voigt_stiffness_factor(kt_over_kn) / (2.0 * kPi); }

LinearFit linear_fit(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size())
    throw std::invalid_argument("linear_fit: " + std::to_string(x.size()) + " x values but " +
                                std::to_string(y.size()) + " y values");
  const std::size_t n = x.size();
  if (n < 2)
    throw std::invalid_argument("linear_fit: need at least 2 samples, got " + std::to_string(n));
  const double xm = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(n);
  const double ym = std::accumulate(y.begin(), y.end(), 0.0) / static_cast<double>(n);
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[i] - xm, dy = y[i] - ym;
    sxx += dx * dx;
    sxy += dx * dy;
    syy += dy * dy;
  }
  if (!(sxx > 0)) throw std::invalid_argument("linear_fit: all x values are equal");
  LinearFit f;
  f.n = n;
  f.slope = sxy / sxx;
  f.intercept = ym - f.slope * xm;
  f.correlation = syy > 0 ? sxy / std::sqrt(sxx * syy) : std::numeric_limits<double>::quiet_NaN();
  return f;
}

ElasticFit fit_elastic_constants(const std::vector<double>& axial_strain,
                                 const std::vector<double>& radial_strain,
                                 const std::vector<double>& axial_stress, double strain_from,
                                 double strain_to) {
  const std::size_t n = axial_strain.size();
  if (radial_strain.size() != n || axial_stress.size() != n)
    throw std::invalid_argument("fit_elastic_constants: " + std::to_string(n) + " axial strains, " +
                                std::to_string(radial_strain.size()) + " radial strains, " +
                                std::to_string(axial_stress.size()) + " stresses");
  const double lo = std::min(strain_from, strain_to), hi = std::max(strain_from, strain_to);
  std::vector<double> ea, minus_er, sa;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(axial_strain[i] >= lo && axial_strain[i] <= hi)) continue;
    ea.push_back(axial_strain[i]);
    minus_er.push_back(-radial_strain[i]);
    sa.push_back(axial_stress[i]);
  }
  if (ea.size() < 2)
    throw std::invalid_argument("fit_elastic_constants: " + std::to_string(ea.size()) +
                                " samples with the axial strain in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "], need at least 2");
  ElasticFit out;
  out.stress_strain = linear_fit(ea, sa);
  out.lateral = linear_fit(ea, minus_er);
  out.E = out.stress_strain.slope;
  out.nu = out.lateral.slope;
  return out;
}

}  // namespace ddem::micro
