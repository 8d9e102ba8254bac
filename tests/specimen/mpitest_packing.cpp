// Packings under MPI: every rank generates the same packing of a scenario (build_specimen, as the
// solver's setup does), bit for bit, whatever the rank count; and the run bonds exactly the pairs
// specimen_statistics counts as contacts.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "ddem/specimen/packing.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/specimen/specimen_stats.hpp"

namespace {

// FNV-1a over the bytes of the centres and radii.
std::uint64_t fingerprint(const ddem::SpecimenParticles& s) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  mix(s.x.data(), s.size() * sizeof(ddem::Vec3));
  mix(s.radius.data(), s.size() * sizeof(double));
  return h;
}

const char* kScenario = R"(specimen:
  packing:
    cylinder: {diameter: 0.012, height: 0.01}
    radius: {distribution: lognormal, mean: 0.6e-3, cov: 0.25, min: 0.3e-3, max: 1.2e-3}
    porosity: 0.26
    seed: 12345
material: {density: 2500, kn: 1.0e7, bond: {gap_tolerance: 0.05}}
time: {end: 1.0e-6}
)";

TEST(PackingMpi, EveryRankBuildsTheSameSpecimen) {
  const ddem::Scenario sc = ddem::parse_scenario_text(kScenario, "mpi_packing.yaml");
  const ddem::SpecimenParticles s = ddem::build_specimen(sc.specimen);
  ASSERT_GT(s.size(), 300u);
  const std::uint64_t mine = fingerprint(s);
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  std::vector<std::uint64_t> all(static_cast<std::size_t>(size));
  MPI_Allgather(&mine, 1, MPI_UINT64_T, all.data(), 1, MPI_UINT64_T, MPI_COMM_WORLD);
  for (int r = 0; r < size; ++r) EXPECT_EQ(all[r], all[0]) << "rank " << r;
  // The same fingerprint as a direct serial call (no dependence on the communicator at all),
  // through the dense path (porosity 0.26: jammed growth and gap closing).
  const ddem::PackingResult direct = ddem::generate_packing(*sc.specimen.packing);
  EXPECT_TRUE(direct.gap_closing);
  EXPECT_EQ(fingerprint(direct.particles), mine);
}

// The solver bonds (gap <= tol (rho_i + rho_j) / 2 at t = 0) exactly the pairs the statistics
// count as contacts, on any rank count.
TEST(PackingMpi, SolverBondsTheCountedContacts) {
  const ddem::Scenario sc = ddem::parse_scenario_text(kScenario, "mpi_packing.yaml");
  const ddem::SpecimenParticles s = ddem::build_specimen(sc.specimen);
  const auto st = ddem::specimen_statistics(s, sc.specimen.packing->domain, 0.05);
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  EXPECT_EQ(sim.global_particle_count(), st.particles);
  EXPECT_EQ(sim.diagnostics().bonds_intact, st.contacts);
  EXPECT_GT(st.coordination, 5.0);
}

}  // namespace
