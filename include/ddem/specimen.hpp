#pragma once
// Specimen construction (infrastructure): lattice generators and the CSV particle file reader.
// Every rank builds the same full list; global ids are the list positions.
#include <string>
#include <vector>

#include "ddem/scenario.hpp"
#include "ddem/vec3.hpp"

namespace ddem {

struct SpecimenParticles {
  std::vector<Vec3> x;         ///< centres, m
  std::vector<double> radius;  ///< m
  std::size_t size() const { return x.size(); }
};

/// Simple cubic: counts[k] particles along axis k at `spacing`. Body-centred cubic: counts[k]
/// corner points along k with cell size `spacing` (default 4 rho / sqrt 3, touching along the
/// body diagonal) plus the cell centres. Face-centred cubic: counts[k] corner points, cell size
/// default 2 sqrt 2 rho, plus face centres inside the box. Placement "centred_xy": x-y centre
/// at 0, lowest layer at z = 0; "origin": lowest corner at `origin`.
SpecimenParticles generate_lattice(const LatticeSpec& spec);

/// Reads `x,y,z,radius[,id]` rows (m). A first line that does not parse as numbers is a header;
/// blank lines and lines starting with '#' are skipped. If ids are given they must be a
/// permutation of 0..N-1 and the particles are returned in id order. Throws InputError with
/// file and line for malformed rows, non-positive radii, or bad ids.
SpecimenParticles read_particle_csv(const std::string& path);

/// The specimen a scenario describes.
SpecimenParticles build_specimen(const SpecimenSpec& spec);

}  // namespace ddem
