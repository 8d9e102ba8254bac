// `ddem generate` (build the scenario's specimen, print its statistics, Table 2, and write it)
// and `ddem stats` (statistics of a particle file). A packing is generated on all ranks of the
// job together; the statistics and the file are rank 0's (the others wait).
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
    "packing is generated on all ranks of the job (mpirun -n P ddem generate ...), with the same\n"
    "result on any P; rank 0 computes the statistics and writes the file.\n"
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
    "the spheres' bounding box. Runs on rank 0 only.\n"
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

/// Collective: the scenario's specimen, whole on rank 0 (empty elsewhere). A packing is
/// generated on all ranks (generate_packing_slice) and its slices gathered; anything else is
/// built by rank 0 alone.
ddem::SpecimenParticles build_on_ranks(const ddem::Scenario& sc, bool quiet, int rank) {
  if (!sc.specimen.packing)
    return rank == 0 ? ddem::build_specimen(sc.specimen) : ddem::SpecimenParticles{};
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
  const ddem::PackingSliceResult r =
      ddem::generate_packing_slice(MPI_COMM_WORLD, *sc.specimen.packing, progress);
  ddem::SpecimenParticles s;
  s.x = ddem::gather_to_root(MPI_COMM_WORLD, r.particles.x);  // ids in rank order: ascending
  s.radius = ddem::gather_to_root(MPI_COMM_WORLD, r.particles.radius);
  return s;
}

/// work()'s exit code, or 2 (bad input) or 1 (failure) with the message printed.
template <class Work>
int exit_code_of(Work work) {
  try {
    return work();
  } catch (const ddem::InputError& e) {
    print_error(e.what());
    return 2;
  } catch (const std::exception& e) {
    print_error(e.what());
    return 1;
  }
}

/// Rank 0: the statistics of the specimen `s` built in `seconds`, then the file.
int report_and_write(const SpecimenArgs& a, const ddem::Scenario& sc,
                     const ddem::SpecimenParticles& s, double seconds) {
  const double tol = a.gap_tolerance >= 0 ? a.gap_tolerance : sc.material.bond.gap_tolerance;
  const ddem::DomainSpec domain =
      sc.specimen.packing ? sc.specimen.packing->domain : ddem::bounding_box_of_spheres(s);
  const auto st = ddem::specimen_statistics(s, domain, tol);
  char took[64];
  std::snprintf(took, sizeof took, " (%.1f s on %d rank%s)", seconds, ddem::size_of(MPI_COMM_WORLD),
                ddem::size_of(MPI_COMM_WORLD) > 1 ? "s" : "");
  print_statistics(
      "ddem generate: " + (sc.title.empty() ? sc.file : sc.title) + took, st,
      std::string(sc.specimen.packing ? "" : "porosity in the spheres' bounding box; ") +
          (a.gap_tolerance >= 0 ? "gap tolerance from --gap-tolerance"
                                : "gap tolerance from material.bond.gap_tolerance"));
  // The file is rank 0's: so is its provenance.
  const ddem::Provenance provenance = ddem::make_provenance(MPI_COMM_SELF, a.argv, a.overrides);
  ddem::write_specimen_file(a.out, s, &provenance);
  std::printf("wrote %zu particles to %s\n", s.size(), a.out.c_str());
  return 0;
}

/// `ddem generate` on every rank: the input is checked by all (one message, from the lowest
/// rank that found a fault), the specimen built together, the rest done by rank 0.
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
  int code = 0;
  const auto started = std::chrono::steady_clock::now();
  ddem::SpecimenParticles s;
  try {  // the same input on every rank: an InputError is thrown by all of them alike
    s = build_on_ranks(sc, a.quiet, rank);
  } catch (const ddem::InputError& e) {
    if (rank == 0) print_error(e.what());
    return finish_on_rank0(2);
  } catch (const std::exception& e) {
    print_error(e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (rank == 0) code = exit_code_of([&] { return report_and_write(a, sc, s, seconds); });
  return finish_on_rank0(code);
}

int specimen_file_statistics(const SpecimenArgs& a) {
  const ddem::SpecimenParticles s = ddem::read_specimen_file(a.input);
  ddem::check_particle_extent(s, a.input);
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

}  // namespace

// generate: on every rank (generate_command). stats: everything on rank 0, one message and
// exit code 2 for bad input. Every rank returns the same code.
int specimen_command(int argc, char** argv, int rank) {
  if (std::string(argv[1]) == "generate") return generate_command(argc, argv, rank);
  int code = 0;
  if (rank == 0)
    code = exit_code_of([&] { return specimen_file_statistics(parse_specimen_args(argc, argv)); });
  return finish_on_rank0(code);
}

}  // namespace ddem::cli
