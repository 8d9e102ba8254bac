#pragma once
// The bonded-lattice test scenario shared by the migration, rank-invariance and broken-bond
// tests: a jittered, polydisperse, deformable simple-cubic lattice (radius 1 mm), bonded and
// frictional, its bottom layer fixed and its top layer pushed down and sideways by a skewed load
// (3 kN, ramped over 20 us) until bonds break in tension and in shear; 30 us of simulated time.
// Options name what the tests vary; everything else (partition, output, checkpoint keys) the
// tests add as overrides to ddem::parse_scenario_text.
#include <array>
#include <string>

#include "test_paths.hpp"

namespace ddem::test {

/// Bond strengths of the lattice, N (Eq. 20-21).
constexpr double kLatticeNormalStrength = 2.0e3, kLatticeShearStrength = 1.5e3;
/// Simulated time of the lattice scenario, s.
constexpr double kLatticeEnd = 3.0e-5;

/// A second load besides the one on the top layer, on a set of its own.
enum class LatticePull {
  none,
  corner,  ///< set `corner` (centres with x, y, z >= 0) pulled along x, 500 N
  side,    ///< set `side` (centres with x >= 4 mm) pulled along (1, 0.2, 0), 800 N
};

struct BondedLattice {
  std::array<int, 3> counts{5, 4, 7};  ///< particles along x, y, z
  LatticePull pull = LatticePull::none;
  bool floor = false;  ///< a frictional floor wall one radius below the bottom layer
};

/// The YAML text of the lattice scenario with options `o`.
inline std::string bonded_lattice_yaml(const BondedLattice& o = {}) {
  std::string y =
      "specimen:\n  lattice: {type: simple_cubic, counts: [" + std::to_string(o.counts[0]) + ", " +
      std::to_string(o.counts[1]) + ", " + std::to_string(o.counts[2]) +
      "], radius: 1.0e-3,\n"
      "            jitter: 0.02, radius_variation: 0.05, seed: 7}\n"
      "material: {density: 7800, kn: 1.0e8, kt_over_kn: 0.3, xi_n: 0.5, xi_t: 0.2, "
      "friction: 0.4,\n"
      "           deformable: true, E_p: 2.0e11, nu_p: 0.3,\n"
      "           bond: {normal_strength: " +
      exact(kLatticeNormalStrength) + ", shear_strength: " + exact(kLatticeShearStrength) +
      ", gap_tolerance: 0.3}}\n"
      "damping: {alpha_t: 0.05, alpha_r: 0.05}\n"
      "sets:\n"
      "  top: {layer: {axis: z, side: max}}\n"
      "  bottom: {layer: {axis: z, side: min}}\n";
  if (o.pull == LatticePull::corner)
    y += "  corner: {box: {min: [0.0, 0.0, 0.0], max: [1.0, 1.0, 1.0]}}\n";
  if (o.pull == LatticePull::side)
    y += "  side: {box: {min: [0.004, -1.0, 0.0], max: [1.0, 1.0, 1.0]}}\n";
  y += "constraints: [{set: bottom, fix: [x, y, z]}]\n"
       "loads:\n"
       "  - {set: top, direction: [0.3, 0.1, -1], curve: [[0, 0], [2.0e-5, 3.0e3]]}\n";
  if (o.pull == LatticePull::corner)
    y += "  - {set: corner, direction: [1, 0, 0], curve: [[0, 0], [2.0e-5, 500]]}\n";
  if (o.pull == LatticePull::side)
    y += "  - {set: side, direction: [1, 0.2, 0], curve: [[0, 0], [2.0e-5, 800]]}\n";
  if (o.floor) {
    y += "walls:\n"
         "  - {name: floor, point: [0, 0, -1.0e-3], normal: [0, 0, 1], kn: 1.0e8, kt: 2.0e7, "
         "friction: 0.3}\n";
  }
  y += "time: {end: " + exact(kLatticeEnd) + "}\n";
  return y;
}

}  // namespace ddem::test
