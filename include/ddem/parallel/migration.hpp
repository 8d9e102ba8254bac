#pragma once
// Migration (infrastructure, no physics): moves owned particles to new owner ranks with every
// field of the table (particles.hpp) and the pair and wall histories that travel with them, as
// Cabana::migrate does for an AoSoA.
//   Pre:  `p` holds owned particles only (no ghosts) in ascending gid order; `destination`
//         has one rank per owned particle (local index).
//   Post: `p` holds the particles this rank owns under `new_owner`, every field bit for bit as
//         its previous owner had it, in ascending gid order, no ghosts; the returned histories
//         are those that arrived (their order: by source rank, then as the sender listed them).
#include <mpi.h>

#include <cstddef>
#include <functional>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/core/particles.hpp"

namespace ddem {

/// Histories that belong to particles rather than to a rank.
struct TravellingHistories {
  std::vector<ContactRecord> contacts;
  std::vector<WallSpringRecord> wall_springs;
};

/// Called once for each owned particle that leaves, in ascending local index: appends the
/// histories that go with it (and may drop them from the caller's own tables).
using CollectHistories = std::function<void(std::size_t local, TravellingHistories& out)>;

/// Collective over comm. Returns the histories that arrived with the incoming particles.
TravellingHistories migrate_particles(MPI_Comm comm, ParticleStore& p,
                                      const std::vector<int>& destination,
                                      const CollectHistories& collect = {});

}  // namespace ddem
