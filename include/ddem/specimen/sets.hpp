#pragma once
// Particle sets from geometric predicates, evaluated once on the specimen at t = 0.
#include <mpi.h>

#include <cstdint>
#include <vector>

#include "ddem/core/particles.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/specimen/specimen.hpp"

namespace ddem {

/// Global ids (ascending) of the specimen particles the set selects. Layer and plane predicates
/// use `tolerance`, or half the smallest radius when it is negative. Throws InputError naming
/// the set when it selects no particle.
std::vector<std::int64_t> select_particles(const SetSpec& set, const SpecimenParticles& s,
                                           const KeyLocations& where);

/// The set named `name` among `sets` (InputError if absent).
const SetSpec& find_set(const std::vector<SetSpec>& sets, const std::string& name,
                        const KeyLocations& where);

/// A set with its global quantities resolved (layer extreme, tolerance, member count), so that
/// membership is a pure function of a particle's id and position at t = 0: each rank evaluates
/// it on the particles it owns, now or after any migration, and no rank stores the member list.
struct ResolvedSet {
  SetSpec spec;
  double tolerance = 0;    ///< layer, plane: m
  double extreme = 0;      ///< layer: the extreme coordinate along the axis, m
  std::int64_t count = 0;  ///< members over all ranks
  /// True when the particle with this id and position at t = 0 belongs to the set.
  bool contains(std::int64_t id, const Vec3& x0) const;
};

/// Collective: resolves `set` over the owned particles of every rank (their x0 and radii; the
/// specimen has n_global particles and the smallest radius rho_min). Same rules and messages as
/// select_particles: InputError naming the set when it selects no particle or an id is out of
/// range.
ResolvedSet resolve_set(MPI_Comm comm, const SetSpec& set, const ParticleStore& p,
                        std::int64_t n_global, double rho_min, const KeyLocations& where);

/// Local indices of the owned particles in the set, ascending.
std::vector<std::uint32_t> owned_members(const ResolvedSet& set, const ParticleStore& p);

}  // namespace ddem
