// libFuzzer target for the scenario reader. InputError is the expected answer to bad input;
// anything else escaping (another exception type, a crash, a sanitizer report, a hang) is a
// finding. Leading "#set path=value" lines also go in as --set overrides, so the override code
// is fuzzed too (they are YAML comments, so the document itself is unchanged).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/specimen/sets.hpp"
#include "ddem/specimen/specimen.hpp"

namespace {

/// The run-start checks that need only the specimen: every set must select a particle of it
/// and name only ids it has (select_particles: the serial twin of the resolve_set a run uses,
/// with the same messages and the key's line), and the probe id must be one of its ids.
void check_sets(const ddem::Scenario& s, const ddem::SpecimenParticles& specimen) {
  for (const ddem::SetSpec& set : s.sets) ddem::select_particles(set, specimen, s.where);
  if (s.monitor.probe_gid && *s.monitor.probe_gid >= static_cast<std::int64_t>(specimen.size()))
    throw ddem::InputError(s.where("monitor.probe.id") + ": key 'monitor.probe.id': out of range");
}

}  // namespace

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
    // The particle limit and particle-file checks of the run start, then small lattices are
    // generated, to reach the generator with validated specs (large ones would only measure the
    // allocator), and their sets resolved as a run does. The overlap and time-step checks need
    // a Simulation (MPI C++ and PETSc, not built with clang here).
    ddem::check_particle_limit(s.specimen);
    if (s.specimen.lattice) {
      const auto& c = s.specimen.lattice->counts;
      if (static_cast<long long>(c[0]) * c[1] * c[2] <= 4096)
        check_sets(s, ddem::generate_lattice(*s.specimen.lattice));
    }
  } catch (const ddem::InputError&) {
  }
  return 0;
}
