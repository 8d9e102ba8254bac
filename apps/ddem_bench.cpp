// Benchmark: time per particle-step of the contact-force pass, the DDEM stress/strain pass and
// the whole step, for rigid and deformable particles on a bonded simple-cubic lattice, and
// memory per particle. Prints figures; asserts nothing about speed.
//   ddem_bench [--n EDGE] [--steps S] [--mode both|rigid|deformable] [--warmup W]
//   (default EDGE 47 -> 103,823 particles, S 200, both, W 15 EDGE)
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "ddem/solver/simulation.hpp"

namespace {

ddem::Scenario lattice_scenario(int edge, bool deformable) {
  ddem::Scenario sc;
  sc.file = "<benchmark>";
  ddem::LatticeSpec lat;
  lat.counts = {edge, edge, edge};
  lat.radius = 1e-3;
  sc.specimen.lattice = lat;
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
  double step_us, contact_us, ddem_us, neighbor_us;
};

Figures measure(int edge, int steps, int warmup, bool deformable, int rank) {
  const long rss0 = rss_kib();
  ddem::Simulation sim(MPI_COMM_WORLD, lattice_scenario(edge, deformable));
  // Warm-up long enough for the loading wave from the top to cross the specimen, so that every
  // contact carries force, velocity and (DDEM) strain when the timing starts.
  for (int s = 0; s < warmup; ++s) sim.step();
  const ddem::PhaseTimes before = sim.times();
  MPI_Barrier(MPI_COMM_WORLD);
  const double t0 = MPI_Wtime();
  for (int s = 0; s < steps; ++s) sim.step();
  MPI_Barrier(MPI_COMM_WORLD);
  const double wall = MPI_Wtime() - t0;
  const ddem::PhaseTimes& t = sim.times();
  const double ps = static_cast<double>(steps) * sim.global_particle_count();
  Figures f{wall / ps * 1e6, (t.contact - before.contact) / ps * 1e6,
            (t.gather - before.gather + t.strain - before.strain) / ps * 1e6,
            (t.neighbor - before.neighbor) / ps * 1e6};
  if (rank == 0) {
    const double n = static_cast<double>(sim.particles().size());
    const double contacts_per_particle = sim.contacts().size() / n;
    const double bytes = ddem::ParticleStore::bytes_per_particle() +
                         contacts_per_particle * ddem::ContactStore::bytes_per_contact() +
                         contacts_per_particle * sizeof(ddem::Vec3);  // per-contact normal
    const long rss1 = rss_kib();
    std::printf(
        "%-10s particles %lld  contacts/particle %.2f  step %.4f us  contact %.4f us  "
        "stress+strain %.4f us  neighbor %.4f us  (per particle-step)  memory %.0f B/particle "
        "(arrays), RSS growth %.0f B/particle\n",
        deformable ? "deformable" : "rigid", static_cast<long long>(sim.global_particle_count()),
        contacts_per_particle, f.step_us, f.contact_us, f.ddem_us, f.neighbor_us, bytes,
        (rss1 - rss0) * 1024.0 / n);
  }
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  int edge = 47, steps = 200, warmup = -1;
  std::string mode = "both";
  for (int k = 1; k < argc; ++k) {
    if (!std::strcmp(argv[k], "--n") && k + 1 < argc)
      edge = std::atoi(argv[++k]);
    else if (!std::strcmp(argv[k], "--steps") && k + 1 < argc)
      steps = std::atoi(argv[++k]);
    else if (!std::strcmp(argv[k], "--mode") && k + 1 < argc)
      mode = argv[++k];
    else if (!std::strcmp(argv[k], "--warmup") && k + 1 < argc)
      warmup = std::atoi(argv[++k]);
    else {
      if (rank == 0)
        std::fprintf(stderr,
                     "usage: ddem_bench [--n EDGE] [--steps S] [--mode both|rigid|deformable] "
                     "[--warmup W]\n");
      MPI_Finalize();
      return 2;
    }
  }
  if (warmup < 0) warmup = 15 * edge;  // ~ two wave transits of the lattice height
  if (mode != "both") {
    measure(edge, steps, warmup, mode == "deformable", rank);
    MPI_Finalize();
    return 0;
  }
  const Figures rigid = measure(edge, steps, warmup, false, rank);
  const Figures deform = measure(edge, steps, warmup, true, rank);
  if (rank == 0)
    std::printf("DDEM overhead over rigid particles (whole step, same run): %+.1f%%\n",
                100.0 * (deform.step_us / rigid.step_us - 1.0));
  MPI_Finalize();
  return 0;
}
