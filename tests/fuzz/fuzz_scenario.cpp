// libFuzzer target for the scenario reader. InputError is the expected answer to bad input;
// anything else escaping (another exception type, a crash, a sanitizer report, a hang) is a
// finding. Leading "#set path=value" lines also go in as --set overrides, so the override code
// is fuzzed too (they are YAML comments, so the document itself is unchanged).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/specimen/specimen.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  for (std::size_t pos = 0; text.compare(pos, 5, "#set ") == 0;) {
    const std::size_t end = text.find('\n', pos);
    overrides.push_back(text.substr(pos + 5, end == std::string::npos ? end : end - pos - 5));
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  try {
    const ddem::Scenario s = ddem::parse_scenario_text(text, "fuzz.yaml", overrides);
    // The particle limit of the run-start checks (MPI-free; the others need a Simulation), then
    // small lattices are generated too, to reach the generator with validated specs; large ones
    // would only measure the allocator.
    ddem::check_particle_limit(s.specimen);
    if (s.specimen.lattice) {
      const auto& c = s.specimen.lattice->counts;
      if (static_cast<long long>(c[0]) * c[1] * c[2] <= 4096)
        ddem::generate_lattice(*s.specimen.lattice);
    }
  } catch (const ddem::InputError&) {
  }
  return 0;
}
