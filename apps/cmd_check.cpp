// `ddem check SCENARIO.yaml`: validates a scenario and prints what a run of it would be (the
// resolved scenario, particles, time step, steps, memory per rank and wall time) without running
// it or writing anything.
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "commands.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/neighbor/neighbor.hpp"
#include "ddem/parallel/cell_partition.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/solver/simulation.hpp"

namespace ddem::cli {

const char* const kCheckHelp =
    "usage: ddem check SCENARIO.yaml [--set path.to.key=value ...] [--ranks P] [--cost US]\n"
    "\n"
    "Validate the scenario and print what a run of it would be, without running it or\n"
    "writing anything: the resolved scenario, the particle and bond counts, the time step and\n"
    "the step count (the set-up of a run: specimen, partition, contacts, critical step), an\n"
    "estimate of the memory per rank and of the wall time on P ranks. Bad input is reported\n"
    "as `ddem run` reports it (exit status 2).\n"
    "\n"
    "  memory per rank  the busiest rank of the P-rank partition (ddem partition): its owned\n"
    "                   and ghost particles times the bytes per particle of the field table,\n"
    "                   plus its share of the contacts times the bytes per contact; MPI,\n"
    "                   PETSc, HDF5 and the neighbor list come on top\n"
    "  wall time        particles x steps x the cost per particle-step / P: the single-rank\n"
    "                   benchmark of docs/performance.md (0.16 us rigid, 0.21 us deformable),\n"
    "                   the converged scheme 5 times the lagged one (3.5-8 measured,\n"
    "                   docs/schemes.md, Cost);\n"
    "                   output and imperfect scaling come on top\n"
    "\n"
    "options:\n"
    "  --set path.to.key=value  override any scenario key (YAML value syntax), repeatable\n"
    "  --ranks P                the rank count to estimate for (default: the ranks it runs on)\n"
    "  --cost US                the cost per particle-step in microseconds (one rank) instead\n"
    "                           of the documented one, e.g. from a run's summary.txt\n"
    "  --quiet, -q              only the estimates, not the resolved scenario\n"
    "  --help, -h               this help\n"
    "\n"
    "exit status: 0 valid, 1 failure, 2 bad input (arguments, scenario or files)\n";

namespace {

/// Cost per particle-step on one rank, s (docs/performance.md: medians of the 2026-12-14
/// ddem_bench runs; docs/schemes.md: a converged step costs 13 to 15 lagged ones).
constexpr double kCostRigid = 0.16e-6, kCostDeformable = 0.21e-6, kConvergedFactor = 5.0;

struct CheckOptions {
  int ranks = 0;    // 0: the ranks at hand
  double cost = 0;  // s per particle-step, 0: the documented one
};
CheckOptions g_check;  // set by check_command before the PETSc session starts

/// `ddem check`'s own options (--ranks, --cost) taken out of argv; the rest is `run`'s syntax.
Args parse_check_args(int argc, char** argv) {
  std::vector<char*> rest = {argv[0], argv[1]};
  std::string error;
  for (int k = 2; k < argc; ++k) {
    const std::string arg = argv[k];
    if ((arg == "--ranks" || arg == "--cost") && k + 1 < argc) {
      const std::string value = argv[++k];
      char* end = nullptr;
      if (arg == "--ranks") {
        const long n = std::strtol(value.c_str(), &end, 10);
        if (value.empty() || *end != '\0' || n < 1 || n > 100000000)
          error = "--ranks: expected an integer in [1, 100000000], got '" + value + "'";
        g_check.ranks = static_cast<int>(n);
      } else {
        const double us = std::strtod(value.c_str(), &end);
        if (value.empty() || *end != '\0' || !(us > 0) || !std::isfinite(us))
          error =
              "--cost: expected a number > 0 (microseconds per particle-step), got '" + value + "'";
        g_check.cost = us * 1e-6;
      }
    } else if (arg == "--ranks" || arg == "--cost") {
      error = arg + " needs a value";
    } else {
      rest.push_back(argv[k]);
    }
  }
  Args a = parse_args(static_cast<int>(rest.size()), rest.data());
  a.argv.assign(argv, argv + argc);
  if (a.error.empty()) a.error = error;
  if (a.error.empty() && !a.petsc.empty()) a.error = "check takes no PETSc options";
  return a;
}

std::string human_bytes(double b) {
  char text[32];
  if (b < 1e6)
    std::snprintf(text, sizeof text, "%.1f kB", b / 1e3);
  else if (b < 1e9)
    std::snprintf(text, sizeof text, "%.1f MB", b / 1e6);
  else
    std::snprintf(text, sizeof text, "%.2f GB", b / 1e9);
  return text;
}

std::string human_seconds(double s) {
  char text[48];
  if (s < 120)
    std::snprintf(text, sizeof text, "%.1f s", s);
  else if (s < 7200)
    std::snprintf(text, sizeof text, "%.1f min", s / 60);
  else
    std::snprintf(text, sizeof text, "%.1f h", s / 3600);
  return text;
}

/// The busiest rank of a P-rank run: owned + ghost particles (collective; the partition that
/// `ddem partition` plans).
PartitionPlan plan_for(const Simulation& sim, int ranks) {
  const Scenario& sc = sim.scenario();
  const ParticleStore& owned = sim.particles();
  ParticleStore p;
  p.reserve(owned.n_owned);
  for (std::size_t i = 0; i < owned.n_owned; ++i)
    p.push_back(owned.gid[i], owned.x[i], owned.radius[i], sc.material.density);
  p.n_owned = p.size();
  double rho_max = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i) rho_max = std::max(rho_max, p.radius[i]);
  rho_max = global_max(sim.comm(), rho_max);
  const double skin = sc.neighbor.skin * sim.min_radius();
  const double margin = sc.material.deformable ? sc.neighbor.strain_margin : 0.0;
  return plan_partition(sim.comm(), p, sim.global_particle_count(), ranks, margin, skin,
                        search_distance(rho_max, rho_max, margin, skin), 0.0);
}

/// Collective: the plan of a run of the checked scenario; rank 0 prints it.
void print_check(const Simulation& sim, const Diagnostics& d, int rank, int size) {
  const Scenario& sc = sim.scenario();
  const int ranks = g_check.ranks > 0 ? g_check.ranks : size;
  const auto steps = static_cast<std::int64_t>(std::ceil(sc.time.end / sim.dt() - 1e-9));
  const double contacts =
      global_sum(sim.comm(), static_cast<double>(sim.contacts().size()));  // held, all ranks
  const PartitionPlan plan = plan_for(sim, ranks);
  if (rank != 0) return;
  const auto n = sim.global_particle_count();
  std::size_t busiest = 0;
  for (std::size_t r = 1; r < plan.owned.size(); ++r)
    if (plan.owned[r] + plan.ghosts[r] > plan.owned[busiest] + plan.ghosts[busiest]) busiest = r;
  const double particles = static_cast<double>(plan.owned[busiest] + plan.ghosts[busiest]);
  const double rank_contacts = contacts * static_cast<double>(plan.owned[busiest]) / n;
  const double bytes = particles * ParticleStore::bytes_per_particle() +
                       rank_contacts * ContactStore::bytes_per_contact();
  double cost = sc.material.deformable ? kCostDeformable : kCostRigid;
  const auto& choice = sim.scheme_choice();  // scheme: auto decides while the Simulation is built
  if (choice.scheme == Scheme::converged) cost *= kConvergedFactor;
  if (g_check.cost > 0) cost = g_check.cost;
  const double wall = static_cast<double>(n) * static_cast<double>(steps) * cost / ranks;
  std::printf("ddem check: %s is valid\n", sc.file.c_str());
  std::printf("  particles        %lld, bonds %lld, contacts %lld\n", static_cast<long long>(n),
              static_cast<long long>(d.bonds_intact), static_cast<long long>(d.contacts_active));
  std::printf("  time step        %.6g s (%s; critical estimate %.6g s)\n", sim.dt(),
              sc.time.dt > 0 ? "time.dt" : "time.safety x the critical estimate",
              sim.critical_dt());
  std::printf("  steps            %lld to time.end = %g s\n", static_cast<long long>(steps),
              sc.time.end);
  if (choice.automatic)
    std::printf("  scheme           auto: %s, relaxation %.6g (%s)\n",
                to_string(choice.scheme).c_str(), choice.relaxation, choice.reason.c_str());
  std::printf(
      "  memory per rank  %s on %d rank%s (busiest: %lld owned + %lld ghost particles x "
      "%zu B, %.0f contacts x %zu B)\n",
      human_bytes(bytes).c_str(), ranks, ranks == 1 ? "" : "s",
      static_cast<long long>(plan.owned[busiest]), static_cast<long long>(plan.ghosts[busiest]),
      ParticleStore::bytes_per_particle(), rank_contacts, ContactStore::bytes_per_contact());
  std::printf("  wall time        %s on %d rank%s (%.3g particle-steps x %.3g us%s / %d)\n",
              human_seconds(wall).c_str(), ranks, ranks == 1 ? "" : "s",
              static_cast<double>(n) * static_cast<double>(steps), cost * 1e6,
              g_check.cost > 0 ? " (--cost)" : "", ranks);
}

int check_in_session(const Args& args, int rank, bool& /*check_leaks*/) {
  const Scenario sc = parse_scenario(args.scenario, args.overrides);
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const Simulation sim(MPI_COMM_WORLD, sc);  // the set-up only: no step, no file
  const Diagnostics d = sim.diagnostics();
  if (rank == 0 && !args.quiet) std::printf("%s", sc.resolved_yaml.c_str());
  print_check(sim, d, rank, size);
  return 0;
}

}  // namespace

const char* const kSchemaHelp =
    "usage: ddem schema\n"
    "\n"
    "Print the JSON Schema (draft 2020-12) of the scenario format, generated from the\n"
    "validator's key tables, for editors (YAML language servers) and scripts. The copy in\n"
    "docs/scenario.schema.json is this output; the CTest scenario_schema keeps them equal.\n"
    "The schema checks keys, types and ranges; cross-key rules (set references, exactly one\n"
    "of lattice/packing/file, ...) are ddem check's.\n";

int schema_command(int argc, char** /*argv*/, int rank) {
  int code = 0;
  if (rank == 0) {
    if (argc > 2) {
      print_error("schema takes no arguments (see ddem schema --help)");
      code = 2;
    } else {
      std::fputs(scenario_json_schema().c_str(), stdout);
    }
  }
  return finish_on_rank0(code);
}

int check_command(int argc, char** argv, int rank) {
  const Args args = parse_check_args(argc, argv);
  return run_in_petsc_session(args, argv[0], rank, check_in_session);
}

}  // namespace ddem::cli
