// Benchmark: time per particle-step of the whole step and of each phase, for rigid and
// deformable particles on a bonded lattice (simple cubic or face-centred cubic) or a bonded
// particle file (a dense packing from `ddem generate`), and memory per particle. Prints figures;
// asserts nothing about speed.
//   ddem_bench [--n EDGE] [--steps S] [--mode both|rigid|deformable] [--warmup W]
//              [--lattice sc|fcc | --specimen FILE.{h5,csv}]
//   (default EDGE 47 -> 103,823 particles, S 200, both, W 15 EDGE or 300 for a file, sc; a file
//   is bonded where the gap is at most 5% of the pair's mean radius, Table 2's rule)
// Besides the human-readable line, every measurement prints one machine-readable line
//   BENCH {"lattice": ..., "mode": ..., "ranks": ..., "step_us": ..., "phase_us": {...}, ...}
// (JSON after the tag; times in microseconds per particle-step, wall time of the slowest rank
// for the step, rank 0's phase timers), which scripts/bench_peers.py collects.
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>

#include "ddem/solver/simulation.hpp"

namespace {

// The lattice with `edge` sites per edge (SC: edge^3 particles; FCC: edge^3 + 3 edge (edge - 1)^2),
// or the particle file `specimen` when it is not empty.
ddem::Scenario bench_scenario(int edge, bool deformable, ddem::LatticeType type,
                              const std::string& specimen) {
  ddem::Scenario sc;
  sc.file = "<benchmark>";
  if (specimen.empty()) {
    ddem::LatticeSpec lat;
    lat.type = type;
    lat.counts = {edge, edge, edge};
    lat.radius = 1e-3;
    sc.specimen.lattice = lat;
  } else {
    sc.specimen.file = specimen;
    sc.where = ddem::KeyLocations(sc.file);
    sc.where.lines["specimen.file"] = "--specimen";  // messages about the file name the option
    sc.material.bond.gap_tolerance = 0.05;
  }
  sc.material.density = 9899;
  sc.material.kn = 1e8;
  sc.material.kt_over_kn = 0.1;
  sc.material.xi_n = 1.3;
  sc.material.deformable = deformable;
  sc.material.E_p = 2e11;
  sc.material.nu_p = 0.33;
  ddem::SetSpec top, bottom;
  top.name = "top";
  top.kind = ddem::SetSpec::Kind::layer;
  bottom = top;
  bottom.name = "bottom";
  bottom.layer_max = false;
  sc.sets = {top, bottom};
  sc.constraints = {{"bottom", ddem::fix_z}};
  ddem::LoadSpec load;
  load.set = "top";
  load.curve.points = {{0.0, 0.0}, {1e-3, 1e4}};
  sc.loads = {load};
  sc.time.end = 1.0;
  return sc;
}

long rss_kib() {
  std::ifstream f("/proc/self/status");
  std::string key;
  long value = 0;
  while (f >> key) {
    if (key == "VmRSS:") {
      f >> value;
      return value;
    }
    f.ignore(1 << 20, '\n');
  }
  return -1;
}

struct Figures {
  double step_us, contact_us, strain_us, neighbor_us;
  long long rebuilds = 0;  // neighbor-list rebuilds during the timed steps
};

struct BenchCase {
  int edge, steps, warmup;
  bool deformable;
  ddem::LatticeType lattice;
  const char* lattice_name;  ///< "sc", "fcc" or "packing" (a file)
  std::string specimen;      ///< the particle file, or empty for a lattice
};

// The machine-readable line: every phase per particle-step (rank 0's timers).
void print_json(const BenchCase& c, const ddem::Simulation& sim, const ddem::PhaseTimes& d,
                double step_us, double ps, double contacts_per_particle, double bytes,
                double rss_growth, int ranks, long long rebuilds) {
  const std::pair<const char*, double> phases[] = {
      {"integrate", d.integrate}, {"halo", d.halo},  {"neighbor", d.neighbor},
      {"contact", d.contact},     {"wall", d.wall},  {"strain", d.strain},
      {"loads", d.loads},         {"solve", d.solve}};
  std::printf(
      "BENCH {\"lattice\": \"%s\", \"mode\": \"%s\", \"ranks\": %d, \"particles\": %lld, "
      "\"steps\": %d, \"contacts_per_particle\": %.4f, \"step_us\": %.6g, "
      "\"contact_step_ns\": %.6g, \"bytes_per_particle\": %.1f, "
      "\"rss_growth_bytes_per_particle\": %.1f, \"rebuilds\": %lld, \"phase_us\": {",
      c.lattice_name, c.deformable ? "deformable" : "rigid", ranks,
      static_cast<long long>(sim.global_particle_count()), c.steps, contacts_per_particle, step_us,
      step_us * 1e3 / contacts_per_particle, bytes, rss_growth, rebuilds);
  for (std::size_t k = 0; k < std::size(phases); ++k)
    std::printf("%s\"%s\": %.6g", k ? ", " : "", phases[k].first, phases[k].second / ps * 1e6);
  std::printf("}}\n");
}

ddem::PhaseTimes minus(const ddem::PhaseTimes& a, const ddem::PhaseTimes& b) {
  return {a.integrate - b.integrate, a.halo - b.halo,  a.neighbor - b.neighbor,
          a.contact - b.contact,     a.wall - b.wall,  a.strain - b.strain,
          a.loads - b.loads,         a.solve - b.solve};
}

Figures measure(const BenchCase& c, int rank, int ranks) {
  const long rss0 = rss_kib();
  ddem::Simulation sim(MPI_COMM_WORLD, bench_scenario(c.edge, c.deformable, c.lattice, c.specimen));
  // As a run between its output steps: the pairs' diagnostic sums are not formed (`ddem run`
  // forms them on the steps that write series or macro rows).
  sim.tally_on_request();
  // Warm-up long enough for the loading wave from the top to cross the specimen, so that every
  // contact carries force, velocity and (DDEM) strain when the timing starts.
  for (int s = 0; s < c.warmup; ++s) sim.step();
  const ddem::PhaseTimes before = sim.times();
  const std::int64_t rebuilds_before = sim.rebuild_count();
  MPI_Barrier(MPI_COMM_WORLD);
  const double t0 = MPI_Wtime();
  for (int s = 0; s < c.steps; ++s) sim.step();
  MPI_Barrier(MPI_COMM_WORLD);
  const double wall = MPI_Wtime() - t0;
  const ddem::PhaseTimes d = minus(sim.times(), before);
  const long long rebuilds = static_cast<long long>(sim.rebuild_count() - rebuilds_before);
  const double ps = static_cast<double>(c.steps) * sim.global_particle_count();
  // Per particle-step of the job: wall time x ranks / (particles x steps) is the core time.
  const Figures f{wall / ps * 1e6, d.contact / ps * 1e6, d.strain / ps * 1e6, d.neighbor / ps * 1e6,
                  rebuilds};
  double contacts = static_cast<double>(sim.contacts().size());
  MPI_Allreduce(MPI_IN_PLACE, &contacts, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0) {
    const double n = static_cast<double>(sim.particles().size());
    // Contacts are stored by both ranks of a cut pair: per particle of the job, the global
    // count over the particles (owned + ghosts) is what the arrays hold.
    const double contacts_per_particle = sim.contacts().size() / n;
    // The stores' arrays, the list-staleness positions and the pass's per-contact scratch
    // (the tally and the converged scheme's scratch are not there between output steps of a
    // lagged run).
    const double bytes =
        ddem::ParticleStore::bytes_per_particle() + ddem::VerletTracker::bytes_per_particle() +
        contacts_per_particle *
            (ddem::ContactStore::bytes_per_contact() + ddem::ContactPass::bytes_per_contact());
    const double rss_growth = (rss_kib() - rss0) * 1024.0 / n;
    std::printf(
        "%-10s %s particles %lld  contacts/particle %.2f  step %.4f us  contact+sums %.4f us  "
        "strain %.4f us  neighbor %.4f us  (per particle-step; list rebuilds %lld)  memory %.0f "
        "B/particle (arrays), RSS growth %.0f B/particle\n",
        c.deformable ? "deformable" : "rigid", c.lattice_name,
        static_cast<long long>(sim.global_particle_count()), contacts_per_particle, f.step_us,
        f.contact_us, f.strain_us, f.neighbor_us, rebuilds, bytes, rss_growth);
    print_json(c, sim, d, f.step_us, ps, contacts / sim.global_particle_count(), bytes, rss_growth,
               ranks, rebuilds);
    std::fflush(stdout);
  }
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  int edge = 47, steps = 200, warmup = -1;
  std::string mode = "both", lattice = "sc", specimen;
  bool ok = true;
  for (int k = 1; k < argc && ok; ++k) {
    if (!std::strcmp(argv[k], "--n") && k + 1 < argc)
      edge = std::atoi(argv[++k]);
    else if (!std::strcmp(argv[k], "--steps") && k + 1 < argc)
      steps = std::atoi(argv[++k]);
    else if (!std::strcmp(argv[k], "--mode") && k + 1 < argc)
      mode = argv[++k];
    else if (!std::strcmp(argv[k], "--warmup") && k + 1 < argc)
      warmup = std::atoi(argv[++k]);
    else if (!std::strcmp(argv[k], "--lattice") && k + 1 < argc)
      lattice = argv[++k];
    else if (!std::strcmp(argv[k], "--specimen") && k + 1 < argc)
      specimen = argv[++k];
    else
      ok = false;
  }
  ok = ok && edge >= 2 && steps >= 1 &&
       (mode == "both" || mode == "rigid" || mode == "deformable") &&
       (lattice == "sc" || lattice == "fcc");
  if (!ok) {
    if (rank == 0)
      std::fprintf(stderr,
                   "usage: ddem_bench [--n EDGE >= 2] [--steps S >= 1] "
                   "[--mode both|rigid|deformable] [--warmup W] "
                   "[--lattice sc|fcc | --specimen FILE.{h5,csv}]\n");
    MPI_Finalize();
    return 2;
  }
  // ~ two wave transits of the lattice height; a file's specimen is not known before it is read.
  if (warmup < 0) warmup = specimen.empty() ? 15 * edge : 300;
  const auto type =
      lattice == "fcc" ? ddem::LatticeType::face_centred_cubic : ddem::LatticeType::simple_cubic;
  BenchCase c{edge,    steps, warmup, false, type, specimen.empty() ? lattice.c_str() : "packing",
              specimen};
  int code = 0;
  try {  // a missing or bad particle file: the same InputError on every rank
    if (mode != "both") {
      c.deformable = mode == "deformable";
      measure(c, rank, ranks);
    } else {
      const Figures rigid = measure(c, rank, ranks);
      c.deformable = true;
      const Figures deform = measure(c, rank, ranks);
      if (rank == 0) {
        std::printf("DDEM overhead over rigid particles (whole step, same run): %+.1f%%\n",
                    100.0 * (deform.step_us / rigid.step_us - 1.0));
        // A list rebuild costs some 20 steps: the ratio is of the steps only if both had as many.
        if (rigid.rebuilds != deform.rebuilds)
          std::printf(
              "  note: %lld list rebuild(s) in the rigid steps, %lld in the deformable ones; the "
              "overhead of the steps alone: %+.1f%% (step minus neighbor phase)\n",
              rigid.rebuilds, deform.rebuilds,
              100.0 * ((deform.step_us - deform.neighbor_us) / (rigid.step_us - rigid.neighbor_us) -
                       1.0));
      }
    }
  } catch (const ddem::InputError& e) {
    if (rank == 0) std::fprintf(stderr, "ddem_bench: error: %s\n", e.what());
    code = 2;
  }
  MPI_Finalize();
  return code;
}
