#pragma once
// The particles of a specimen before decomposition: centres and radii, ids = list positions.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ddem/core/vec3.hpp"

namespace ddem {

struct SpecimenParticles {
  std::vector<Vec3> x;         ///< centres, m
  std::vector<double> radius;  ///< m
  std::size_t size() const { return x.size(); }
};

/// One rank's share of a specimen: particles with their global ids, ascending.
struct SpecimenSlice {
  std::vector<std::int64_t> id;
  std::vector<Vec3> x;         ///< centres, m
  std::vector<double> radius;  ///< m
  std::int64_t n_global = 0;   ///< particles in the whole specimen
  std::size_t size() const { return x.size(); }
};

}  // namespace ddem
