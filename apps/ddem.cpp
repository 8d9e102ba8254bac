// ddem command-line program.
//   ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]
#include <mpi.h>
#include <petscsys.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "analyze.hpp"
#include "ddem/core/leak_check.hpp"
#include "ddem/io/checkpoint.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/run/runner.hpp"
#include "ddem/solver/simulation.hpp"
#include "ddem/specimen/packing.hpp"
#include "ddem/specimen/specimen_io.hpp"
#include "ddem/specimen/specimen_stats.hpp"

namespace {

const char* kUsage =
    "usage: ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]\n"
    "       ddem run --restart CHECKPOINT.h5 [--set ...] [--quiet] [-- PETSc options]\n"
    "       ddem stability SCENARIO.yaml [--set ...] [--csv PATH] [--iterations N]\n"
    "       ddem generate SCENARIO.yaml --out FILE.{csv,h5} [--set ...] [--gap-tolerance T]\n"
    "                     [--quiet]\n"
    "       ddem stats FILE.{csv,h5} [--gap-tolerance T]\n"
    "                  [--cylinder D H | --box X0 Y0 Z0 X1 Y1 Z1 | --bounding-cylinder]\n"
    "       ddem analyze RUN_DIR [--range LO HI] [--strain bagi|plate] [--json FILE]\n"
    "       ddem --help | --version\n"
    "\n"
    "  run        run the scenario to time.end, writing into output.directory\n"
    "  stability  estimate the spectral radius of the lagged scheme's iteration matrix at t = 0\n"
    "             (Eq. 38-41), the stable range of E_p and a relaxation factor\n"
    "  --restart  continue a checkpointed run, on any number of ranks; the scenario is the\n"
    "             checkpoint's, output goes beside the checkpoint; --set may change time.end,\n"
    "             output.*, checkpoint.*, partition.*, instability.* and title\n"
    "  generate   build the scenario's specimen, print its statistics (Table 2) and write it\n"
    "  stats      statistics of a particle file; porosity in the given domain (m; cylinder\n"
    "             axis z, bottom centre at the origin), default the spheres' bounding box;\n"
    "             gap tolerance default 0.05 (contacts: gap <= T (rho_i + rho_j) / 2)\n"
    "  analyze    E and nu of a run with a `macro` section over the linear range (default plate\n"
    "             stress 10-50% of the peak; --range: axial strains, compression positive),\n"
    "             their dimensionless forms, Voigt's estimates and the peak stress; --json FILE\n"
    "             also writes every printed value to FILE (JSON, full precision)\n"
    "  --set      override any scenario key (YAML value syntax), repeatable\n"
    "  --quiet    no progress or summary on the terminal\n"
    "  --         everything after goes to PETSc (used by the converged scheme)\n";

struct Args {
  std::string command, scenario;
  std::vector<std::string> overrides;
  bool quiet = false;
  std::vector<std::string> petsc;
  std::string csv;
  std::string restart;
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
    } else if (arg == "--restart") {
      if (k + 1 >= argc) {
        a.error = "--restart needs a checkpoint file";
        return a;
      }
      a.restart = argv[++k];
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
  lagged.scheme = ddem::Scheme::lagged;
  ddem::Simulation sim(MPI_COMM_WORLD, lagged);
  const auto at_rest = sim.lagged_spectrum(args.iterations);
  // Under load the plates touch the particles next to them: linearise about that contact too
  // (within the bond gap tolerance, or 5% of a radius).
  const bool any_deformed_wall = std::any_of(sc.walls.begin(), sc.walls.end(),
                                             [](const auto& w) { return w.deformed_overlap; });
  const double reach =
      sc.material.bond.enabled ? std::max(sc.material.bond.gap_tolerance, 0.05) : 0.05;
  const auto loaded =
      any_deformed_wall ? sim.lagged_spectrum(args.iterations, 1e-7, reach) : at_rest;
  const auto& spec = std::abs(loaded.dominant) > std::abs(at_rest.dominant) ? loaded : at_rest;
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
  if (any_deformed_wall) {
    std::printf(
        "  contacts at t = 0 only: rho(B) = %.6f; with the walls touching every particle within "
        "%.3g radii of them: rho(B) = %.6f%s\n",
        std::abs(at_rest.dominant), reach, std::abs(loaded.dominant),
        &spec == &loaded ? " (used below)" : "");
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

// The scenario of a restart: the checkpoint's own, written beside the checkpoint unless
// output.directory is set, with only run-control keys open to --set.
ddem::Scenario restart_scenario(const ddem::CheckpointData& ck, const Args& args) {
  static const char* const kOpen[] = {"time.end",   "output.",      "checkpoint.",
                                      "partition.", "instability.", "title"};
  for (const std::string& o : args.overrides) {
    const std::string key = o.substr(0, o.find('='));
    bool open = false;
    for (const char* prefix : kOpen) open = open || key.rfind(prefix, 0) == 0;
    if (!open)
      throw ddem::InputError("--set " + o + ": key '" + key +
                             "' cannot change on a restart (the checkpointed state was computed "
                             "with it); expected one of time.end, output.*, checkpoint.*, "
                             "partition.*, instability.*, title");
  }
  std::filesystem::path dir = std::filesystem::path(args.restart).parent_path();
  if (dir.empty()) dir = ".";
  std::vector<std::string> overrides = {"output.directory=\"" + dir.string() + "\""};
  overrides.insert(overrides.end(), args.overrides.begin(), args.overrides.end());
  return ddem::parse_scenario_text(ck.scenario_yaml, args.restart + " (its stored scenario)",
                                   overrides);
}

// ---- `ddem generate` and `ddem stats` (serial: rank 0 computes, the others wait) ----

struct SpecimenArgs {
  std::string input, out;
  std::vector<std::string> overrides;
  double gap_tolerance = -1;  // < 0: not given
  std::optional<ddem::DomainSpec> domain;
  bool bounding_cylinder = false;
  bool quiet = false;
};

double parse_number_arg(const std::string& option, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v))
    throw ddem::InputError(option + ": expected a number, got '" + text + "'");
  return v;
}

SpecimenArgs parse_specimen_args(int argc, char** argv) {
  SpecimenArgs a;
  const std::string command = argv[1];
  auto need = [&](int k, int count, const std::string& what) {
    if (k + count >= argc) throw ddem::InputError(std::string(argv[k]) + " needs " + what);
  };
  for (int k = 2; k < argc; ++k) {
    const std::string arg = argv[k];
    if (command == "generate" && arg == "--out") {
      need(k, 1, "a file name FILE.csv or FILE.h5");
      a.out = argv[++k];
    } else if (command == "generate" && arg == "--set") {
      need(k, 1, "an argument path.to.key=value");
      a.overrides.push_back(argv[++k]);
    } else if (command == "generate" && (arg == "--quiet" || arg == "-q")) {
      a.quiet = true;
    } else if (arg == "--gap-tolerance") {
      need(k, 1, "a number >= 0");
      a.gap_tolerance = parse_number_arg(arg, argv[++k]);
      if (a.gap_tolerance < 0)
        throw ddem::InputError("--gap-tolerance: expected a number >= 0, got " +
                               std::string(argv[k]));
    } else if (command == "stats" && arg == "--cylinder") {
      need(k, 2, "a diameter and a height D H (m)");
      ddem::DomainSpec d;
      d.shape = ddem::DomainSpec::Shape::cylinder;
      d.diameter = parse_number_arg(arg, argv[++k]);
      d.height = parse_number_arg(arg, argv[++k]);
      if (!(d.diameter > 0 && d.height > 0))
        throw ddem::InputError("--cylinder: expected D > 0 and H > 0 (m)");
      a.domain = d;
    } else if (command == "stats" && arg == "--box") {
      need(k, 6, "two corners X0 Y0 Z0 X1 Y1 Z1 (m)");
      ddem::DomainSpec d;
      d.shape = ddem::DomainSpec::Shape::box;
      for (int c = 0; c < 3; ++c) d.min[c] = parse_number_arg(arg, argv[++k]);
      for (int c = 0; c < 3; ++c) d.max[c] = parse_number_arg(arg, argv[++k]);
      for (int c = 0; c < 3; ++c)
        if (!(d.max[c] > d.min[c]))
          throw ddem::InputError("--box: expected X1 > X0, Y1 > Y0 and Z1 > Z0");
      a.domain = d;
    } else if (command == "stats" && arg == "--bounding-cylinder") {
      a.bounding_cylinder = true;
    } else if (!arg.empty() && arg[0] == '-') {
      throw ddem::InputError("unknown option '" + arg + "' for " + command);
    } else if (a.input.empty()) {
      a.input = arg;
    } else {
      throw ddem::InputError("unexpected argument '" + arg + "'");
    }
  }
  if (a.input.empty())
    throw ddem::InputError(command + " needs " +
                           (command == "generate" ? "a scenario file" : "a particle file"));
  if (command == "generate" && a.out.empty())
    throw ddem::InputError("generate needs --out FILE.csv or --out FILE.h5");
  if (a.domain && a.bounding_cylinder)
    throw ddem::InputError("give at most one of --cylinder, --box, --bounding-cylinder");
  return a;
}

void print_statistics(const std::string& what, const ddem::SpecimenStatistics& st,
                      const std::string& domain_note) {
  std::printf("%s\n%s", what.c_str(), ddem::format_statistics(st).c_str());
  if (!domain_note.empty()) std::printf("  (%s)\n", domain_note.c_str());
}

int generate_specimen(const SpecimenArgs& a) {
  const ddem::Scenario sc = ddem::parse_scenario(a.input, a.overrides);
  ddem::PackingProgressCallback progress;
  if (!a.quiet)
    progress = [](const ddem::PackingProgress& p) {
      std::printf(
          "  packing: %lld particles, iteration %lld, radius scale %.5f, max overlap "
          "%.4f, %.1f s%s\n",
          static_cast<long long>(p.particles), static_cast<long long>(p.iteration), p.scale,
          p.max_overlap, p.seconds, p.done ? " (done)" : "");
      std::fflush(stdout);
    };
  const auto started = std::chrono::steady_clock::now();
  const ddem::SpecimenParticles s = ddem::build_specimen(sc.specimen, progress);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const double tol = a.gap_tolerance >= 0 ? a.gap_tolerance : sc.material.bond.gap_tolerance;
  const ddem::DomainSpec domain =
      sc.specimen.packing ? sc.specimen.packing->domain : ddem::bounding_box_of_spheres(s);
  const auto st = ddem::specimen_statistics(s, domain, tol);
  char took[32];
  std::snprintf(took, sizeof took, " (%.1f s)", seconds);
  print_statistics(
      "ddem generate: " + (sc.title.empty() ? sc.file : sc.title) + took, st,
      std::string(sc.specimen.packing ? "" : "porosity in the spheres' bounding box; ") +
          (a.gap_tolerance >= 0 ? "gap tolerance from --gap-tolerance"
                                : "gap tolerance from material.bond.gap_tolerance"));
  ddem::write_specimen_file(a.out, s);
  std::printf("wrote %zu particles to %s\n", s.size(), a.out.c_str());
  return 0;
}

int specimen_file_statistics(const SpecimenArgs& a) {
  const ddem::SpecimenParticles s = ddem::read_specimen_file(a.input);
  const double tol = a.gap_tolerance >= 0 ? a.gap_tolerance : 0.05;
  const ddem::DomainSpec domain = a.domain              ? *a.domain
                                  : a.bounding_cylinder ? ddem::bounding_cylinder_of_spheres(s)
                                                        : ddem::bounding_box_of_spheres(s);
  const auto st = ddem::specimen_statistics(s, domain, tol);
  print_statistics("ddem stats: " + a.input, st,
                   a.domain              ? "porosity in the given domain"
                   : a.bounding_cylinder ? "porosity in the spheres' bounding cylinder"
                                         : "porosity in the spheres' bounding box");
  return 0;
}

// `ddem generate` / `ddem stats`: everything on rank 0, one message and exit code 2 for bad
// input; every rank returns the same code.
int specimen_command(int argc, char** argv, int rank) {
  int code = 0;
  if (rank == 0) {
    try {
      const SpecimenArgs a = parse_specimen_args(argc, argv);
      code =
          std::string(argv[1]) == "generate" ? generate_specimen(a) : specimen_file_statistics(a);
    } catch (const ddem::InputError& e) {
      std::fprintf(stderr, "ddem: error: %s\n", e.what());
      code = 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "ddem: error: %s\n", e.what());
      code = 1;
    }
  }
  MPI_Bcast(&code, 1, MPI_INT, 0, MPI_COMM_WORLD);
  MPI_Finalize();
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (argc > 1 && std::strcmp(argv[1], "analyze") == 0) {
    const int code = rank == 0 ? analyze_command(argc, argv) : 0;
    int shared = code;
    MPI_Bcast(&shared, 1, MPI_INT, 0, MPI_COMM_WORLD);
    MPI_Finalize();
    return shared;
  }
  if (argc > 1 && (std::strcmp(argv[1], "generate") == 0 || std::strcmp(argv[1], "stats") == 0))
    return specimen_command(argc, argv, rank);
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
  if (!args.restart.empty() && args.command != "run")
    return fail("--restart belongs to the run command", 2);
  if (!args.restart.empty() && !args.scenario.empty())
    return fail(
        "give either a scenario file or --restart CHECKPOINT, not both (a restart uses "
        "the scenario stored in the checkpoint)",
        2);
  if (args.scenario.empty() && args.restart.empty())
    return fail(args.command + " needs a scenario file", 2);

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
    if (!args.restart.empty()) {
      // Every rank reads the checkpoint (the same file, the same outcome).
      const ddem::CheckpointData ck = ddem::read_checkpoint(args.restart);
      const ddem::Scenario sc = restart_scenario(ck, args);
      ddem::RunOptions options;
      options.quiet = args.quiet;
      options.restart = &ck;
      code = ddem::run_scenario(MPI_COMM_WORLD, sc, options).exit_code;
      PetscFinalize();
      MPI_Finalize();
      return code;
    }
    const ddem::Scenario sc = ddem::parse_scenario(args.scenario, args.overrides);
    if (args.command == "stability") {
      code = stability(sc, args);
    } else {
      if (!args.petsc.empty() && sc.scheme == ddem::Scheme::lagged && rank == 0)
        std::fprintf(stderr, "ddem: warning: PETSc options are not used by the lagged scheme\n");
      ddem::RunOptions options;
      options.quiet = args.quiet;
      code = ddem::run_scenario(MPI_COMM_WORLD, sc, options).exit_code;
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
