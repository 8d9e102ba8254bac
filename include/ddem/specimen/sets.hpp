#pragma once
// Particle sets from geometric predicates, evaluated once on the specimen at t = 0.
#include <cstdint>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/specimen/specimen.hpp"

namespace ddem {

/// Global ids (ascending) of the specimen particles the set selects. Layer and plane predicates
/// use `tolerance`, or half the smallest radius when it is negative. Throws InputError naming
/// the set when it selects no particle.
std::vector<std::int64_t> select_particles(const SetSpec& set, const SpecimenParticles& s,
                                           const std::string& scenario_file);

/// The set named `name` among `sets` (InputError if absent).
const SetSpec& find_set(const std::vector<SetSpec>& sets, const std::string& name,
                        const std::string& scenario_file);

}  // namespace ddem
