#pragma once
// Test helpers reading one particle's state from a distributed Simulation (collective).
#include <mpi.h>

#include <cstdint>
#include <vector>

#include "ddem/solver/simulation.hpp"

namespace ddem::test {

/// Velocity of the particle with global id `gid`, on every rank.
inline Vec3 velocity_of(const Simulation& sim, std::int64_t gid) {
  const ParticleStore& p = sim.particles();
  double v[3] = {0, 0, 0}, g[3];
  for (std::size_t i = 0; i < p.n_owned; ++i)
    if (p.gid[i] == gid) v[0] = p.v[i].x, v[1] = p.v[i].y, v[2] = p.v[i].z;
  MPI_Allreduce(v, g, 3, MPI_DOUBLE, MPI_SUM, sim.comm());
  return {g[0], g[1], g[2]};
}

/// Every particle's position, x y z in global-id order, on every rank.
inline std::vector<double> positions_by_gid(const Simulation& sim) {
  std::vector<double> x(3 * sim.global_particle_count(), 0.0), all(x.size());
  const ParticleStore& p = sim.particles();
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (int k = 0; k < 3; ++k) x[3 * p.gid[i] + k] = p.x[i][k];
  MPI_Allreduce(x.data(), all.data(), static_cast<int>(x.size()), MPI_DOUBLE, MPI_SUM, sim.comm());
  return all;
}

}  // namespace ddem::test
