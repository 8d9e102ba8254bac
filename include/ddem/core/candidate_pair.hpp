#pragma once
// A pair of local particle indices, the unit the neighbor search produces and the contact
// store, the partitioner and the halo consume.
#include <cstdint>

namespace ddem {

/// A candidate pair in canonical orientation: `a` has the lower global id. Local indices.
struct CandidatePair {
  std::uint32_t a = 0, b = 0;
  friend bool operator==(const CandidatePair&, const CandidatePair&) = default;
};

}  // namespace ddem
