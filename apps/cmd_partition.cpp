// `ddem partition SCENARIO.yaml --ranks P`: the partition a P-rank run would make, computed on
// the ranks at hand, for planning cluster jobs (issue 12).
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <string>
#include <vector>

#include "commands.hpp"
#include "ddem/core/leak_check.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/neighbor/neighbor.hpp"
#include "ddem/parallel/cell_partition.hpp"
#include "ddem/specimen/specimen.hpp"

namespace ddem::cli {

const char* const kPartitionHelp =
    "usage: ddem partition SCENARIO.yaml --ranks P [--cell-particles K]\n"
    "                      [--set path.to.key=value ...]\n"
    "\n"
    "Plan a run on P ranks without running it: build the specimen, partition it as a P-rank\n"
    "run would (cells along a space-filling curve, METIS on the cell graph, then the part\n"
    "boundaries smoothed particle by particle) and print the owned and ghost particles per\n"
    "rank (min, mean, max), the pairs cut, the balance and the bytes the ghost refreshes of\n"
    "one step would exchange. Runs on any number of ranks, e.g. one node's worth for a job of\n"
    "thousands of ranks.\n"
    "\n"
    "options:\n"
    "  --ranks P                the rank count to plan for, an integer >= 1\n"
    "  --cell-particles K       about K particles per cell of the graph METIS partitions,\n"
    "                           1 to 1000000 (default 256, what a run uses; 1 is a\n"
    "                           particle-level graph partitioned by METIS alone, to\n"
    "                           compare the partition quality)\n"
    "  --set path.to.key=value  override any scenario key (YAML value syntax), repeatable\n"
    "  --help, -h               this help\n"
    "\n"
    "exit status: 0 done, 1 failure, 2 bad input (arguments, scenario or files)\n";

namespace {

struct PartitionArgs {
  std::string scenario;
  std::vector<std::string> overrides;
  int ranks = 0;
  std::int64_t cell_particles = 256;
};

PartitionArgs parse_partition_args(int argc, char** argv) {
  PartitionArgs a;
  for (int k = 2; k < argc; ++k) {
    const std::string arg = argv[k];
    if (arg == "--ranks" && k + 1 < argc) {
      const std::string value = argv[++k];
      char* end = nullptr;
      const long n = std::strtol(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || n < 1 || n > 100000000)
        throw InputError("--ranks: expected an integer in [1, 100000000], got '" + value + "'");
      a.ranks = static_cast<int>(n);
    } else if (arg == "--cell-particles" && k + 1 < argc) {
      const std::string value = argv[++k];
      char* end = nullptr;
      const long n = std::strtol(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || n < 1 || n > 1000000)
        throw InputError("--cell-particles: expected an integer in [1, 1000000], got '" + value +
                         "'");
      a.cell_particles = n;
    } else if (arg == "--set" && k + 1 < argc) {
      a.overrides.push_back(argv[++k]);
    } else if (!arg.empty() && arg[0] != '-' && a.scenario.empty()) {
      a.scenario = arg;
    } else {
      throw InputError("partition: unexpected argument '" + arg + "' (see ddem partition --help)");
    }
  }
  if (a.scenario.empty()) throw InputError("partition needs a scenario file");
  if (a.ranks == 0) throw InputError("partition needs --ranks P (the rank count to plan for)");
  return a;
}

struct Spread {
  double min, mean, max;
};
Spread spread(const std::vector<std::int64_t>& v) {
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return {static_cast<double>(*lo),
          std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()),
          static_cast<double>(*hi)};
}

void print_plan(const PartitionPlan& plan, std::int64_t n, int computed_on, bool deformable,
                double per_ghost) {
  const Spread owned = spread(plan.owned), ghosts = spread(plan.ghosts);
  const double max_ghosts = ghosts.max;
  std::printf("partition plan for %d ranks (computed on %d): %lld particles\n", plan.parts,
              computed_on, static_cast<long long>(n));
  std::printf("  owned per rank:  min %.0f  mean %.1f  max %.0f\n", owned.min, owned.mean,
              owned.max);
  std::printf(
      "  ghosts per rank: min %.0f  mean %.1f  max %.0f  (particles with a candidate "
      "pair to the rank)\n",
      ghosts.min, ghosts.mean, ghosts.max);
  std::printf("  edge cut %lld pairs, imbalance %.3f (max/mean work: particles + pairs)\n",
              static_cast<long long>(plan.edge_cut), plan.imbalance);
  std::printf(
      "  halo per step: %.3g MB in all, %.3g MB for the busiest rank (%.0f B per ghost: "
      "x, v, w%s)\n",
      plan.halo_bytes_per_step / 1e6, max_ghosts * per_ghost / 1e6, per_ghost,
      deformable ? ", deformation" : "");
}

}  // namespace

int partition_command(int argc, char** argv, int rank) {
  int code = 0;
  try {
    const PartitionArgs a = parse_partition_args(argc, argv);
    const Scenario sc = parse_scenario(a.scenario, a.overrides);
    const SpecimenSlice slice = build_specimen_slice(MPI_COMM_WORLD, sc.specimen);
    ParticleStore p;
    p.reserve(slice.size());  // one allocation per field, not a growth per particle
    for (std::size_t i = 0; i < slice.size(); ++i)
      p.push_back(slice.id[i], slice.x[i], slice.radius[i], sc.material.density);
    p.n_owned = p.size();
    double rho[2] = {0, 0};  // max radius, -min radius
    for (std::size_t i = 0; i < p.n_owned; ++i)
      rho[0] = std::max(rho[0], p.radius[i]), rho[1] = std::max(rho[1], -p.radius[i]);
    rho[1] = p.n_owned ? rho[1] : -1e300;
    MPI_Allreduce(MPI_IN_PLACE, rho, 2, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    const double skin = sc.neighbor.skin * -rho[1];
    const double margin = sc.material.deformable ? sc.neighbor.strain_margin : 0.0;
    // What one step's ghost refreshes send per ghost: the motion fields, and the strain ones
    // for deformable particles (the field table's classes).
    const double per_ghost = static_cast<double>(
        packed_bytes(static_cast<SyncMask>(GhostSync::motion)) +
        (sc.material.deformable ? packed_bytes(static_cast<SyncMask>(GhostSync::strain)) : 0));
    const PartitionPlan plan =
        plan_partition(MPI_COMM_WORLD, p, slice.n_global, a.ranks, margin, skin,
                       search_distance(rho[0], rho[0], margin, skin), per_ghost, a.cell_particles);
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    if (rank == 0) print_plan(plan, slice.n_global, size, sc.material.deformable, per_ghost);
  } catch (const InputError& e) {
    if (rank == 0) print_error(e.what());
    code = 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ddem: error (rank %d): %s\n", rank, e.what());
    code = 1;
  }
  check_leaks_before_finalize();
  MPI_Finalize();
  return code;
}

}  // namespace ddem::cli
