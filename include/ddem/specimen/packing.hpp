#pragma once
// Dense random polydisperse sphere packings in a cylinder or a box (specimen.packing).
//
// Algorithm (deterministic: the same spec gives bitwise the same packing on a machine, on every
// run and on any number of MPI ranks; generate_packing_slice runs it on all ranks of a
// communicator, each holding O(N / P) particles plus ghosts, see "In parallel" below):
//
//  1. Radii. A splitmix64 stream with state `seed` draws radii from the distribution (uniform in
//     [min, max]; normal or lognormal with the given mean and standard deviation, redrawn until
//     inside [min, max]). With `count` > 0 exactly `count` radii are drawn; otherwise radii are
//     drawn until the solid volume sum(4/3 pi rho^3) reaches (1 - porosity) V. The porosity of the
//     result is therefore fixed before any particle moves; the rest of the algorithm only
//     arranges the spheres so that they overlap as little as possible.
//  2. Dilute start. All radii are scaled by s0 = min(1, (0.2 / phi)^(1/3)), phi the final solid
//     fraction, and the centres are drawn uniformly inside the domain (inset by the scaled
//     radius) from the same stream, so the start is a random gas at solid fraction <= 0.2.
//  3. Growth with frictionless relaxation. Overlapping pairs and sphere-wall overlaps repel with a
//     linear spring (potential 1/2 k delta^2 per contact, delta the overlap at the current scale,
//     wall springs 4 times stiffer), and the potential is minimised with FIRE (Bitzek et al.,
//     PRL 97, 170201, 2006; unit masses, semi-implicit Euler) over a Verlet pair list (skin 0.3
//     mean radius) built from a cell grid. After every relaxed stage the scale grows by a factor
//     1 + g (g adapts between 1e-4 and 2e-2: x1.5 after a stage of fewer than 100 iterations,
//     x0.5 after one of more than 1500) until s = 1. A stage is relaxed when the largest overlap
//     is below 1e-4 of the smaller radius, or the largest net force is below 5% of the mean
//     contact force or 1e-6 mean radius (a jammed equilibrium), or after 3000 iterations.
//     Once a stage ends with a mean overlap above 0.2% of the mean radius the packing is jammed
//     and every further stage grows by 2e-2: past jamming only the energy minimum at s = 1
//     matters (small steps spent 3000-iteration stages that never met the stage tolerances).
//  4. Final relaxation at s = 1 until the largest net force is below 1% of the mean contact
//     force or 1e-5 mean radius (or until `max_iterations`; 4/5 of them at most go to step 3).
//  5. Radius exchanges (swap moves): a pair closer than 1.2 mean radii beyond touching whose
//     radii differ by less than 1.2 mean radii is a candidate if exchanging the two radii lowers
//     the two spheres' overlap energy by more than 0.1%; its gain is that decrease. In sweeps,
//     every candidate whose gain (ties: the lower gids) is the best of all candidates touching
//     its two spheres or their neighbours is exchanged, each sphere at most once per round; the
//     sweeps repeat with the gains of the changed neighbourhoods updated (at most 64), then a
//     full relaxation as in step 4. Up to 40 rounds, until a round makes no exchange. Two
//     exchanges of one sweep share no sphere nor neighbour, so each gains exactly what it was
//     chosen for, and the choice depends on the gains and gids only (a serial sweep in list
//     order would depend on the decomposition). The radii stay a permutation of the drawn ones
//     (same distribution, same porosity); squeezed small spheres move to larger holes, which
//     lowers the largest overlaps.
//  6. Gap closing (jammed packings only, unless specimen.packing.gap_closing is false): the
//     pair potential gets a short-range attraction,
//     force 3 g for a gap g up to 5% of the pair's mean radius rho_ij, then falling linearly to
//     zero at g = 0.3 rho_ij, and the packing is relaxed as in step 4 (budget max_iterations/5).
//     Near neighbours are pulled to within a few percent of touching, as the gap-minimising
//     objective of Labra & Onate (Commun Numer Meth Engng 25, 837, 2009; the paper's Ref. 46)
//     does; the porosity is unchanged, the overlaps grow somewhat. Meanwhile overlaps beyond
//     0.35 of the smaller radius meet a 20 times stiffer spring and the walls are 40 times the
//     pair spring (not 4), so that step 7 adds little and the largest overlaps stay below the
//     solver's specimen.max_overlap 0.5. Specimen 1 at Table 2's porosity 0.246: n_c 9.97 at
//     gap tolerance 5% (9.05 without this step), mean overlap 9.0%, max 0.38.
//  7. Every sphere still protruding through a wall is moved inside along the wall normal
//     (containment holds exactly in floating point), and the particles are numbered along a
//     cell grid of edge 2 mean radii over their bounding box (z, then y, then x; ties: draw
//     order) for memory locality, by a distributed sort, and handed out in id blocks.
//
// In parallel (src/specimen/packing_relaxer.hpp has the details): every rank runs the whole
// random stream of steps 1-2 (O(N) time, O(N / P) memory) and keeps the particles of its id
// block; at every pair-list rebuild the particles migrate along a space-filling curve of cells
// (once one has moved a cutoff since the last migration) and a ghost layer is built; a particle
// sums its pair forces in increasing partner gid, every pair is computed from its lower-gid end
// and every sum over particles (FIRE's power and norms, the mean overlap) is an ExactSum. So
// the bits do not depend on the rank count; the serial packings of earlier versions (plain
// sums in pair-list order, radius exchanges in list order) are statistically alike but differ
// in their bits.
//
// The porosity is the knob: the lower it is, the further the packing is compressed past the
// jamming point of frictionless spheres (porosity about 0.36 in the 50 mm cylinder with walls for
// the paper's specimen-1 radii), so the higher the coordination and the larger the remaining
// overlaps, which PackingResult and specimen_statistics report. Bonding with reference distance
// = initial distance makes such a packing stress free. Figures for specimens 1 and 2:
// docs/scenario.md, "specimen.packing", and docs/validation.md, "Table 2".
#include <mpi.h>

#include <cstdint>
#include <functional>

#include "ddem/io/scenario.hpp"
#include "ddem/specimen/specimen_particles.hpp"

namespace ddem {

/// Progress of generate_packing, passed to the callback.
struct PackingProgress {
  std::int64_t iteration = 0;  ///< relaxation iterations so far
  std::int64_t particles = 0;  ///< number of particles
  double scale = 0;            ///< current radius scale s in (0, 1]
  double max_overlap = 0;      ///< largest pair overlap / smaller radius at the current scale
  double seconds = 0;          ///< wall time since the start, s
  bool done = false;           ///< true for the last call
};
using PackingProgressCallback = std::function<void(const PackingProgress&)>;

/// What generate_packing reports besides the particles (the same on every rank).
struct PackingOutcome {
  std::int64_t iterations = 0;  ///< relaxation iterations used
  double seconds = 0;           ///< wall time, s
  /// The final force residual reached the tolerance (false: stopped at max_iterations).
  bool converged = false;
  double max_overlap = 0;      ///< largest pair overlap / smaller radius of the pair
  double mean_overlap = 0;     ///< mean over overlapping pairs of overlap / smaller radius
  std::int64_t exchanges = 0;  ///< radius exchanges made in step 5
  bool jammed = false;         ///< the growth passed the jamming point (step 3)
  bool gap_closing = false;    ///< step 6 ran (jammed packings)
};

/// The whole packing, ids = list positions.
struct PackingResult : PackingOutcome {
  SpecimenParticles particles;
};

/// One rank's share of a packing: the ids of its block [N r / P, N (r + 1) / P), ascending.
struct PackingSliceResult : PackingOutcome {
  SpecimenSlice particles;
  /// The most particles this rank held at once (its id block, owned plus ghosts during the
  /// relaxation, its run of the final sort): O(N / P), never N on more than one rank.
  std::int64_t peak_local_particles = 0;
};

/// Volume of the domain, m^3.
double domain_volume(const DomainSpec& domain);

/// Throws InputError (naming the specimen.packing key) if the spec is unusable: non-positive or
/// inverted sizes, a distribution whose parameters are out of range, a largest sphere that does
/// not fit into the domain, a porosity outside (0, 1) or more than 20 million particles.
void validate_packing(const PackingSpec& spec);

/// The radii of step 1, in draw order (m).
std::vector<double> draw_packing_radii(const PackingSpec& spec);

/// Collective over comm: generates the packing on all its ranks, each holding O(N / P)
/// particles (plus ghosts), and returns this rank's block. The same packing, bit for bit, on
/// any number of ranks. `progress`, if set, is called on every rank about every
/// `progress_interval` seconds of wall time and once at the end (done = true); the library
/// prints nothing itself.
PackingSliceResult generate_packing_slice(MPI_Comm comm, const PackingSpec& spec,
                                          const PackingProgressCallback& progress = {},
                                          double progress_interval = 2.0);

/// The whole packing on this process alone (generate_packing_slice on MPI_COMM_SELF).
PackingResult generate_packing(const PackingSpec& spec,
                               const PackingProgressCallback& progress = {},
                               double progress_interval = 2.0);

}  // namespace ddem
