#pragma once
// Run-start checks on the specimen as placed, before any output is written: the worst initial
// overlap (specimen.max_overlap) and the time step against the critical one (time.dt). Kernels
// over the particles and their candidate pairs, with no communication: Simulation reduces their
// local answers over the ranks, and the scenario fuzzer (tests/fuzz) calls the same functions on
// one process, so that what the fuzzer reaches is what a run does.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ddem/core/particles.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/laws/contact_laws.hpp"
#include "ddem/laws/timestep.hpp"

namespace ddem {

/// Stiffness, damping and friction of the pair of particles with masses m_i and m_j, kg
/// (damping: xi times the critical damping of the pair, Eq. 19).
inline law::ContactParams pair_contact_params(const MaterialSpec& m, double m_i, double m_j) {
  const double kt = m.kn * m.kt_over_kn;
  const double root = law::damping_mass_root(m_i, m_j);
  return {m.kn, kt, law::damping_coefficient(m.xi_n, m.kn, root),
          law::damping_coefficient(m.xi_t, kt, root), m.friction};
}

/// The largest initial overlap of a pair, relative to the smaller radius, and its particles.
struct WorstOverlap {
  double value = -1.0;  ///< (rho_a + rho_b - |x_b - x_a|) / min(rho_a, rho_b); -1: no pair
  std::int64_t gid_a = -1, gid_b = -1;
};

/// Over the pairs (a[k], b[k]) whose a end is owned (each pair judged once over all ranks).
WorstOverlap worst_initial_overlap(const ParticleStore& p, const std::vector<std::uint32_t>& a,
                                   const std::vector<std::uint32_t>& b);

/// Throws InputError naming specimen.max_overlap (with its line) when the worst overlap of the
/// whole specimen exceeds it.
void check_initial_overlap(const Scenario& sc, const WorstOverlap& worst);

/// This rank's part of the critical-step bound (laws/timestep.hpp): the pairs (a[k], b[k]),
/// each with the element counts of its particles (count[i] >= 1 for owned and ghost entries),
/// and every wall against each owned particle. The caller merges the ranks' bounds.
CriticalStepBound critical_step_bound(const ParticleStore& p, const std::vector<std::uint32_t>& a,
                                      const std::vector<std::uint32_t>& b,
                                      const std::vector<int>& count, const Scenario& sc);

/// The time step of the run from the critical one (s) and time.dt, time.safety, time.force_dt;
/// throws InputError naming time.dt when it cannot be chosen or exceeds the critical step.
double run_time_step(const Scenario& sc, double dt_critical);

}  // namespace ddem
