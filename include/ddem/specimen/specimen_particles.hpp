#pragma once
// The particles of a specimen before decomposition: centres and radii, ids = list positions.
#include <cstddef>
#include <vector>

#include "ddem/core/vec3.hpp"

namespace ddem {

struct SpecimenParticles {
  std::vector<Vec3> x;         ///< centres, m
  std::vector<double> radius;  ///< m
  std::size_t size() const { return x.size(); }
};

}  // namespace ddem
