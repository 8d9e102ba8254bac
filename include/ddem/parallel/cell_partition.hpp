#pragma once
// Partitioning without a particle-level graph (infrastructure, no physics), in two stages that
// both end in migrate_particles:
//   1. geometric: the particles are binned into the cells of a grid over the bounding box of
//      all particles; cells in Morton order are cut into P contiguous runs of about equal
//      particle count (a space-filling curve), so every rank gets compact whole cells;
//   2. graph: the cells become the vertices of a coarse graph (vertex weight: particles plus the
//      candidate pairs they head, edge weight: candidate pairs between the two cells), which
//      rank 0 partitions with METIS k-way; every particle goes to its cell's part.
// The coarse graph has about N / particles_per_cell vertices: the only structure larger than
// N / P that any rank holds, and it is small.
#include <mpi.h>

#include <cstdint>
#include <vector>

#include "ddem/core/candidate_pair.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/core/vec3.hpp"
#include "ddem/parallel/halo.hpp"
#include "ddem/parallel/partition.hpp"

namespace ddem {

/// A grid over the bounding box of every rank's owned particles, the same on every rank.
struct CellGrid {
  Vec3 lo;          ///< lower corner, m
  double cell = 1;  ///< cell edge, m
  std::int64_t dims[3] = {1, 1, 1};
  std::int64_t n_cells() const { return dims[0] * dims[1] * dims[2]; }
  /// Linear index of the cell holding x (clamped into the grid).
  std::int64_t cell_of(const Vec3& x) const;
  /// Morton (z-order) key of the cell holding x.
  std::uint64_t morton_of(const Vec3& x) const;
};

/// Collective: the grid for `n_global` particles over all ranks' owned positions, with cells of
/// about `particles_per_cell` particles, but at least 64 cells per part where there are that
/// many particles (so that small specimens still spread over every part). `parts` < 1: one part
/// per rank of comm. The grid depends only on the positions, n_global and parts, not on how the
/// particles are spread over the ranks.
CellGrid make_cell_grid(MPI_Comm comm, const ParticleStore& p, std::int64_t n_global, int parts = 0,
                        std::int64_t particles_per_cell = 256);

/// Collective, stage 1: the destination rank of every owned particle (per local index) for
/// contiguous Morton runs of cells with about equal particle counts.
std::vector<int> curve_destinations(MPI_Comm comm, const ParticleStore& p, const CellGrid& grid);

/// Collective, stage 2: the destination rank of every owned particle (per local index) from a
/// METIS k-way partition into `parts` parts of the cell graph. `pairs` are this rank's
/// candidate pairs (local indices; ghosts allowed, each pair counted where its `a` end is
/// owned). With `halo` (the one that built p's ghosts) the parts are then refined at the
/// particle level (smooth_parts; `smooth` false: not, for a graph of single particles). Fills
/// `report` with the edge cut (pairs between particles of different parts), the owned counts per
/// part and the imbalance (max over mean work: particles plus the pairs with an end in the part).
/// Deterministic: the graph is assembled on rank 0 in cell order, whatever rank contributed what,
/// and the refinement depends on gids, pairs and global counts only.
std::vector<int> cell_graph_destinations(MPI_Comm comm, ParticleStore& p,
                                         const std::vector<CandidatePair>& pairs,
                                         const CellGrid& grid, int parts,
                                         PartitionReport* report = nullptr, Halo* halo = nullptr,
                                         bool smooth = true);

/// Diffusion steps of smooth_parts: weights spread about sqrt(32) ~ 6 pairs, a cell of 256.
inline constexpr int kSmoothingIterations = 32;

/// Collective: the boundaries of a partition flattened by diffusion at the particle level. A
/// cell partition's boundaries are staircases of cell faces (a step is a cell, about 6
/// particles deep), and no move of one particle at a time makes a staircase flat: a particle on
/// a step's face has more partners at home than across. Here every particle starts with a
/// weight for its own part; `iterations` times, the weights of each owned particle become the
/// normalised sum of its own and its pair partners' (the 4 largest kept), which spreads them
/// about sqrt(iterations) pairs deep; each particle then joins its heaviest part, so a step
/// becomes a boundary halfway up it. Balance: while a part's work (particles plus the pairs
/// with an end in it; 2 ranks evaluate a pair they split) is above 1.03 times the mean, that
/// part's weights are scaled down and the choice made again (at most 40 rounds); the best
/// balanced labelling is kept if it is no worse balanced than `part` was, else `part` stays
/// as it is. Integer weights: the result depends on the pairs and gids only, not on
/// how the particles are spread over the ranks or on the order of the sums.
/// Pre: `part` holds the part of every local particle (ghosts: their owners'), `pairs` this
/// rank's candidate pairs (every owned particle's partners, ghosts included). Post: the same
/// for the new parts.
void smooth_parts(MPI_Comm comm, ParticleStore& p, const std::vector<CandidatePair>& pairs,
                  int parts, Halo& halo, std::vector<double>& part,
                  int iterations = kSmoothingIterations);

/// A partition into `parts` parts planned on any number of ranks (ddem partition): per part the
/// owned particles and the ghosts it needs (particles of other parts with a candidate pair to
/// one of its own; the halo may send a few more), the pairs cut, the balance and the bytes the
/// ghost refreshes of one step would move.
struct PartitionPlan {
  int parts = 1;
  std::vector<std::int64_t> owned, ghosts;  ///< per part
  std::int64_t edge_cut = 0;                ///< candidate pairs between parts
  double imbalance = 1;  ///< max over mean work (particles + pairs with an end in the part)
  double halo_bytes_per_step = 0;  ///< all parts: ghosts x bytes_per_ghost
};

/// Collective: the partition the solver would make on `parts` ranks (the same cell graph, so the
/// same METIS result), computed on the ranks of comm. Pre: p holds this rank's owned particles
/// (any distribution, no ghosts); on return it holds them spread along the cell curve. `margin`
/// and `skin` are the candidate-pair search's, `range` the ghost range; `bytes_per_ghost` what
/// one step's refreshes send per ghost; `particles_per_cell` that of make_cell_grid (1: about a
/// particle per cell, a particle-level graph for comparison, partitioned by METIS alone).
PartitionPlan plan_partition(MPI_Comm comm, ParticleStore& p, std::int64_t n_global, int parts,
                             double margin, double skin, double range, double bytes_per_ghost,
                             std::int64_t particles_per_cell = 256);

}  // namespace ddem
