// ddem command-line program.
//   ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]
#include <mpi.h>
#include <petscsys.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include "ddem/leak_check.hpp"
#include "ddem/runner.hpp"
#include "ddem/scenario.hpp"
#include "ddem/simulation.hpp"

namespace {

const char* kUsage =
    "usage: ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]\n"
    "       ddem stability SCENARIO.yaml [--set ...] [--csv PATH] [--iterations N]\n"
    "       ddem --help | --version\n"
    "\n"
    "  run        run the scenario to time.end, writing into output.directory\n"
    "  stability  estimate the spectral radius of the lagged scheme's iteration matrix at t = 0\n"
    "             (Eq. 38-41), the stable range of E_p and a relaxation factor\n"
    "  --set      override any scenario key (YAML value syntax), repeatable\n"
    "  --quiet    no progress or summary on the terminal\n"
    "  --         everything after goes to PETSc (used by the converged scheme)\n";

struct Args {
  std::string command, scenario;
  std::vector<std::string> overrides;
  bool quiet = false;
  std::vector<std::string> petsc;
  std::string csv;
  int iterations = 3000;
  std::string error;
};

Args parse_args(int argc, char** argv) {
  Args a;
  int k = 1;
  if (k < argc) a.command = argv[k++];
  for (; k < argc; ++k) {
    const std::string arg = argv[k];
    if (arg == "--") {
      for (++k; k < argc; ++k) a.petsc.push_back(argv[k]);
      break;
    }
    if (arg == "--set") {
      if (k + 1 >= argc) {
        a.error = "--set needs an argument path.to.key=value";
        return a;
      }
      a.overrides.push_back(argv[++k]);
    } else if (arg.rfind("--set=", 0) == 0) {
      a.overrides.push_back(arg.substr(6));
    } else if (arg == "--csv" && k + 1 < argc) {
      a.csv = argv[++k];
    } else if (arg == "--iterations" && k + 1 < argc) {
      const std::string v = argv[++k];
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || n < 10 || n > 1000000) {
        a.error = "--iterations: expected an integer in [10, 1000000], got '" + v + "'";
        return a;
      }
      a.iterations = static_cast<int>(n);
    } else if (arg == "--quiet" || arg == "-q") {
      a.quiet = true;
    } else if (!arg.empty() && arg[0] == '-') {
      a.error = "unknown option '" + arg + "'";
      return a;
    } else if (a.scenario.empty()) {
      a.scenario = arg;
    } else {
      a.error = "unexpected argument '" + arg + "'";
      return a;
    }
  }
  return a;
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
  lagged.scheme = "lagged";
  ddem::Simulation sim(MPI_COMM_WORLD, lagged);
  const auto spec = sim.lagged_spectrum(args.iterations);
  if (rank != 0) return 0;

  const double E = sc.material.E_p, nu = sc.material.nu_p, kn = sc.material.kn;
  const double rho = sim.min_radius();
  const double radius = std::abs(spec.dominant);
  const double b15 = 3 * kn * (1 + nu) / (3.14159265358979323846 * E * rho);
  // rho(B) scales with 1/E_p (D ~ 1/E_p): the lagged scheme converges for E_p > E_p rho(B).
  const double e_min = E * radius;
  const double x_max = kn / (e_min * rho);
  // Relaxed lagging: eigenvalues 1 - w (1 - lambda); the best w centres the spectrum's image.
  const double lo = std::min(spec.dominant, spec.other_end),
               hi = std::max(spec.dominant, spec.other_end);
  double omega = 2.0 / (2.0 - lo - hi);
  if (omega > 1.0) omega = 1.0;
  const double factor = std::max(std::abs(1 - omega * (1 - lo)), std::abs(1 - omega * (1 - hi)));

  std::printf("ddem stability: %s\n", sc.title.empty() ? sc.file.c_str() : sc.title.c_str());
  std::printf("  particles %lld, E_p %.6g Pa, nu_p %.4g, k_n %.6g N/m, smallest radius %.6g m\n",
              static_cast<long long>(sim.global_particle_count()), E, nu, kn, rho);
  std::printf(
      "  spectral radius of the lagged iteration matrix rho(B) = %.6f (%d power iterations%s)\n",
      radius, spec.iterations, spec.converged ? "" : ", NOT converged: raise --iterations");
  std::printf("  eigenvalues range over [%.6f, %.6f]\n", lo, hi);
  std::printf(
      "  Eq. B15 (infinite simple-cubic lattice of the smallest radius): 3 k_n (1 + nu_p) / "
      "(pi E_p rho) = %.6f (ratio %.4f)\n",
      b15, radius / b15);
  std::printf("  lagged scheme (Eq. 37) %s: Eq. 39 needs rho(B) < 1\n",
              radius < 1 ? "converges" : "DIVERGES");
  std::printf("  at nu_p = %.4g it converges for E_p > %.6g Pa, i.e. k_n / (E_p rho) < %.6f\n", nu,
              e_min, x_max);
  std::printf("  relaxation: lagged: {relaxation: %.4f} gives the convergence factor %.4f%s\n",
              omega, factor, factor < 1 ? "" : " (no relaxation in (0, 1] converges)");
  if (!args.csv.empty()) {
    std::FILE* f = std::fopen(args.csv.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write '" + args.csv + "'");
    std::fprintf(f,
                 "spectral_radius,lambda_min,lambda_max,b15,E_p,nu_p,kn,rho_min,E_p_min_stable,"
                 "kn_over_Ep_rho_max_stable,omega,relaxed_factor\n");
    std::fprintf(f, "%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g\n",
                 radius, lo, hi, b15, E, nu, kn, rho, e_min, x_max, omega, factor);
    std::fclose(f);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const Args args = parse_args(argc, argv);
  auto fail = [&](const std::string& msg, int code) {
    if (rank == 0) std::fprintf(stderr, "ddem: error: %s\n", msg.c_str());
    ddem::check_leaks_before_finalize();
    MPI_Finalize();
    return code;
  };
  if (args.command == "--help" || args.command == "-h" || args.command == "help") {
    if (rank == 0) std::fputs(kUsage, stdout);
    MPI_Finalize();
    return 0;
  }
  if (args.command == "--version") {
    if (rank == 0) std::printf("ddem 0.1.0\n");
    MPI_Finalize();
    return 0;
  }
  if (args.command != "run" && args.command != "stability") {
    if (rank == 0) std::fputs(kUsage, stderr);
    return fail(
        args.command.empty() ? "no command given" : "unknown command '" + args.command + "'", 2);
  }
  if (!args.error.empty()) return fail(args.error, 2);
  if (args.scenario.empty()) return fail("run needs a scenario file", 2);

  // PETSc gets exactly the options after "--".
  std::vector<std::string> petsc_store = {argv[0]};
  petsc_store.insert(petsc_store.end(), args.petsc.begin(), args.petsc.end());
  std::vector<char*> petsc_argv;
  for (auto& s : petsc_store) petsc_argv.push_back(s.data());
  petsc_argv.push_back(nullptr);
  int petsc_argc = static_cast<int>(petsc_store.size());
  char** petsc_args = petsc_argv.data();
  if (PetscInitialize(&petsc_argc, &petsc_args, nullptr, nullptr) != 0)
    return fail("PETSc initialisation failed", 1);

  int code = 0;
  try {
    const ddem::Scenario sc = ddem::parse_scenario(args.scenario, args.overrides);
    if (args.command == "stability") {
      code = stability(sc, args);
    } else {
      if (!args.petsc.empty() && sc.scheme == "lagged" && rank == 0)
        std::fprintf(stderr, "ddem: warning: PETSc options are not used by the lagged scheme\n");
      code = ddem::run_scenario(MPI_COMM_WORLD, sc, args.quiet).exit_code;
    }
  } catch (const ddem::InputError& e) {
    // Every rank read the same input and failed the same way; rank 0 speaks for all.
    if (rank == 0) std::fprintf(stderr, "ddem: error: %s\n", e.what());
    code = 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ddem: error (rank %d): %s\n", rank, e.what());
    PetscFinalize();
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  ddem::check_leaks_before_finalize();
  PetscFinalize();
  MPI_Finalize();
  return code;
}
