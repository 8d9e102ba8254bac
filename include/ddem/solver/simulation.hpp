#pragma once
// The DDEM time loop (paper Sections 2-3): particles, contacts, walls, loads and the lagged
// (Eq. 37) or converged (Eq. 32) nonlocal scheme. step() reads like the algorithm; each phase
// is timed. The work is done by parts with one job each: ContactPass (pair laws and resultants),
// the wall pass (walls.hpp), EnergyMonitor (instability), Rebalancer (load balance) and
// migrate_particles (parallel layer); Simulation owns the state and the order of the phases.
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ddem/analysis/micro_macro.hpp"
#include "ddem/analysis/spectrum.hpp"
#include "ddem/core/contacts.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/io/broken_bonds.hpp"
#include "ddem/io/checkpoint.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/laws/contact_laws.hpp"
#include "ddem/laws/deformation.hpp"
#include "ddem/neighbor/neighbor.hpp"
#include "ddem/parallel/halo.hpp"
#include "ddem/parallel/migration.hpp"
#include "ddem/parallel/partition.hpp"
#include "ddem/solver/contact_pass.hpp"
#include "ddem/solver/energy_monitor.hpp"
#include "ddem/solver/rebalancer.hpp"
#include "ddem/solver/strain_solver.hpp"
#include "ddem/solver/walls.hpp"
#include "ddem/specimen/sets.hpp"
#include "ddem/specimen/specimen_particles.hpp"

namespace ddem {

/// Wall-clock seconds spent per phase, summed over steps (this rank).
struct PhaseTimes {
  double integrate = 0;  ///< kicks, drift, constraints
  double halo = 0;       ///< ghost refreshes (motion after the drift, strains after the update)
  double neighbor = 0;   ///< the step's reduction and stability test, ghost build, cell lists,
                         ///< contact merge, repartitioning
  double contact = 0;    ///< particle-particle contact laws and, in the same loop, the
                         ///< per-particle sums of forces, moments and stresses (Eq. 4, 5, 22)
  double wall = 0;       ///< particle-wall contacts
  double strain = 0;     ///< DDEM strains (Eq. 24-26), without their ghost refresh
  double loads = 0;      ///< external loads and non-viscous damping
  double solve = 0;      ///< converged scheme: the nonlinear strain solve (its passes included)
  double total() const {
    return integrate + halo + neighbor + contact + wall + strain + loads + solve;
  }
};

/// Global quantities for the time series (collective to compute).
struct Diagnostics {
  double time = 0;
  std::int64_t step = 0;
  double applied_load = 0;          ///< sum of the point loads' magnitudes, N
  double kinetic = 0;               ///< J
  double elastic = 0;               ///< contact springs + particle strain energy, J
  double shortening = 0;            ///< mean u(bottom) - mean u(top) along the monitor axis, m
  Vec3 probe_u;                     ///< probe particle displacement, m
  std::vector<Vec3> wall_force;     ///< force the particles exert on each wall, N
  std::vector<double> wall_travel;  ///< wall displacement along its normal, m
  std::int64_t bonds_intact = 0;
  std::int64_t bonds_broken = 0;
  std::int64_t contacts_active = 0;
  double max_speed = 0;  ///< m/s
  // Converged scheme, the last step's strain solve (zero for the lagged scheme):
  int solver_iterations = 0;         ///< nonlinear iterations
  int solver_linear_iterations = 0;  ///< Krylov iterations
  int solver_function_evals = 0;     ///< residual evaluations (force passes)
  double solver_residual = 0;        ///< final residual 2-norm (strain units)
};

class Simulation {
 public:
  /// Builds the specimen, decomposition, bonds, boundary conditions and time step.
  /// Collective over comm. Throws InputError for inconsistent input (e.g. dt above critical).
  Simulation(MPI_Comm comm, const Scenario& scenario);
  /// Continues a checkpointed run on any number of ranks (the scenario is the checkpoint's, with
  /// at most run-control keys changed). The state is restored exactly: for the lagged scheme the
  /// continued run is bitwise identical to the uninterrupted one. Collective.
  Simulation(MPI_Comm comm, const Scenario& scenario, const CheckpointData& restart);

  /// This rank's share of the complete state (see checkpoint.hpp), for write_checkpoint.
  /// Collective (one reduction). std::logic_error after a step that left its second half kick
  /// to the next one (see tally_on_request()).
  CheckpointData checkpoint_state() const;

  /// Run control from outside the time loop (signals, wall-clock timers), made collective
  /// without an extra message: a rank posts a request locally at any time; it travels in the
  /// next step's reduction, after which requests() tells every rank the same thing.
  enum Request : unsigned { request_stop = 1, request_checkpoint = 2 };
  void post_request(Request r) { posted_ |= r; }
  unsigned requests() const { return requests_; }

  /// Collective: tests the current state against the instability criteria (as step() does at
  /// the start of the next step). Sets the instability message and returns false if it fails;
  /// used before writing a checkpoint, so that a checkpoint is never of a diverged state.
  /// Completes a step left without its second half kick first (see tally_on_request()).
  bool healthy();

  /// Advances one time step. Collective.
  void step();
  /// Collective. Needs the pair tally of the last contact pass (see tally_on_request()).
  Diagnostics diagnostics() const;
  /// Macroscopic stress over the volume V (m^3) from the forces of the current step: Eq. 42
  /// over the particle-particle contacts and the particle-stress form (Eq. 22), Pa, on every
  /// rank; see micro::average_stress. Collective. Needs the pair tally, as diagnostics().
  micro::AverageStress average_stress(double volume) const;

  /// The pair tally that diagnostics() and average_stress() read (the contacts' elastic energy,
  /// their count, Eq. 42's branch-vector sum) is formed by a step's contact pass. By default
  /// every step forms it. A driver that knows its output steps calls tally_on_request() once and
  /// then request_tally() before each step whose outputs it reads (diagnostics, the average
  /// stress, snapshots, checkpoints: the runner, the benchmark); the other steps skip the sums,
  /// the particles' contact count and, for rigid particles, their stress (ParticleStore), which
  /// the motion does not need. A step whose reduction decides a checkpoint or a stop forms
  /// them as well. Reading the tally after a step that did not form it throws
  /// std::logic_error.
  /// Such a step also leaves its second half kick (v^{n+1}, and the energy of its end for the
  /// next step's check) to the next step's first pass over the particles, which makes both half
  /// kicks from the same force: one pass instead of two, the same bits. Until then particles()
  /// holds the velocities of the half step, checkpoint_state() throws std::logic_error, and
  /// healthy(), compute_forces(), migrate() and repartition() complete the kick first.
  void tally_on_request() { tally_every_step_ = false; }
  void request_tally() { tally_requested_ = true; }
  /// Keeps every pair's force, overlap and activity from each committed contact pass (tests;
  /// pair_results() is empty until then).
  void keep_pair_results(bool on) { keep_results_ = on; }
  const PairResults& pair_results() const { return results_; }
  /// The converged scheme's contact operator at the last solve's frozen state (tests,
  /// analysis; scheme converged with converged.jacobian contact_operator, after a step):
  /// out = J v (Eq. 32's Jacobian), or W J v with `weighted`, which is symmetric positive
  /// definite where every spring is an intact bond; 6 values per owned particle. Collective.
  void apply_strain_jacobian(const double* v, double* out, bool weighted) {
    if (weighted)
      weighted_jacobian_apply(v, out);
    else
      jacobian_apply(v, out);
  }
  /// out = W in (inverse: W^-1 in; in may be out), W_i = V_i T D^-1 of each owned particle
  /// (T doubles the shear components): the weight under which J is symmetric. Local.
  void strain_weight(const double* in, double* out, bool inverse) const;

  /// Extreme eigenvalues of the lagged scheme's iteration matrix (Eq. 38-41): the linearised
  /// strain map eps -> D : sigma(F(R, eps)) at the current positions and topology, which has the
  /// same nonzero spectrum as the force iteration matrix B. Matrix-free power iterations (the
  /// second one shifted by the first eigenvalue to reach the other end of the spectrum).
  /// `wall_reach` > 0 also linearises about contact with every wall for the particles within
  /// wall_reach radii of it (a plate touching at zero overlap is not in contact at t = 0, but
  /// will be once it moves). Leaves the simulation state unchanged. Collective.
  using LaggedSpectrum = ExtremeEigenvalues;
  LaggedSpectrum lagged_spectrum(int max_iterations = 3000, double tolerance = 1e-7,
                                 double wall_reach = 0);

  /// The lagged scheme's stability at t = 0 as `ddem stability` reports it: the spectrum at
  /// rest and, with walls that deform particles, linearised about contact with the walls as
  /// well (particles within max(bond gap tolerance, 5%) radii of a wall), the larger one in
  /// `spectrum`; the best relaxation w (Eq. 37 relaxed: eigenvalues 1 - w (1 - lambda)) and the
  /// convergence factor it gives. Leaves the state unchanged. Collective.
  struct StabilityEstimate {
    LaggedSpectrum at_rest, loaded, spectrum;  ///< loaded = at_rest without deforming walls
    bool deformed_walls = false;               ///< a wall deforms particles: `loaded` was computed
    double wall_reach = 0;       ///< radii within which particles count as touching a wall
    bool loaded_used = false;    ///< spectrum is `loaded`
    double lo = 0, hi = 0;       ///< the spectrum's ends, lo <= hi
    double spectral_radius = 0;  ///< rho(B) = |spectrum.dominant|
    double omega = 1;            ///< relaxation that centres the spectrum's image, <= 1
    double relaxed_factor = 0;   ///< max |1 - omega (1 - lambda)| over the spectrum's ends
  };
  StabilityEstimate stability_estimate(int max_iterations = 3000);

  /// What runs: for `scheme: auto` the choice made at t = 0 (thresholds kAutoLaggedLimit and
  /// kAutoRelaxedLimit) and why; otherwise the scenario's scheme.
  struct SchemeChoice {
    bool automatic = false;
    Scheme scheme = Scheme::lagged;  ///< lagged or converged
    double relaxation = 1;           ///< lagged: the strain update's relaxation w
    double spectral_radius = 0;      ///< auto: rho(B) at t = 0
    double relaxed_factor = 0;       ///< auto: the convergence factor with `relaxation`
    double seconds = 0;              ///< auto: wall time of the estimate, s
    std::string reason;              ///< auto: one sentence
    /// A restart that set another scheme: the checkpoint's (its tag, e.g. "lagged" or
    /// "auto:converged:1") and the step it was written at; empty otherwise.
    std::string switched_from;
    std::int64_t switched_at_step = 0;
  };
  /// auto: plain lagged (w = 1) when rho(B) <= kAutoLaggedLimit, relaxed lagged when its
  /// factor is <= kAutoRelaxedLimit, converged otherwise.
  static constexpr double kAutoLaggedLimit = 0.9, kAutoRelaxedLimit = 0.9;
  const SchemeChoice& scheme_choice() const { return choice_; }

  /// The converged scheme's last solve (all zero for the lagged scheme).
  const StrainSolver::Result& last_solve() const { return last_solve_; }
  std::int64_t solver_iterations_total() const { return solver_iterations_total_; }
  std::int64_t solver_function_evals_total() const { return solver_evals_total_; }
  std::int64_t solver_linear_iterations_total() const { return solver_linear_total_; }
  /// Converged steps whose commit finished the pass at the initial guess (affine steps).
  std::int64_t commits_from_guess() const { return commits_from_guess_; }
  /// The converged scheme's relative tolerance in use (converged.tolerance, or -ddem_snes_rtol
  /// if given); 0 without the converged scheme.
  double solver_tolerance() const { return solver_ ? solver_->relative_tolerance() : 0.0; }
  /// How many Jacobian patterns the converged scheme has made (tests): a new one makes the
  /// solver start afresh (its objects and stored solutions).
  std::uint64_t jacobian_patterns() const { return jacobian_patterns_; }
  /// Converged scheme, this rank's wall-clock seconds over all solves so far: residual
  /// evaluations, Jacobian assembly, preconditioner set-up and the whole solves.
  struct SolverSeconds {
    double residual = 0, assembly = 0, pc_setup = 0, total = 0;
  };
  const SolverSeconds& solver_seconds() const { return solver_seconds_; }

  /// A run that went unstable: step() sets this instead of throwing; the caller stops cleanly.
  /// The bond breakages found on this rank since the last call (each bond once, on the rank
  /// owning its lower-id particle), in the order found.
  std::vector<BondBreak> take_bond_breaks() { return std::exchange(breaks_.pending, {}); }
  bool unstable() const { return !instability_.empty(); }
  const std::string& instability_message() const { return instability_; }

  const ParticleStore& particles() const { return p_; }
  const ContactStore& contacts() const { return contacts_; }
  const Scenario& scenario() const { return sc_; }
  double time() const { return time_; }
  double dt() const { return dt_; }
  double critical_dt() const { return dt_critical_; }
  std::int64_t step_count() const { return step_; }
  std::int64_t global_particle_count() const { return n_global_; }
  double min_radius() const { return rho_min_; }  ///< over the whole specimen, m
  /// The Verlet skin of the neighbour search, m: neighbor.skin times the smallest radius, or
  /// more where bond.gap_tolerance needs it (every pair it bonds is a candidate pair).
  double neighbor_skin() const { return skin_; }
  /// Whether bond.gap_tolerance raised the skin above neighbor.skin times the smallest radius.
  bool neighbor_skin_raised() const { return skin_ > sc_.neighbor.skin * rho_min_; }
  const PhaseTimes& times() const { return times_; }
  const PartitionReport& partition_report() const { return rebalancer_.current(); }
  std::int64_t rebuild_count() const { return rebuilds_; }
  /// The particle store at each point of the set-up (for tests of the O(N / P) promise): the
  /// stage, the particles stored (owned + ghosts) and owned, and the candidate pairs held.
  struct SetupStage {
    const char* stage;
    std::size_t stored, owned, pairs;
  };
  const std::vector<SetupStage>& setup_trace() const { return setup_trace_; }
  MPI_Comm comm() const { return comm_; }

  /// Runs the force pass without moving (for tests and the initial state).
  void compute_forces();

  /// Collective: moves every particle to the rank new_owner[gid] (same vector on all ranks),
  /// with all its state, its contacts' histories and its wall springs, then rebuilds ghosts and
  /// contacts. The dynamics do not change: only who computes what.
  void migrate(const std::vector<int>& new_owner);
  /// Collective: METIS k-way partition of the current interaction graph, then migrate().
  void repartition();
  /// Partition events so far (the initial one first), with the step they happened at.
  const std::vector<std::pair<std::int64_t, PartitionReport>>& partition_history() const {
    return rebalancer_.history();
  }
  /// Max over mean of per-rank work (owned particles plus their contacts). Collective.
  double load_imbalance() const;

 private:
  struct LoadState {
    LoadSpec spec;
    ResolvedSet set;                   // the load set (membership from id and x0)
    std::vector<std::uint32_t> local;  // its owned members (local indices), after each migration
  };

  Simulation(MPI_Comm comm, const Scenario& scenario, const CheckpointData* restart);
  // Set-up (simulation_setup.cpp), in the order the constructor calls them.
  void choose_scheme(const CheckpointData* restart);
  void choose_scheme_automatically();  // scheme: auto, in start() once the contacts exist
  void make_converged_solver();
  void apply_stored_choice(const CheckpointData& ck);
  std::string scheme_tag() const;  // the checkpoint's `scheme`: lagged, converged, auto:...
  SpecimenSlice initial_slice(const CheckpointData* restart) const;
  void take_slice(const SpecimenSlice& slice, const CheckpointData* restart);
  void distribute();
  void apply_sets(bool restart);
  void locate_probe();
  void start();
  void choose_time_step();
  void resume(const CheckpointData& ck);
  void check_restart(const CheckpointData& ck);  // the scheme and the stored scenario
  TravellingHistories restart_histories(const CheckpointData& ck) const;  // collective
  void check_initial_overlaps() const;  // collective; InputError beyond specimen.max_overlap
  void locate_sets();                   // owned local indices of the load and monitor sets

  // The time loop's phases (simulation.cpp).
  void kick_and_drift();    // half kick and drift in one pass; measures max_move2_
  void kick_end_of_step();  // the second half kick; the kinetic energy of the step's end
  void end_step();          // that kick, or under tally_on_request() left to kick_and_drift
  void complete_step();     // the kick end_step() left, if any
  void require_complete_step(const char* what) const;  // std::logic_error if one is left
  void refresh_ghost_motion();   // the halo's motion refresh, with the ghost strains if stale
  void refresh_ghost_strains();  // the ghost strains if stale (before a pass between steps)
  bool reduce_and_check();       // the step's one reduction: requests, stability; false if unstable
  void update_neighbors(bool list_stale);
  // Ghost layer, contacts and their scratch anew; `carried` as for ContactStore::rebuild.
  void rebuild(std::vector<ContactRecord> carried);
  void require_tally(const char* what) const;  // std::logic_error if the tally is stale
  /// Collective: the candidate pairs of the stored particles, at most
  /// neighbor.max_pairs_per_particle per particle; InputError on every rank if a
  /// rank's list would hold more.
  std::vector<CandidatePair> candidate_pairs(double margin) const;
  void migrate_to(const std::vector<int>& destination);  // per owned local index
  void contact_forces();
  void wall_pass();
  void external_loads_and_damping();
  PassClock clock() const { return {dt_, step_ + 1, time_}; }
  bool lagged_deformable() const { return sc_.material.deformable && !solver_; }
  void report_instability(double energy, bool too_fast);

  // Strains (strains.cpp): the lagged update, the converged solve and its residual.
  void update_strains();
  void solve_strains();
  void freeze_topology();  // which pairs may carry force during trial evaluations
  // Whether the residual is affine in the strains at the frozen topology, on every rank.
  bool frozen_map_is_affine() const;
  void strain_residual(const double* eps, double* r);
  void set_strains(const double* eps);
  // The converged scheme's assembled Jacobian and initial guess (strain_jacobian.cpp).
  void strain_jacobian(BlockJacobian& J, bool values);
  void jacobian_pattern(BlockJacobian& J);
  void prepare_jacobian_operator();                   // the contact operator's springs
  void prepare_wall_springs();                        // and its touching walls
  void jacobian_apply(const double* v, double* out);  // the contact operator: out = J v
  // out = W J v; returns this rank's part of v.(W J v) (the fused CG's product)
  double weighted_jacobian_apply(const double* v, double* out);
  // The same for v and v2 in one pass (FusedCgKernels::multiply_pair); returns v.(W J v).
  double weighted_jacobian_apply_pair(const double* v, double* out, const double* v2, double* out2);
  // The fused CG's update: r -= alpha q, x += alpha p, z = W^-1 r, sums += (r.z, z.z)
  // (FusedCgKernels::update). Local.
  void weighted_cg_update(double alpha, const double* p, const double* q, double* x, double* r,
                          double* z, double* sums) const;
  // v's owned entries and its ghosts' from their owners, in `buffer` (or v itself, no ghosts).
  const double* with_ghosts(const double* v, std::vector<double>& buffer);
  // The touching walls' terms of J v (or of W J v) for the deformed overlap.
  template <bool Weighted>
  void add_wall_terms(const double* in, double* out) const;
  // The three above in one (Pair: v2 and out2 too; weighted only).
  template <bool Weighted, bool Pair>
  double apply_contact_operator(const double* v, double* out, const double* v2, double* out2);
  void guess_strains(std::vector<double>& eps) const;
  void remember_strains(std::vector<double>& eps);  // takes eps's buffer (swap)
  // Whether the owned particles are those (and in the order) of the last solve's strains.
  bool history_is_of_owned() const;

  double estimate_critical_dt();  // diagnostics.cpp
  double ghost_range(double strain_margin) const;

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  Scenario sc_;
  // State: particles (owned, then ghosts), pairs, walls.
  ParticleStore p_;
  std::vector<SetupStage> setup_trace_;
  void trace(const char* stage, std::size_t pairs = 0) {
    setup_trace_.push_back({stage, p_.size(), p_.n_owned, pairs});
  }
  ContactStore contacts_;
  std::vector<WallState> walls_;
  // Infrastructure.
  Halo halo_;
  VerletTracker tracker_;
  double max_move2_ = 0;           // largest squared move of an owned particle since the build, m^2
  bool end_kick_pending_ = false;  // v holds v^{n+1/2}: the last step's second half kick is left
  bool ghost_strains_stale_ = false;  // the last strain update's ghost strains not yet sent
  // Parts with one job each.
  ContactPass pass_;
  // The last committed pass's records (contact_forces): its tally, valid if tally_fresh_.
  PairTally tally_;
  bool tally_fresh_ = false, tally_every_step_ = true, tally_requested_ = false;
  // Whether the last contact pass formed the particles' stress (always for deformable ones)
  // and contact count (with the tally, see tally_on_request()).
  bool stress_sums_ = true, count_sums_ = true;
  bool keep_results_ = false;
  PairResults results_;
  EnergyMonitor monitor_;
  Rebalancer rebalancer_;
  std::unique_ptr<StrainSolver> solver_;  // converged scheme only
  SchemeChoice choice_;
  // Boundary conditions and monitors.
  std::vector<LoadState> loads_;
  std::optional<ResolvedSet> top_set_, bottom_set_;  // monitor sets
  std::vector<std::uint32_t> top_local_, bottom_local_;
  std::int64_t probe_gid_ = -1;
  // Constants of the run.
  law::ParticleElasticity elasticity_;
  double rho_min_ = 0, rho_max_ = 0;  // over the whole specimen, m
  double skin_ = 0;                   // m
  double dt_ = 0, dt_critical_ = 0;   // s
  std::int64_t n_global_ = 0;
  // Progress.
  double time_ = 0;
  std::int64_t step_ = 0;
  std::int64_t rebuilds_ = 0;
  BondBreakLog breaks_;  // count: bonds broken on this rank, counted on the owner of `a`
  unsigned posted_ = 0, requests_ = 0;
  std::string instability_;
  StrainSolver::Result last_solve_;
  std::int64_t solver_iterations_total_ = 0, solver_evals_total_ = 0, solver_linear_total_ = 0;
  SolverSeconds solver_seconds_;
  std::int64_t jacobian_rebuild_ = -1;  // rebuild count the Jacobian pattern is of
  // The converged scheme's view of the pairs by particle (adjacency()), of rebuild count
  // adjacency_rebuild_.
  ContactAdjacency adjacency_;
  std::int64_t adjacency_rebuild_ = -1;
  const ContactAdjacency& adjacency();
  std::uint64_t jacobian_patterns_ = 0;              // patterns made so far
  std::vector<std::vector<double>> strain_history_;  // converged strains, newest first
  std::vector<double> jacobian_v_;  // jacobian_apply's input with ghosts (6 per particle)
  std::vector<double> jacobian_v2_, jacobian_s2_;  // the pair product's second vector, its s
  FusedCgKernels fused_cg_;                        // weighted_jacobian_apply and weighted_cg_update
  std::vector<double> solve_eps_, solve_previous_;  // solve_strains' guess and previous strains
  // The commit from the pass at the guess (solve_strains, ContactPass::provisional): tried
  // while steps are affine; F(x0) from that pass's stress for the solve's first residual
  // evaluation; the strains at the guess (owned and ghosts), for the correction.
  bool affine_expected_ = true;
  bool residual_at_guess_ = false;  // the next strain_residual() is at the guess, pass done
  bool commit_from_guess_ = false;  // contact_forces() finishes the provisional pass
  std::int64_t commits_from_guess_ = 0;
  std::vector<Sym3> strain_x0_;
  // The contact operator of one solve (prepare_jacobian_operator): the springs of the frozen set,
  // each owned particle's springs (CSR), and the touching walls with the deformed overlap.
  struct JacobianOperator {
    // The springs, 48 bytes each, one array per field (the product's first loop vectorises):
    // reads n and forms n n as it goes.
    struct Springs {
      std::vector<std::uint32_t> i, j;   // local indices
      std::vector<double> rho_i, rho_j;  // radii, m
      std::vector<Vec3> n;               // unit normal
      std::size_t size() const { return i.size(); }
      void clear() { i.clear(), j.clear(), rho_i.clear(), rho_j.clear(), n.clear(); }
      void push_back(std::uint32_t a, std::uint32_t b, double ra, double rb, const Vec3& normal) {
        i.push_back(a), j.push_back(b), rho_i.push_back(ra), rho_j.push_back(rb);
        n.push_back(normal);
      }
    };
    struct WallSpring {
      std::uint32_t i;  // owned particle
      double coef;      // rho_i^2 k_w / V_i, N/m^2
      double q[6];      // n n of the wall's normal
    };
    Springs springs;
    std::vector<std::uint32_t> offset;   // n_owned + 1 entries into `of`
    std::vector<std::uint32_t> of;       // spring indices of each owned particle
    std::vector<double> coef;            // (rho / V) k_n of each owned particle, N/m^3
    std::vector<double> volume;          // V of each owned particle, m^3 (the weight W)
    std::vector<double> inverse_volume;  // 1 / V, for W^-1 in the fused CG
    std::vector<double> s;               // per spring: (n n):(rho_i v_i + rho_j v_j), scratch
    std::vector<WallSpring> walls;
    std::vector<std::int32_t> spring_of_contact;  // scratch: contact -> spring (-1: none)
    // The contact set the springs are of: the rebuild, and which contacts carry a spring.
    std::int64_t rebuild = -1;
    std::vector<std::uint8_t> carries;
  } jacobian_op_;
  std::vector<std::int64_t> history_gid_;  // owned gids the history is of
  PhaseTimes times_;
};

}  // namespace ddem
