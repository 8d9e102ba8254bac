// `ddem generate` (build the scenario's specimen, print its statistics, Table 2, and write it)
// and `ddem stats` (statistics of a particle file). Both run on all ranks of the job, each
// holding its share of the specimen: it is built (or read) by slices, the statistics are
// reductions over them, and the file is written by all ranks (HDF5) or through rank 0 one
// slice at a time (CSV). No rank ever holds the whole specimen.
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exchange.hpp"
#include "ddem/specimen/packing.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/specimen/specimen_io.hpp"
#include "ddem/specimen/specimen_stats.hpp"

namespace ddem::cli {

const char* const kGenerateHelp =
    "usage: ddem generate SCENARIO.yaml --out FILE.{csv,h5} [--set path.to.key=value ...]\n"
    "                     [--gap-tolerance T] [--max-particles N] [--quiet]\n"
    "\n"
    "Build the scenario's specimen (lattice, packing or file), print its statistics (Table 2)\n"
    "and write it as CSV or HDF5 (by extension: .h5/.hdf5 is HDF5), for use as specimen.file.\n"
    "Porosity refers to the packing's cylinder or box, or to the spheres' bounding box. A\n"
    "specimen is built on all ranks of the job (mpirun -n P ddem generate ...), each holding its\n"
    "share, with the same particles and the same statistics on any P.\n"
    "\n"
    "options:\n"
    "  --out FILE               the particle file to write, FILE.csv or FILE.h5 (required)\n"
    "  --set path.to.key=value  override any scenario key (YAML value syntax), repeatable\n"
    "  --gap-tolerance T        contacts: gap <= T (rho_i + rho_j) / 2, T >= 0; default the\n"
    "                           scenario's material.bond.gap_tolerance\n"
    "  --max-particles N        the most particles the specimen may have (default 1e8)\n"
    "  --quiet, -q              no packing progress lines\n"
    "  --help, -h               this help\n"
    "\n"
    "exit status: 0 done, 1 failure, 2 bad input (arguments, scenario or files)\n";

const char* const kStatsHelp =
    "usage: ddem stats FILE.{csv,h5} [--gap-tolerance T]\n"
    "                  [--cylinder D H | --box X0 Y0 Z0 X1 Y1 Z1 | --bounding-cylinder]\n"
    "\n"
    "Statistics of a particle file (Table 2). Porosity refers to the given domain, by default\n"
    "the spheres' bounding box. Runs on all ranks of the job, each reading its share of the\n"
    "file; the same figures on any number of ranks.\n"
    "\n"
    "options:\n"
    "  --gap-tolerance T        contacts: gap <= T (rho_i + rho_j) / 2, T >= 0 (default 0.05)\n"
    "  --cylinder D H           a cylinder of diameter D and height H (m; axis z, bottom centre\n"
    "                           at the origin, the packing layout)\n"
    "  --box X0 Y0 Z0 X1 Y1 Z1  a box given by two corners (m)\n"
    "  --bounding-cylinder      the spheres' bounding cylinder (axis z through the x-y centre of\n"
    "                           the bounding box)\n"
    "  --help, -h               this help\n"
    "\n"
    "exit status: 0 done, 1 failure, 2 bad input (arguments or files)\n";

namespace {

struct SpecimenArgs {
  std::string input, out;
  std::vector<std::string> overrides;
  std::vector<std::string> argv;  ///< the whole command line, for the provenance
  double gap_tolerance = -1;      // < 0: not given
  std::optional<ddem::DomainSpec> domain;
  bool bounding_cylinder = false;
  bool quiet = false;
  long long max_particles = 0;  // --max-particles (0: the default limit)
};

SpecimenArgs parse_specimen_args(int argc, char** argv) {
  SpecimenArgs a;
  a.argv.assign(argv, argv + argc);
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
    } else if (command == "generate" && arg == "--max-particles") {
      need(k, 1, "an integer >= 1");
      a.max_particles = parse_max_particles(argv[++k]);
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
      if (a.domain) throw ddem::InputError("give at most one of --cylinder, --box");
      ddem::DomainSpec d;
      d.shape = ddem::DomainSpec::Shape::cylinder;
      d.diameter = parse_number_arg(arg, argv[++k]);
      d.height = parse_number_arg(arg, argv[++k]);
      if (!(d.diameter > 0 && d.height > 0))
        throw ddem::InputError("--cylinder: expected D > 0 and H > 0 (m)");
      a.domain = d;
    } else if (command == "stats" && arg == "--box") {
      need(k, 6, "two corners X0 Y0 Z0 X1 Y1 Z1 (m)");
      if (a.domain) throw ddem::InputError("give at most one of --cylinder, --box");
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

/// Collective: this rank's share of the scenario's specimen (build_specimen_slice, as `ddem
/// run` builds it), with packing progress lines from rank 0.
ddem::SpecimenSlice build_on_ranks(const ddem::Scenario& sc, bool quiet, int rank) {
  if (!sc.specimen.packing) return ddem::build_specimen_slice(MPI_COMM_WORLD, sc.specimen);
  ddem::check_particle_limit(sc.specimen);
  ddem::PackingProgressCallback progress;
  if (!quiet && rank == 0)
    progress = [](const ddem::PackingProgress& p) {
      std::printf(
          "  packing: %lld particles, iteration %lld, radius scale %.5f, max overlap "
          "%.4f, %.1f s%s\n",
          static_cast<long long>(p.particles), static_cast<long long>(p.iteration), p.scale,
          p.max_overlap, p.seconds, p.done ? " (done)" : "");
      std::fflush(stdout);
    };
  return ddem::generate_packing_slice(MPI_COMM_WORLD, *sc.specimen.packing, progress).particles;
}

/// Collective: the statistics of the specimen built in `seconds` (printed by rank 0), then
/// the file, written by all ranks.
int report_and_write(const SpecimenArgs& a, const ddem::Scenario& sc, const ddem::SpecimenSlice& s,
                     double seconds, int rank) {
  const double tol = a.gap_tolerance >= 0 ? a.gap_tolerance : sc.material.bond.gap_tolerance;
  const ddem::DomainSpec domain = sc.specimen.packing
                                      ? sc.specimen.packing->domain
                                      : ddem::bounding_box_of_spheres(MPI_COMM_WORLD, s);
  const auto st = ddem::specimen_statistics(MPI_COMM_WORLD, s, domain, tol);
  const int ranks = ddem::size_of(MPI_COMM_WORLD);
  if (rank == 0) {
    char took[64];
    std::snprintf(took, sizeof took, " (%.1f s on %d rank%s)", seconds, ranks,
                  ranks > 1 ? "s" : "");
    print_statistics(
        "ddem generate: " + (sc.title.empty() ? sc.file : sc.title) + took, st,
        std::string(sc.specimen.packing ? "" : "porosity in the spheres' bounding box; ") +
            (a.gap_tolerance >= 0 ? "gap tolerance from --gap-tolerance"
                                  : "gap tolerance from material.bond.gap_tolerance"));
    std::fflush(stdout);
  }
  const ddem::Provenance provenance = ddem::make_provenance(MPI_COMM_WORLD, a.argv, a.overrides);
  ddem::write_specimen_file(MPI_COMM_WORLD, a.out, s, &provenance);
  if (rank == 0)
    std::printf("wrote %lld particles to %s\n", static_cast<long long>(st.particles),
                a.out.c_str());
  return 0;
}

/// Collective: work()'s exit code, the same on every rank. Bad input (thrown by every rank
/// alike) is printed by rank 0; an output failure (OutputError, thrown by every rank together)
/// as well, ending the job with MPI_Abort if HDF5 was left holding the file open (it would wait
/// in MPI_Finalize forever); any other failure by the rank that met it, then MPI_Abort.
template <class Work>
int collective_exit_code(int rank, Work work) {
  try {
    return work();
  } catch (const ddem::InputError& e) {
    if (rank == 0) print_error(e.what());
    return 2;
  } catch (const ddem::OutputError& e) {
    if (rank == 0) print_error(e.what());
    abort_if_hdf5_file_left_open();
    return 1;
  } catch (const std::exception& e) {
    print_error(e.what());
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  return 1;
}

/// `ddem generate` on every rank: the input is checked by all (one message, from the lowest
/// rank that found a fault), then the specimen built, described and written together.
int generate_command(int argc, char** argv, int rank) {
  SpecimenArgs a;
  ddem::Scenario sc;
  std::string error;
  try {
    a = parse_specimen_args(argc, argv);
    if (rank == 0) check_writable_file("--out", a.out);  // before the work
    sc = ddem::parse_scenario(a.input, a.overrides);
    if (a.max_particles > 0) sc.specimen.max_particles = a.max_particles;
  } catch (const ddem::InputError& e) {
    error = e.what();
  }
  error = ddem::first_error(MPI_COMM_WORLD, error);
  if (!error.empty()) {
    if (rank == 0) print_error(error);
    return finish_on_rank0(2);
  }
  const auto started = std::chrono::steady_clock::now();
  const int code = collective_exit_code(rank, [&] {
    // The same input on every rank: an InputError is thrown by all of them alike.
    const ddem::SpecimenSlice s = build_on_ranks(sc, a.quiet, rank);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return report_and_write(a, sc, s, seconds, rank);
  });
  MPI_Finalize();
  return code;
}

/// Collective: `ddem stats`, each rank reading its share of the file.
int specimen_file_statistics(const SpecimenArgs& a, int rank) {
  ddem::SpecimenSpec spec;  // the default particle limit, as for any specimen file
  spec.file = a.input;
  const ddem::SpecimenSlice s = ddem::build_specimen_slice(MPI_COMM_WORLD, spec);
  const double tol = a.gap_tolerance >= 0 ? a.gap_tolerance : 0.05;
  const ddem::DomainSpec domain = a.domain ? *a.domain
                                  : a.bounding_cylinder
                                      ? ddem::bounding_cylinder_of_spheres(MPI_COMM_WORLD, s)
                                      : ddem::bounding_box_of_spheres(MPI_COMM_WORLD, s);
  const auto st = ddem::specimen_statistics(MPI_COMM_WORLD, s, domain, tol);
  if (rank == 0)
    print_statistics("ddem stats: " + a.input, st,
                     a.domain              ? "porosity in the given domain"
                     : a.bounding_cylinder ? "porosity in the spheres' bounding cylinder"
                                           : "porosity in the spheres' bounding box");
  return 0;
}

}  // namespace

// Both on every rank; every rank returns the same code.
int specimen_command(int argc, char** argv, int rank) {
  if (std::string(argv[1]) == "generate") return generate_command(argc, argv, rank);
  const int code = collective_exit_code(
      rank, [&] { return specimen_file_statistics(parse_specimen_args(argc, argv), rank); });
  MPI_Finalize();
  return code;
}

}  // namespace ddem::cli
