// The converged scheme's assembled Jacobian (docs/schemes.md): with the topology frozen the
// strain residual of a bonded packing is affine, so with an accurate linear solve one Newton
// step reaches round-off; matrix-free Newton-Krylov stays selectable and agrees; a
// preconditioner that cannot work with the block matrix is refused naming the option.
#include <gtest/gtest.h>
#include <mpi.h>
#include <petscsys.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "sim_probe.hpp"
#include "test_paths.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

ddem::Scenario column(const std::string& jacobian, double c_times_1_plus_nu) {
  const double E = 3 * 1e8 * 1.33 / (kPi * 1e-3 * c_times_1_plus_nu);
  return ddem::parse_scenario(
      ddem::test::source_path("examples/simple_cubic/deformable_E2.0e11.yaml"),
      {"scheme=converged", "converged.jacobian=" + jacobian, "material.E_p=" + ddem::test::exact(E),
       "specimen.lattice.counts=[3, 3, 6]", "time.end=2.0e-5",
       "monitor.probe.position=[2.0e-3, 0, 4.0e-3]"});
}

// Sets PETSc options for the scope of a test.
struct Options {
  explicit Options(std::initializer_list<std::pair<const char*, const char*>> kv) {
    for (const auto& [k, v] : kv) {
      PetscOptionsSetValue(nullptr, k, v);
      names.push_back(k);
    }
  }
  ~Options() {
    for (const char* k : names) PetscOptionsClearValue(nullptr, k);
  }
  std::vector<const char*> names;
};

// Both exact Jacobians: the assembled one and the contact operator (applied spring by spring,
// never stored). Were either wrong, Newton would need more than one step or stop short of
// round-off.
class ExactJacobian : public ::testing::TestWithParam<const char*> {};

TEST_P(ExactJacobian, OneNewtonStepReachesRoundOffWhereTheMapIsAffine) {
  // Beyond the lagged limit, so that the map is far from the identity. Newton itself (not the
  // affine shortcut, tested below).
  const Options opts{{"-ddem_affine_ksponly", "false"},
                     {"-ddem_snes_ksp_ew", "false"},
                     {"-ddem_ksp_rtol", "1e-13"},
                     {"-ddem_jacobian_lag", "1"},
                     {"-ddem_snes_rtol", "1e-14"}};
  ddem::Simulation sim(MPI_COMM_WORLD, column(GetParam(), 3.0));
  int steps = 0, max_iterations = 0;
  double max_residual = 0;
  while (sim.time() < sim.scenario().time.end && !sim.unstable()) {
    sim.step();
    ++steps;
    max_iterations = std::max(max_iterations, sim.last_solve().iterations);
    max_residual = std::max(max_residual, sim.last_solve().residual_norm);
  }
  ASSERT_FALSE(sim.unstable()) << sim.instability_message();
  EXPECT_GT(steps, 100);
  EXPECT_EQ(max_iterations, 1);    // one Newton step per time step
  EXPECT_LT(max_residual, 1e-15);  // strains of order 1e-6: round-off
  EXPECT_GT(sim.solver_function_evals_total(), 0);
  EXPECT_LE(sim.solver_function_evals_total(), 2 * steps);  // F(x0) and F(x1) only
}

INSTANTIATE_TEST_SUITE_P(Converged, ExactJacobian,
                         ::testing::Values("assembled", "contact_operator"));

// Where every spring is an intact bond the map is affine: one linear solve to the nonlinear
// target (SNESKSPONLY) replaces Newton, one residual evaluation per step instead of two, with the
// same answer. The check of F(x1) every 50 such solves (and on each new contact set) finds the
// true residual within the target, so Newton never takes over.
TEST_P(ExactJacobian, TheAffineShortcutNeedsOneEvaluationPerStepAndAgreesWithNewton) {
  struct Outcome {
    ddem::Diagnostics d;
    std::int64_t evals;
    int steps;
    double max_residual;
    std::int64_t from_guess;
  };
  auto run = [](const char* jacobian, const char* shortcut) {
    const Options opts{{"-ddem_affine_ksponly", shortcut}};
    ddem::Simulation sim(MPI_COMM_WORLD, column(jacobian, 3.0));
    int steps = 0;
    double max_residual = 0;
    while (sim.time() < sim.scenario().time.end && !sim.unstable()) {
      sim.step();
      ++steps;
      max_residual = std::max(max_residual, sim.last_solve().residual_norm);
    }
    EXPECT_FALSE(sim.unstable()) << sim.instability_message();
    return Outcome{sim.diagnostics(), sim.solver_function_evals_total(), steps, max_residual,
                   sim.commits_from_guess()};
  };
  const Outcome newton = run(GetParam(), "false");
  const Outcome shortcut = run(GetParam(), "true");
  ASSERT_GT(shortcut.steps, 100);
  EXPECT_EQ(shortcut.steps, newton.steps);
  // One evaluation per step, plus the checks (every 50 solves and after each rebuild).
  EXPECT_LE(shortcut.evals, shortcut.steps + shortcut.steps / 50 + 10) << shortcut.evals;
  EXPECT_GE(newton.evals, 2 * newton.steps - 1);
  // Every step but the checked ones commits from the pass at the guess; Newton's never do.
  EXPECT_GE(shortcut.from_guess, shortcut.steps - shortcut.steps / 50 - 10) << shortcut.from_guess;
  EXPECT_EQ(newton.from_guess, 0);
  // The target of both: ||F|| <= 1e-10 ||F(eps_prev)||, strains of order 1e-6.
  EXPECT_LT(shortcut.max_residual, 1e-13);
  EXPECT_GT(newton.d.shortening, 0.0);
  EXPECT_NEAR(shortcut.d.shortening, newton.d.shortening, 1e-9 * newton.d.shortening);
  EXPECT_NEAR(shortcut.d.probe_u.x, newton.d.probe_u.x, 1e-9 * std::abs(newton.d.probe_u.x));
}

// The commit from the pass at the guess (affine steps) against the full commit pass (Newton,
// shortcut off) where everything happens: the plate, friction, bonds that break and contacts
// that open and close. The same broken bonds, positions equal to the solver tolerance.
TEST(StrainJacobian, TheCommitFromTheGuessAgreesWithTheFullCommitUnderAPlate) {
  auto run = [](const char* shortcut) {
    const Options opts{{"-ddem_affine_ksponly", shortcut}};
    const ddem::Scenario sc =
        ddem::parse_scenario(ddem::test::source_path("tests/data/plate_crush.yaml"),
                             {"scheme=converged", "time.end=3.0e-5"});
    ddem::Simulation sim(MPI_COMM_WORLD, sc);
    while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
    EXPECT_FALSE(sim.unstable()) << sim.instability_message();
    return std::make_tuple(ddem::test::positions_by_gid(sim), sim.commits_from_guess(),
                           sim.step_count(), sim.diagnostics());
  };
  const auto [xn, from_guess_n, steps_n, dn] = run("false");
  const auto [xs, from_guess_s, steps_s, ds] = run("true");
  EXPECT_EQ(from_guess_n, 0);
  // The plate soon touches unbonded pairs and deforms the particles (Newton steps); the steps
  // before are affine.
  EXPECT_GT(from_guess_s, 10) << "of " << steps_s << " steps";
  EXPECT_EQ(steps_s, steps_n);
  EXPECT_GT(dn.bonds_broken, 0);
  EXPECT_EQ(ds.bonds_broken, dn.bonds_broken);
  ASSERT_EQ(xn.size(), xs.size());
  double worst = 0;
  for (std::size_t k = 0; k < xn.size(); ++k) worst = std::max(worst, std::abs(xn[k] - xs[k]));
  EXPECT_LT(worst, 1e-12) << "m, largest position difference (radius 1e-3 m)";
}

// The contact operator against the assembled Jacobian where everything happens: a plate that
// deforms the particles it touches (wall springs in the operator), friction, bonds that break,
// contacts that open and close. Positions equal to the solver tolerance.
TEST(StrainJacobian, ContactOperatorAgreesWithTheAssembledJacobianUnderAPlate) {
  auto run = [](const char* jacobian) {
    const ddem::Scenario sc = ddem::parse_scenario(
        ddem::test::source_path("tests/data/plate_crush.yaml"),
        {"scheme=converged", std::string("converged.jacobian=") + jacobian, "time.end=3.0e-5"});
    ddem::Simulation sim(MPI_COMM_WORLD, sc);
    while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
    EXPECT_FALSE(sim.unstable()) << sim.instability_message();
    return std::make_tuple(ddem::test::positions_by_gid(sim), sim.solver_linear_iterations_total(),
                           sim.diagnostics());
  };
  const auto [xa, its_a, da] = run("assembled");
  const auto [xc, its_c, dc] = run("contact_operator");
  ASSERT_EQ(xa.size(), xc.size());
  double worst = 0;
  for (std::size_t k = 0; k < xa.size(); ++k) worst = std::max(worst, std::abs(xa[k] - xc[k]));
  EXPECT_LT(worst, 1e-12) << "m, largest position difference (radius 1e-3 m)";
  EXPECT_EQ(da.bonds_broken, dc.bonds_broken);
  EXPECT_GT(its_a, 0);
  // The assembled Jacobian is kept for up to 10 solves (-ddem_jacobian_lag) and refreshed when
  // a solve needs a second Newton iteration; the operator is always that of the current
  // positions, so it needs no more linear iterations (measured: 6,138 against 7,570 on 1 rank).
  EXPECT_LE(its_c, its_a + its_a / 20) << its_c << " against " << its_a;
}

// CG on the weighted system W J dx = -W F (the default for affine steps) needs W J symmetric
// positive definite: W_i = V_i T D^-1 and W J = W + sum_k k_n u_k u_k^T for intact bonds. On a
// jittered lattice of radii varied by 5% (normals off the axes; ghosts on several ranks):
// u.(W J v) = v.(W J u), u.(W J u) > 0, W J v = W (J v), W^-1 (W v) = v.
TEST(StrainJacobian, TheWeightedContactOperatorIsSymmetricPositiveDefinite) {
  const ddem::Scenario sc = ddem::parse_scenario(
      ddem::test::source_path("tests/data/plate_crush.yaml"),
      {"scheme=converged", "converged.jacobian=contact_operator", "time.end=1.0e-7"});
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  sim.step();
  sim.step();
  ASSERT_FALSE(sim.unstable()) << sim.instability_message();
  const ddem::ParticleStore& p = sim.particles();
  const std::size_t n = 6 * p.n_owned;
  // Vectors that depend on the particle's gid only: the same on any decomposition.
  auto field = [&](double phase) {
    std::vector<double> x(n);
    for (std::size_t i = 0; i < p.n_owned; ++i)
      for (int c = 0; c < 6; ++c)
        x[6 * i + c] = 1e-6 * std::sin(phase + 1.7 * static_cast<double>(p.gid[i]) + 0.9 * c);
    return x;
  };
  const std::vector<double> u = field(0.3), v = field(1.1);
  std::vector<double> au(n), av(n), jv(n), wjv(n), back(n);
  sim.apply_strain_jacobian(u.data(), au.data(), true);
  sim.apply_strain_jacobian(v.data(), av.data(), true);
  sim.apply_strain_jacobian(v.data(), jv.data(), false);
  sim.strain_weight(jv.data(), wjv.data(), false);
  sim.strain_weight(v.data(), back.data(), false);
  sim.strain_weight(back.data(), back.data(), true);
  double local[6] = {0, 0, 0, 0, 0, 0}, sum[6];
  for (std::size_t k = 0; k < n; ++k) {
    local[0] += u[k] * av[k];
    local[1] += v[k] * au[k];
    local[2] += u[k] * au[k];
    local[3] = std::max(local[3], std::abs(wjv[k] - av[k]));
    local[4] = std::max(local[4], std::abs(av[k]));
    local[5] = std::max(local[5], std::abs(back[k] - v[k]));
  }
  MPI_Allreduce(local, sum, 3, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(local + 3, sum + 3, 3, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_GT(std::abs(sum[0]), 0.0);
  EXPECT_NEAR(sum[0], sum[1], 1e-12 * std::abs(sum[0])) << "u.(WJ v) against v.(WJ u)";
  EXPECT_GT(sum[2], 0.0) << "u.(WJ u)";
  EXPECT_LT(sum[3], 1e-12 * sum[4]) << "W J v fused against W (J v)";
  EXPECT_LT(sum[5], 1e-15) << "W^-1 (W v) against v (v of order 1e-6)";
}

// The affine solves by CG on the weighted system, with the guess projected on the last
// solutions, against GMRES on J with point-block Jacobi (-ddem_affine_cg false): the same
// answer to the solver's tolerance, the same residual evaluations, fewer linear iterations.
TEST(StrainJacobian, CgOnTheWeightedSystemAgreesWithGmres) {
  struct Outcome {
    ddem::Diagnostics d;
    std::int64_t evals, linear, from_guess;
    double max_residual;
  };
  auto run = [](const char* cg) {
    const Options opts{{"-ddem_affine_cg", cg}};
    ddem::Simulation sim(MPI_COMM_WORLD, column("contact_operator", 3.0));
    double max_residual = 0;
    while (sim.time() < sim.scenario().time.end && !sim.unstable()) {
      sim.step();
      max_residual = std::max(max_residual, sim.last_solve().residual_norm);
    }
    EXPECT_FALSE(sim.unstable()) << sim.instability_message();
    return Outcome{sim.diagnostics(), sim.solver_function_evals_total(),
                   sim.solver_linear_iterations_total(), sim.commits_from_guess(), max_residual};
  };
  const Outcome gmres = run("false");
  const Outcome cg = run("true");
  EXPECT_GT(gmres.d.shortening, 0.0);
  EXPECT_NEAR(cg.d.shortening, gmres.d.shortening, 1e-9 * gmres.d.shortening);
  EXPECT_NEAR(cg.d.probe_u.x, gmres.d.probe_u.x, 1e-9 * std::abs(gmres.d.probe_u.x));
  EXPECT_LT(cg.max_residual, 1e-13);
  EXPECT_EQ(cg.evals, gmres.evals);
  EXPECT_EQ(cg.from_guess, gmres.from_guess);
  EXPECT_LT(cg.linear, gmres.linear) << cg.linear << " CG against " << gmres.linear << " GMRES";
}

// ddem's fused CG (the default) against PETSc's KSPCG with W^-1 as a shell preconditioner
// (-ddem_affine_fused_cg false): the same method, so the same answer to round-off, the same
// residual evaluations and commits from the guess, and the iteration counts within a few (the
// stopping test sits on a round-off-sized residual).
TEST(StrainJacobian, TheFusedCgAgreesWithPetscsCg) {
  struct Outcome {
    ddem::Diagnostics d;
    std::int64_t evals, linear, from_guess;
  };
  auto run = [](const char* fused) {
    const Options opts{{"-ddem_affine_fused_cg", fused}};
    ddem::Simulation sim(MPI_COMM_WORLD, column("contact_operator", 3.0));
    while (sim.time() < sim.scenario().time.end && !sim.unstable()) sim.step();
    EXPECT_FALSE(sim.unstable()) << sim.instability_message();
    return Outcome{sim.diagnostics(), sim.solver_function_evals_total(),
                   sim.solver_linear_iterations_total(), sim.commits_from_guess()};
  };
  const Outcome petsc = run("false");
  const Outcome fused = run("true");
  EXPECT_GT(petsc.d.shortening, 0.0);
  EXPECT_NEAR(fused.d.shortening, petsc.d.shortening, 1e-10 * petsc.d.shortening);
  EXPECT_NEAR(fused.d.probe_u.x, petsc.d.probe_u.x, 1e-10 * std::abs(petsc.d.probe_u.x));
  EXPECT_EQ(fused.evals, petsc.evals);
  EXPECT_EQ(fused.from_guess, petsc.from_guess);
  EXPECT_GT(petsc.linear, 0);
  EXPECT_NEAR(static_cast<double>(fused.linear), static_cast<double>(petsc.linear),
              0.02 * static_cast<double>(petsc.linear));
}

// A migration that keeps every rank's particle count keeps the global numbering of the
// Jacobian's rows, but not the particles behind them: the pattern must be new (else the solver
// keeps the stored solutions of other particles for its Fischer guess), and only then. The
// owners are permuted cyclically over the global ids, so every rank keeps its count; at one rank
// nothing moves and the pattern stays.
TEST(StrainJacobian, AMigrationThatKeepsTheCountsStartsTheSolverAfresh) {
  MPI_Comm comm = MPI_COMM_WORLD;
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  ddem::Simulation sim(comm, column("contact_operator", 3.0));
  for (int s = 0; s < 5; ++s) sim.step();
  const auto owned_gids = [&sim] {
    const ddem::ParticleStore& p = sim.particles();
    return std::vector<std::int64_t>(p.gid.begin(),
                                     p.gid.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  };
  const std::vector<std::int64_t> gids_before = owned_gids();
  const auto n = static_cast<std::size_t>(sim.global_particle_count());
  std::vector<int> owner(n, 0);
  for (const std::int64_t g : gids_before) owner[static_cast<std::size_t>(g)] = rank;
  MPI_Allreduce(MPI_IN_PLACE, owner.data(), static_cast<int>(n), MPI_INT, MPI_SUM, comm);
  std::vector<int> moved(n);
  for (std::size_t g = 0; g < n; ++g) moved[g] = owner[(g + 7) % n];
  const std::uint64_t patterns_before = sim.jacobian_patterns();
  sim.migrate(moved);
  sim.step();
  ASSERT_FALSE(sim.unstable()) << sim.instability_message();
  EXPECT_EQ(sim.particles().n_owned, gids_before.size());  // the counts kept
  int changed = owned_gids() != gids_before ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &changed, 1, MPI_INT, MPI_MAX, comm);
  if (changed) {
    EXPECT_GT(sim.jacobian_patterns(), patterns_before);
  } else {
    EXPECT_EQ(sim.jacobian_patterns(), patterns_before);
  }
  int size = 1;
  MPI_Comm_size(comm, &size);
  if (size > 1) {
    EXPECT_EQ(changed, 1);
  }
}

TEST(StrainJacobian, MatrixFreeNewtonKrylovStaysSelectableAndAgrees) {
  auto run = [](const std::string& jacobian) {
    ddem::Simulation sim(MPI_COMM_WORLD, column(jacobian, 3.0));
    while (sim.time() < sim.scenario().time.end && !sim.unstable()) sim.step();
    EXPECT_FALSE(sim.unstable()) << sim.instability_message();
    return std::make_pair(sim.diagnostics(), sim.solver_function_evals_total());
  };
  const auto [assembled, evals_assembled] = run("assembled");
  const auto [matrix_free, evals_matrix_free] = run("matrix_free");
  EXPECT_GT(assembled.shortening, 0.0);
  EXPECT_NEAR(matrix_free.shortening, assembled.shortening, 1e-8 * assembled.shortening);
  EXPECT_NEAR(matrix_free.probe_u.x, assembled.probe_u.x, 1e-8 * std::abs(assembled.probe_u.x));
  // Finite-difference Jacobian-vector products cost a residual evaluation each.
  EXPECT_GT(evals_matrix_free, 2 * evals_assembled);
}

TEST(StrainJacobian, APreconditionerThatNeedsAnotherMatrixTypeIsRefusedByName) {
  const Options opts{{"-ddem_pc_type", "gamg"}};
  try {
    ddem::Simulation sim(MPI_COMM_WORLD, column("assembled", 3.0));
    sim.step();
    ADD_FAILURE() << "expected an InputError";
  } catch (const ddem::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("-ddem_pc_type gamg"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("assembled Jacobian"), std::string::npos) << e.what();
  }
}

}  // namespace
