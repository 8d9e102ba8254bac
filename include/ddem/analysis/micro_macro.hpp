#pragma once
// Micro-macro relationships (paper Section 4 and 5.2, Eq. 42-59): macroscopic stress by
// averaging, axial/radial strains and Poisson's ratio, Voigt's estimates of the elastic moduli
// and their dimensionless forms, and the least-squares fit of the elastic constants from a
// stress-strain record. Stateless functions; only average_stress() communicates.
// Bagi's macroscopic strain (Eq. 43) is in bagi_strain.hpp.
//
// Signs: tension positive, as for the particle stress (Eq. 22); compression is negative.
#include <mpi.h>

#include <cstddef>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/core/vec3.hpp"

namespace ddem::micro {

// ---- macroscopic stress (Eq. 42, 55) ----

/// This rank's share of sum_p V_p sigma_p over the owned particles (Eq. 22 times the particle
/// volume 4/3 pi rho^3), N m. It equals sum over the particle-particle contacts of
/// (rho_a + rho_b) sym(n (x) f^c) -- the arms rho n of Eq. 22 instead of L^c = d n of Eq. 42 --
/// plus the particle-wall contacts (arm rho toward the wall). So the two forms agree up to
/// (rho_a + rho_b - d) / d = overlap / distance per contact, and up to the wall terms.
Sym3 particle_stress_sum(const ParticleStore& p);

/// Macroscopic stress over a volume V (m^3), both forms, Pa.
struct AverageStress {
  Sym3 contacts;   ///< Eq. 42: (1/V) sum_c sym(L^c (x) f^c), particle-particle contacts
  Sym3 particles;  ///< (1/V) sum_p V_p sigma_p (Eq. 22): includes the wall contacts
};

/// Eq. 42 and the particle-stress form, summed over all ranks of `comm` (MPI_Allreduce), on
/// every rank. Collective. `volume` > 0 is the averaging volume V, m^3. `branch_stress` is this
/// rank's share of the sum in Eq. 42, sum_c sym(L^c (x) f^c), N m, with L^c = x_b - x_a the
/// vector joining the centres of the pair and f^c the contact force on `a`, each active
/// particle-particle pair counted once, by the owner of its `a` end: the contact pass's tally
/// (PairTally::branch_stress). Particle-wall contacts have no second centre and are not in it.
AverageStress average_stress(MPI_Comm comm, const ParticleStore& p, const Sym3& branch_stress,
                             double volume);

/// Eq. 55: uniaxial stress of a cylinder of diameter D (m) loaded by the axial force F (N):
/// F / (pi D^2 / 4), Pa. The sign is F's: pass the force on the specimen with tension
/// positive to compare with average_stress().
double uniaxial_stress(double force, double diameter);

// ---- strains and Poisson's ratio (Eq. 56-58) ----

struct AxialRadialStrain {
  double axial = 0;    ///< eps_a = eps_zz (Eq. 58), -
  double radial = 0;   ///< eps_r = (eps_xx + eps_yy) / 2 (Eq. 58), -
  double poisson = 0;  ///< nu = -eps_r / eps_a (Eq. 56), -; NaN if eps_a = 0
};

/// Axial and radial strain of a cylinder with axis z from the macroscopic strain tensor
/// (Eq. 58) and the Poisson's ratio nu = -eps_r / eps_a (Eq. 56).
AxialRadialStrain axial_radial_strain(const Sym3& strain);

/// Eq. 57: axial strain from the plate displacement, eps_a = -Delta H / H (Delta H > 0
/// shortens; m, m), -.
double axial_strain_from_shortening(double shortening, double height);

// ---- Voigt's hypothesis (Eq. 44-48, 59) and the dimensionless forms (Eq. 51-54) ----
// r = k_t / k_n throughout. Voigt: every contact's relative displacement is the macroscopic
// strain times its branch vector (length 2 rho), averaged over isotropic contact directions.

/// Eq. 44: E = 4 N_c rho^2 k_n / (3 V) * (2 + 3 r) / (4 + r), Pa. For a polydisperse
/// specimen pass the mean square radius of Eq. 59 as `mean_square_radius` (m^2), as the paper
/// does in Section 5.2. N_c: number of contacts in V (m^3); k_n in N/m.
double voigt_youngs_modulus(double kn, double kt_over_kn, double n_contacts, double volume,
                            double mean_square_radius);

/// Eq. 45: nu = (1 - r) / (4 + r), -. Also the Voigt scaling function Phi_nu of Eq. 52.
double voigt_poisson_ratio(double kt_over_kn);

/// Eq. 48: E = n_c (1 - e) k_n / (2 pi rho) * (2 + 3 r) / (4 + r), Pa: Eq. 44 with N_c and V
/// from Eq. 46-47 (equal radii rho, m; coordination number n_c; porosity e).
double voigt_youngs_modulus_packing(double kn, double kt_over_kn, double coordination,
                                    double porosity, double radius);

/// Eq. 46: coordination number n_c = 2 N_c / N_p.
double coordination_number(double n_contacts, double n_particles);

/// Eq. 47: V = 4 pi N_p rho^3 / (3 (1 - e)), m^3 (equal radii rho, m; porosity e).
double volume_from_porosity(double n_particles, double radius, double porosity);

/// Eq. 59: mean square radius (1/N_p) sum rho_i^2, m^2.
double mean_square_radius(const std::vector<double>& radii);
/// Mean radius rho-bar of Eq. 49-54, m.
double mean_radius(const std::vector<double>& radii);

/// Left-hand side of Eq. 51 and 53: the dimensionless modulus E rho-bar / (k_n n_c (1 - e)),
/// whose value is the scaling function Phi_E-hat. E in Pa, rho-bar in m, k_n in N/m.
double dimensionless_youngs_modulus(double E, double mean_radius, double kn, double coordination,
                                    double porosity);

/// Voigt's Phi_E-hat (Eq. 51 with Eq. 48): (2 + 3 r) / (2 pi (4 + r)), -. Equal radii; for a
/// polydisperse specimen Eq. 44 with Eq. 59 gives this times rho-bar <rho^2> / <rho^3>.
double voigt_phi_E(double kt_over_kn);

/// Voigt's Phi_nu-hat (Eq. 52): Eq. 45.
inline double voigt_phi_nu(double kt_over_kn) { return voigt_poisson_ratio(kt_over_kn); }

// ---- elastic constants from a test record (Section 5.2) ----

struct LinearFit {
  double slope = 0;
  double intercept = 0;
  double correlation = 0;  ///< Pearson's linear correlation coefficient r, -
  std::size_t n = 0;       ///< samples used
};

/// Least-squares line y = slope x + intercept and the correlation coefficient. Needs at least
/// two samples with distinct x (throws std::invalid_argument otherwise). The correlation is NaN
/// if every y is equal.
LinearFit linear_fit(const std::vector<double>& x, const std::vector<double>& y);

struct ElasticFit {
  double E = 0;             ///< slope of axial stress vs axial strain, Pa
  double nu = 0;            ///< slope of -radial strain vs axial strain, -
  LinearFit stress_strain;  ///< the fit giving E; its correlation measures the linearity
  LinearFit lateral;        ///< the fit of -eps_r against eps_a giving nu
};

/// Section 5.2: E from the slope of the axial stress against the axial strain over the samples
/// whose axial strain lies in the closed range between `strain_from` and `strain_to` (either
/// order; compression is negative), by least squares, with the correlation coefficient; nu from
/// the same samples as the slope of -eps_r against eps_a. All vectors have one entry per sample.
/// Throws std::invalid_argument for mismatched sizes or fewer than two samples in range.
ElasticFit fit_elastic_constants(const std::vector<double>& axial_strain,
                                 const std::vector<double>& radial_strain,
                                 const std::vector<double>& axial_stress, double strain_from,
                                 double strain_to);

}  // namespace ddem::micro
