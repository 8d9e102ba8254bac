// A consumer of an installed ddem (tests/install/test_install.py): the generated version header,
// the header-only vector and contact-law code, and library functions that pull in each private
// dependency of the static library: yaml-cpp (the scenario reader), Qhull (Delaunay), and
// METIS, PETSc and HDF5 through a Simulation. Prints one line per check; the test reads them.
#include <mpi.h>

#include <cstdio>
#include <exception>
#include <vector>

#include "ddem/analysis/delaunay.hpp"
#include "ddem/core/vec3.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/laws/contact_laws.hpp"
#include "ddem/solver/simulation.hpp"
#include "ddem/version.hpp"

namespace {

const char* kScenario = R"(title: install consumer
specimen:
  lattice: {type: simple_cubic, counts: [3, 3, 4], radius: 1.0e-3}
material:
  density: 9899
  kn: 1.0e8
  kt_over_kn: 0.1
  xi_n: 1.3
  deformable: true
  E_p: 2.0e11
  nu_p: 0.33
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
constraints:
  - {set: bottom, fix: [x, y, z]}
loads:
  - {set: top, direction: [0, 0, -1], curve: [[0, 0], [2.0e-5, 1.0e3]]}
time: {end: 2.0e-5}
output: {directory: consumer-out}
)";

int run() {
  std::printf("consumer: ddem %s (git %s)\n", DDEM_VERSION, DDEM_GIT_DESCRIBE);

  const ddem::Vec3 a{1, 2, 3}, b{4, 5, 6};
  std::printf("consumer: dot %.1f cross_z %.1f\n", ddem::dot(a, b), ddem::cross(a, b).z);
  std::printf("consumer: critical damping %.6g\n", ddem::law::critical_damping(1e-3, 1e-3, 1e8));

  const std::vector<ddem::Vec3> points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  std::printf("consumer: delaunay %zu tetrahedra\n", ddem::delaunay_tetrahedra(points).size());

  const ddem::Scenario sc = ddem::parse_scenario_text(kScenario, "<consumer>");
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  for (int s = 0; s < 5; ++s) sim.step();
  std::printf("consumer: scenario '%s', %lld particles, 5 steps\n", sc.title.c_str(),
              static_cast<long long>(sim.global_particle_count()));

  try {
    ddem::parse_scenario_text("material: {density: heavy}\n", "<bad>");
  } catch (const ddem::InputError& e) {
    std::printf("consumer: input error caught\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int code = 1;
  try {
    code = run();
    std::printf("consumer: ok\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: error: %s\n", e.what());
  }
  MPI_Finalize();
  return code;
}
