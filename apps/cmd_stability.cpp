// `ddem stability`: the spectral radius of the lagged scheme's iteration matrix at t = 0
// (Eq. 38-41, Appendix B), the stable range of E_p and a relaxation factor.
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "ddem/analysis/lattice_limit.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"

namespace ddem::cli {

const char* const kStabilityHelp =
    "usage: ddem stability SCENARIO.yaml [--set path.to.key=value ...] [--csv PATH]\n"
    "                      [--iterations N] [-- PETSc options]\n"
    "\n"
    "Estimate the spectral radius of the lagged scheme's iteration matrix at t = 0\n"
    "(Eq. 38-41, power iterations), the stable range of E_p and a relaxation factor. Needs\n"
    "material.deformable: true. Runs on any number of ranks.\n"
    "\n"
    "options:\n"
    "  --set path.to.key=value  override any scenario key (YAML value syntax), repeatable\n"
    "  --csv PATH               also write the figures to PATH (CSV, one header and one row;\n"
    "                           checked writable before the work)\n"
    "  --max-particles N        the most particles the specimen may have (default 1e8)\n"
    "  --iterations N           power iterations, an integer in [10, 1000000] (default 3000)\n"
    "  --help, -h               this help\n"
    "\n"
    "exit status: 0 done, 1 failure, 2 bad input (arguments, scenario or files)\n";

namespace {

// The closed-form rho(B) of the infinite lattice of the specimen's type and bonds
// (docs/schemes.md), NaN for a specimen that is not a lattice or a bonding without one.
double lattice_limit(const ddem::Scenario& sc, double rho) {
  if (!sc.specimen.lattice) return std::nan("");
  const ddem::LatticeBonding b = ddem::lattice_bonding(sc);
  if (!ddem::has_closed_form(b)) return std::nan("");
  return ddem::lattice_spectral_radius(b, sc.material.kn, sc.material.E_p, sc.material.nu_p, rho);
}

void print_lattice_limit(const ddem::Scenario& sc, double rho, double radius) {
  if (!sc.specimen.lattice) return;
  const ddem::LatticeBonding b = ddem::lattice_bonding(sc);
  if (!ddem::has_closed_form(b)) {
    std::printf("  infinite %s lattice: no closed form tabled\n",
                ddem::lattice_description(b).c_str());
    return;
  }
  const double r = lattice_limit(sc, rho);
  std::printf(
      "  infinite %s lattice of the smallest radius: rho(B) = %s = %.6f (ratio %.4f), "
      "stable for k_n / (E_p rho) < %.6f\n",
      ddem::lattice_description(b).c_str(), ddem::lattice_limit_formula(b).c_str(), r, radius / r,
      ddem::lattice_x_limit(b, sc.material.nu_p));
}

void write_csv(const std::string& path, const std::vector<double>& row) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write '" + path + "'");
  std::fprintf(f,
               "spectral_radius,lambda_min,lambda_max,b15,E_p,nu_p,kn,rho_min,E_p_min_stable,"
               "kn_over_Ep_rho_max_stable,omega,relaxed_factor,lattice_limit\n");
  for (std::size_t k = 0; k < row.size(); ++k) std::fprintf(f, "%s%.10g", k ? "," : "", row[k]);
  std::fprintf(f, "\n");
  std::fclose(f);
}

// `ddem stability`: the lagged scheme's iteration matrix at t = 0 (Eq. 38-41, Appendix B).
int stability(const ddem::Scenario& sc, const Args& args) {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (!sc.material.deformable)
    throw ddem::InputError(sc.file +
                           ": key 'material.deformable': expected true for a stability estimate "
                           "(rigid particles have no nonlocal iteration), got false");
  ddem::Scenario lagged = sc;
  lagged.scheme = ddem::Scheme::lagged;
  ddem::Simulation sim(MPI_COMM_WORLD, lagged);
  const auto estimate = sim.stability_estimate(args.iterations);
  const auto& at_rest = estimate.at_rest;
  const auto& loaded = estimate.loaded;
  const auto& spec = estimate.spectrum;
  const bool any_deformed_wall = estimate.deformed_walls;
  const double reach = estimate.wall_reach, lo = estimate.lo, hi = estimate.hi;
  if (rank != 0) return 0;

  const double E = sc.material.E_p, nu = sc.material.nu_p, kn = sc.material.kn;
  const double rho = sim.min_radius();
  const double radius = std::abs(spec.dominant);
  const double b15 = 3 * kn * (1 + nu) / (3.14159265358979323846 * E * rho);
  // rho(B) scales with 1/E_p (D ~ 1/E_p): the lagged scheme converges for E_p > E_p rho(B).
  const double e_min = E * radius;
  const double x_max = kn / (e_min * rho);
  const double omega = estimate.omega, factor = estimate.relaxed_factor;

  std::printf("ddem stability: %s\n", sc.title.empty() ? sc.file.c_str() : sc.title.c_str());
  std::printf("  particles %lld, E_p %.6g Pa, nu_p %.4g, k_n %.6g N/m, smallest radius %.6g m\n",
              static_cast<long long>(sim.global_particle_count()), E, nu, kn, rho);
  std::printf(
      "  spectral radius of the lagged iteration matrix rho(B) = %.6f (%d power iterations%s)\n",
      radius, spec.iterations, spec.converged ? "" : ", NOT converged: raise --iterations");
  std::printf("  eigenvalues range over [%.6f, %.6f]\n", lo, hi);
  if (any_deformed_wall) {
    std::printf(
        "  contacts at t = 0 only: rho(B) = %.6f; with the walls touching every particle within "
        "%.3g radii of them: rho(B) = %.6f%s\n",
        std::abs(at_rest.dominant), reach, std::abs(loaded.dominant),
        estimate.loaded_used ? " (used below)" : "");
    for (const auto& w : sc.walls)
      if (w.deformed_overlap)
        std::printf(
            "  wall '%s': one contact alone gives 3 k_w / (4 pi E_p rho_min) = %.4f (walls: "
            "{deformed_overlap: false} removes the particle-wall loop)\n",
            w.name.c_str(), 3 * w.kn / (4 * 3.14159265358979323846 * E * rho));
  }
  std::printf(
      "  Eq. B15 (infinite simple-cubic lattice of the smallest radius): 3 k_n (1 + nu_p) / "
      "(pi E_p rho) = %.6f (ratio %.4f)\n",
      b15, radius / b15);
  print_lattice_limit(sc, rho, radius);
  std::printf("  lagged scheme (Eq. 37) %s: Eq. 39 needs rho(B) < 1\n",
              radius < 1 ? "converges" : "DIVERGES");
  std::printf("  at nu_p = %.4g it converges for E_p > %.6g Pa, i.e. k_n / (E_p rho) < %.6f\n", nu,
              e_min, x_max);
  std::printf("  relaxation: lagged: {relaxation: %.4f} gives the convergence factor %.4f%s\n",
              omega, factor, factor < 1 ? "" : " (no relaxation in (0, 1] converges)");
  if (!args.csv.empty())
    write_csv(args.csv, {radius, lo, hi, b15, E, nu, kn, rho, e_min, x_max, omega, factor,
                         lattice_limit(sc, rho)});
  return 0;
}

}  // namespace

int stability_command(const Args& args, int /*rank*/, bool& /*check_leaks*/) {
  if (!args.csv.empty()) check_writable_file("--csv", args.csv);  // before the work
  Scenario sc = parse_scenario(args.scenario, args.overrides);
  if (args.max_particles > 0) sc.specimen.max_particles = args.max_particles;
  return stability(sc, args);
}

}  // namespace ddem::cli
