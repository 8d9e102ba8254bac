// Packings under MPI: generated on all ranks together (generate_packing_slice), the packing is
// bit for bit the one a single process generates, whatever the rank count, each rank holding
// only its id block; and the run (whose set-up generates it the same way) bonds exactly the
// pairs specimen_statistics counts as contacts.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/solver/simulation.hpp"
#include "ddem/specimen/packing.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/specimen/specimen_stats.hpp"

namespace {

const char* kScenario = R"(specimen:
  packing:
    cylinder: {diameter: 0.012, height: 0.01}
    radius: {distribution: lognormal, mean: 0.6e-3, cov: 0.25, min: 0.3e-3, max: 1.2e-3}
    porosity: 0.26
    seed: 12345
material: {density: 2500, kn: 1.0e7, bond: {gap_tolerance: 0.05}}
time: {end: 1.0e-6}
)";

// The dense scenario's packing on one process (computed once, on rank 0 only).
const ddem::PackingResult& dense_serial() {
  static const ddem::PackingResult serial = [] {
    const ddem::Scenario sc = ddem::parse_scenario_text(kScenario, "mpi_packing.yaml");
    return ddem::generate_packing(*sc.specimen.packing);
  }();
  return serial;
}

// The slices of all ranks, gathered in rank order, equal the single-process packing bit for
// bit; every rank holds exactly its id block and reports the same outcome.
// Returns this rank's peak particle count.
std::int64_t expect_slices_equal_serial(const ddem::PackingSpec& spec,
                                        const ddem::PackingResult* serial_result = nullptr) {
  const ddem::PackingSliceResult mine = ddem::generate_packing_slice(MPI_COMM_WORLD, spec);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const ddem::SpecimenSlice& s = mine.particles;
  const std::int64_t n = s.n_global;
  EXPECT_EQ(static_cast<std::int64_t>(s.size()), n * (rank + 1) / size - n * rank / size);
  for (std::size_t k = 0; k < s.size(); ++k)
    EXPECT_EQ(s.id[k], n * rank / size + static_cast<std::int64_t>(k));
  const std::vector<ddem::Vec3> x = ddem::gather_to_root(MPI_COMM_WORLD, s.x);
  const std::vector<double> radius = ddem::gather_to_root(MPI_COMM_WORLD, s.radius);
  const double outcome[4] = {static_cast<double>(mine.iterations),
                             static_cast<double>(mine.exchanges), mine.max_overlap,
                             mine.mean_overlap};
  std::vector<double> all(4 * static_cast<std::size_t>(size));
  MPI_Gather(outcome, 4, MPI_DOUBLE, all.data(), 4, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  if (rank != 0) return mine.peak_local_particles;
  const ddem::PackingResult serial =
      serial_result != nullptr ? *serial_result : ddem::generate_packing(spec);
  EXPECT_EQ(static_cast<std::int64_t>(serial.particles.size()), n);
  if (static_cast<std::int64_t>(serial.particles.size()) != n) return mine.peak_local_particles;
  EXPECT_EQ(std::memcmp(x.data(), serial.particles.x.data(), x.size() * sizeof(ddem::Vec3)), 0);
  EXPECT_EQ(
      std::memcmp(radius.data(), serial.particles.radius.data(), radius.size() * sizeof(double)),
      0);
  for (int r = 0; r < size; ++r) {
    EXPECT_EQ(all[4 * r], static_cast<double>(serial.iterations)) << "rank " << r;
    EXPECT_EQ(all[4 * r + 1], static_cast<double>(serial.exchanges)) << "rank " << r;
    EXPECT_EQ(all[4 * r + 2], serial.max_overlap) << "rank " << r;
    EXPECT_EQ(all[4 * r + 3], serial.mean_overlap) << "rank " << r;
  }
  return mine.peak_local_particles;
}

// The dense path: jammed growth, radius exchanges and gap closing, in a cylinder.
TEST(PackingMpi, DenseCylinderSlicesEqualTheSerialPacking) {
  const ddem::Scenario sc = ddem::parse_scenario_text(kScenario, "mpi_packing.yaml");
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0) {
    const ddem::PackingResult& serial = dense_serial();
    EXPECT_TRUE(serial.jammed);
    EXPECT_TRUE(serial.gap_closing);
    EXPECT_GT(serial.exchanges, 0);
  }
  expect_slices_equal_serial(*sc.specimen.packing, rank == 0 ? &dense_serial() : nullptr);
}

// Uniform radii 0.4-0.6 mm in the box [0, max].
ddem::PackingSpec box_spec(const ddem::Vec3& max, std::uint64_t seed) {
  ddem::PackingSpec spec;
  spec.domain.shape = ddem::DomainSpec::Shape::box;
  spec.domain.min = {0, 0, 0};
  spec.domain.max = max;
  spec.radius.kind = ddem::RadiusDistribution::uniform;
  spec.radius.min = 0.4e-3;
  spec.radius.max = 0.6e-3;
  spec.seed = seed;
  return spec;
}

// A loose packing in a box (no jamming), with a fixed count: other walls, other branches.
TEST(PackingMpi, LooseBoxSlicesEqualTheSerialPacking) {
  ddem::PackingSpec spec = box_spec({0.012, 0.008, 0.006}, 99);
  spec.count = 400;
  expect_slices_equal_serial(spec);
}

// A long box cut across its length: no rank ever holds the whole packing (its id block, its
// owned particles and ghosts, its run of the final sort), and each holds about its share.
TEST(PackingMpi, NoRankHoldsTheWholePacking) {
  ddem::PackingSpec spec = box_spec({0.08, 0.006, 0.006}, 5);
  spec.porosity = 0.45;
  const std::int64_t peak = expect_slices_equal_serial(spec);
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::int64_t n = static_cast<std::int64_t>(ddem::draw_packing_radii(spec).size());
  ASSERT_GT(n, 1000);
  if (size == 1) {
    EXPECT_EQ(peak, n);
  } else {  // the share plus ghost layers of a few radii at both ends of a slab
    EXPECT_LT(peak, n);
    EXPECT_LE(peak, n / size + n / 4) << "n = " << n;
  }
}

// The solver bonds (gap <= tol (rho_i + rho_j) / 2 at t = 0) exactly the pairs the statistics
// count as contacts, on any rank count.
// (the solver's set-up generates the packing on all ranks; the statistics read rank 0's serial
// one, which the test above shows to be the same).
TEST(PackingMpi, SolverBondsTheCountedContacts) {
  const ddem::Scenario sc = ddem::parse_scenario_text(kScenario, "mpi_packing.yaml");
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  std::int64_t counted[2] = {0, 0};  // particles, contacts
  double coordination = 0;
  if (rank == 0) {
    const auto st =
        ddem::specimen_statistics(dense_serial().particles, sc.specimen.packing->domain, 0.05);
    counted[0] = st.particles;
    counted[1] = st.contacts;
    coordination = st.coordination;
  }
  MPI_Bcast(counted, 2, MPI_INT64_T, 0, MPI_COMM_WORLD);
  MPI_Bcast(&coordination, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  EXPECT_EQ(sim.global_particle_count(), counted[0]);
  EXPECT_EQ(sim.diagnostics().bonds_intact, counted[1]);
  EXPECT_GT(coordination, 5.0);
}

}  // namespace
