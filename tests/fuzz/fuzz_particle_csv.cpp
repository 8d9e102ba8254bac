// libFuzzer target for the particle CSV reader. InputError is the expected answer to bad input;
// anything else escaping (another exception type, a crash, a sanitizer report, a hang) is a
// finding.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "ddem/io/scenario.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/specimen/specimen_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const ddem::SpecimenParticles s = ddem::parse_particle_csv(text, "fuzz.csv");
    // The reader's contract: at least one particle, finite centres, positive finite radii.
    if (s.size() == 0 || s.radius.size() != s.x.size()) __builtin_trap();
    for (std::size_t i = 0; i < s.size(); ++i) {
      const bool finite = std::isfinite(s.x[i].x) && std::isfinite(s.x[i].y) &&
                          std::isfinite(s.x[i].z) && std::isfinite(s.radius[i]);
      if (!finite || !(s.radius[i] > 0)) __builtin_trap();
    }
    // What a run then checks of a particle file (radii, far-away particles): InputError only.
    ddem::check_particle_extent(s, "fuzz.csv");
  } catch (const ddem::InputError&) {
  }
  return 0;
}
