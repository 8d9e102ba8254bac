#pragma once
// The state a pair keeps between steps (core data: stored by ContactStore, read by the laws).
#include <cstdint>

namespace ddem {

/// Interaction state kept per contact between steps.
enum class BondState : std::uint8_t {
  none = 0,    ///< never bonded: frictional contact while the deformed overlap is positive
  intact = 1,  ///< bonded: carries tension, no friction limit
  broken = 2,  ///< was bonded, broke: behaves as `none` from then on
};

}  // namespace ddem
