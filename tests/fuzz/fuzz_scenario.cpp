// libFuzzer target for the scenario reader. InputError is the expected answer to bad input;
// anything else escaping (another exception type, a crash, a sanitizer report, a hang) is a
// finding. Leading "#set path=value" lines also go in as --set overrides, so the override code
// is fuzzed too (they are YAML comments, so the document itself is unchanged).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/neighbor/neighbor.hpp"
#include "ddem/solver/start_checks.hpp"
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

/// The overlap and time-step checks of the run start, with the functions a run calls
/// (solver/start_checks.hpp), on one process: the candidate pairs as Simulation::rebuild finds
/// them at t = 0, each particle's element count its pairs plus one per wall.
void check_start(const ddem::Scenario& s, const ddem::SpecimenParticles& specimen) {
  if (specimen.size() == 0) return;
  ddem::ParticleStore p;
  double rho_min = specimen.radius[0];
  for (std::size_t k = 0; k < specimen.size(); ++k) {
    p.push_back(static_cast<std::int64_t>(k), specimen.x[k], specimen.radius[k],
                s.material.density);
    rho_min = std::min(rho_min, specimen.radius[k]);
  }
  p.n_owned = p.size();
  const double margin = s.material.deformable ? s.neighbor.strain_margin : 0.0;
  bool overflow = false;
  const std::vector<ddem::CandidatePair> pairs = ddem::find_candidate_pairs(
      p, margin, s.neighbor.skin * rho_min,
      static_cast<std::size_t>(s.neighbor.max_pairs_per_particle) * p.size(), &overflow);
  if (overflow) return;  // refused by the run (neighbor.max_pairs_per_particle)
  std::vector<std::uint32_t> a, b;
  std::vector<int> count(p.size(), static_cast<int>(s.walls.size()));
  for (const ddem::CandidatePair& c : pairs) {
    a.push_back(c.a), b.push_back(c.b);
    ++count[c.a], ++count[c.b];
  }
  ddem::check_initial_overlap(s, ddem::worst_initial_overlap(p, a, b));
  ddem::run_time_step(s, ddem::critical_step_bound(p, a, b, count, s).critical());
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
    // allocator), and their sets, probe, overlaps and time step checked as a run does.
    ddem::check_particle_limit(s.specimen);
    if (s.specimen.lattice) {
      const auto& c = s.specimen.lattice->counts;
      if (static_cast<long long>(c[0]) * c[1] * c[2] <= 4096) {
        const ddem::SpecimenParticles specimen = ddem::generate_lattice(*s.specimen.lattice);
        check_sets(s, specimen);
        check_start(s, specimen);
      }
    }
  } catch (const ddem::InputError&) {
  }
  return 0;
}
