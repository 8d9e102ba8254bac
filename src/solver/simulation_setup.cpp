// Simulation set-up: the specimen, its decomposition, sets, bonds and the time step, or the
// state of a checkpoint.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "ddem/parallel/cell_partition.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exchange.hpp"
#include "ddem/parallel/migration.hpp"
#include "ddem/solver/simulation.hpp"
#include "ddem/solver/start_checks.hpp"
#include "ddem/specimen/sets.hpp"
#include "ddem/specimen/specimen.hpp"

namespace ddem {

namespace {

// Local index of an owned particle by gid (owned particles are stored in ascending gid order).
std::int64_t owned_index(const ParticleStore& p, std::int64_t gid) {
  const auto end = p.gid.begin() + static_cast<std::ptrdiff_t>(p.n_owned);
  const auto it = std::lower_bound(p.gid.begin(), end, gid);
  return (it != end && *it == gid) ? it - p.gid.begin() : -1;
}

// This rank's block of ids [begin, end) of n before the partition.
std::pair<std::int64_t, std::int64_t> id_block(std::int64_t n, int rank, int size) {
  return {n * rank / size, n * (rank + 1) / size};
}

}  // namespace

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario)
    : Simulation(comm, scenario, nullptr) {}

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario, const CheckpointData& restart)
    : Simulation(comm, scenario, &restart) {}

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario, const CheckpointData* restart)
    : comm_(comm), rank_(rank_of(comm)), size_(size_of(comm)), sc_(scenario), halo_(comm) {
  choose_scheme(restart);
  if (restart) check_restart(*restart);
  elasticity_ = {sc_.material.E_p, sc_.material.nu_p};
  pass_.configure(sc_.material);

  // Each rank takes a block of ids, then the particles move to their owners. Sets are evaluated
  // on the positions at t = 0: the specimen's, or x0 from the checkpoint.
  take_slice(initial_slice(restart), restart);
  trace("block of ids");
  distribute();
  apply_sets(restart != nullptr);
  locate_probe();
  for (const auto& w : sc_.walls) walls_.push_back({w, w.point, {}, {}, {}});
  if (restart)
    resume(*restart);
  else
    start();
  trace("ghosts and contacts", contacts_.size());
}

void Simulation::choose_scheme(const CheckpointData* restart) {
  choice_.scheme = sc_.scheme;
  choice_.relaxation = sc_.lagged_relaxation;
  if (sc_.scheme == Scheme::automatic) {
    choice_.automatic = true;
    // A restart continues with the choice made at t = 0, stored as auto:<scheme>:<w>;
    // otherwise start() decides once the contacts exist.
    if (restart) apply_stored_choice(*restart);
    return;
  }
  if (sc_.scheme == Scheme::converged) {
    if (!sc_.material.deformable)
      throw InputError(sc_.where("scheme") +
                       ": key 'scheme': expected 'lagged' for rigid particles "
                       "(material.deformable is false: there is nothing to converge), "
                       "got 'converged'");
    make_converged_solver();
  } else if (sc_.scheme != Scheme::lagged) {
    throw InputError(sc_.where("scheme") +
                     ": key 'scheme': expected 'lagged', 'converged' or 'auto', got '" +
                     to_string(sc_.scheme) + "'");
  }
}

void Simulation::make_converged_solver() {
  const JacobianMode mode = sc_.converged_jacobian == ConvergedJacobian::assembled
                                ? JacobianMode::assembled
                            : sc_.converged_jacobian == ConvergedJacobian::contact_operator
                                ? JacobianMode::contact_operator
                                : JacobianMode::matrix_free;
  solver_ = std::make_unique<StrainSolver>(comm_, "ddem_", mode, sc_.converged_tolerance);
}

std::string Simulation::scheme_tag() const {
  if (!choice_.automatic) return to_string(sc_.scheme);
  char w[40];
  std::snprintf(w, sizeof w, "%.17g", choice_.relaxation);
  return "auto:" + to_string(choice_.scheme) + ":" + w;
}

void Simulation::apply_stored_choice(const CheckpointData& ck) {
  const std::string& tag = ck.scheme;
  const auto second = tag.find(':', 5);
  const std::string chosen = second == std::string::npos ? "" : tag.substr(5, second - 5);
  char* end = nullptr;
  const double w = second == std::string::npos ? 0 : std::strtod(tag.c_str() + second + 1, &end);
  const bool ok = tag.rfind("auto:", 0) == 0 && (chosen == "lagged" || chosen == "converged") &&
                  end && *end == '\0' && w > 0 && w <= 1;
  if (!ok)
    throw InputError("checkpoint: written by the " + tag +
                     " scheme, the scenario asks for auto (auto chooses once, at t = 0: a "
                     "restart continues that choice, or sets scheme lagged or converged)");
  choice_.scheme = chosen == "lagged" ? Scheme::lagged : Scheme::converged;
  choice_.relaxation = w;
  choice_.reason = "chosen at t = 0 by the run that wrote the checkpoint";
  sc_.lagged_relaxation = w;
  if (choice_.scheme == Scheme::converged) make_converged_solver();
}

void Simulation::check_restart(const CheckpointData& ck) {
  // The lagged and the converged scheme go on from the same state, so a restart may set another
  // (`auto` continues the choice stored in the checkpoint: apply_stored_choice).
  if (ck.scheme != scheme_tag()) {
    choice_.switched_from = ck.scheme;
    choice_.switched_at_step = ck.step;
  }
  // The stored scenario must describe the stored state (a checksum catches edits; this catches
  // a scenario and a state that were put together).
  if (sc_.specimen.lattice && lattice_size(*sc_.specimen.lattice) != ck.n_particles)
    throw InputError(sc_.where("specimen.lattice") + ": key 'specimen.lattice': the lattice has " +
                     std::to_string(lattice_size(*sc_.specimen.lattice)) +
                     " particles, the checkpoint holds " + std::to_string(ck.n_particles) +
                     ": the stored scenario does not match the stored state");
}

SpecimenSlice Simulation::initial_slice(const CheckpointData* restart) const {
  SpecimenSlice slice;
  if (restart) {  // the particles come from the checkpoint (take_slice)
    slice.n_global = restart->n_particles;
    return slice;
  }
  try {
    return build_specimen_slice(comm_, sc_.specimen);
  } catch (const InputError& e) {
    if (sc_.specimen.file.empty()) throw;  // the parser's keys, named already
    // A particle file's problem, from the key that named the file.
    throw InputError(sc_.where("specimen.file") + ": key 'specimen.file': " + e.what());
  }
}

void Simulation::take_slice(const SpecimenSlice& slice, const CheckpointData* restart) {
  n_global_ = slice.n_global;
  if (restart) {
    // Our block of ids, every field exactly as written, ids ascending: from a block read by
    // read_checkpoint_slice on this communicator, or cut from a whole checkpoint.
    const auto [begin, end] = id_block(n_global_, rank_, size_);
    const ParticleStore& ck = restart->particles;
    if (restart->first_id == begin && ck.size() == static_cast<std::size_t>(end - begin)) {
      p_ = ck;
    } else if (restart->first_id == 0 && ck.size() == static_cast<std::size_t>(n_global_)) {
      std::vector<std::size_t> mine(static_cast<std::size_t>(end - begin));
      for (std::size_t k = 0; k < mine.size(); ++k) mine[k] = static_cast<std::size_t>(begin) + k;
      p_ = ck;
      p_.select(mine);
    } else {
      throw std::logic_error("checkpoint data read on another communicator");
    }
  } else {
    p_.reserve(slice.size());
    p_.resize(slice.size());
    for (std::size_t i = 0; i < slice.size(); ++i)
      p_.set_at_rest(i, slice.id[i], slice.x[i], slice.radius[i], sc_.material.density);
  }
  p_.n_owned = p_.size();
  double extremes[2] = {std::numeric_limits<double>::lowest(),
                        std::numeric_limits<double>::lowest()};  // max radius, -min radius
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    extremes[0] = std::max(extremes[0], p_.radius[i]);
    extremes[1] = std::max(extremes[1], -p_.radius[i]);
  }
  global_max_in_place(comm_, extremes, 2);
  rho_max_ = extremes[0];
  rho_min_ = -extremes[1];
  skin_ = sc_.neighbor.skin * rho_min_;
  // Bonds are made among the candidate pairs only, and the ghost layer, as deep as the search
  // distance, must hold every bonded partner: the search distance (rho_i + rho_j)(1 + margin) +
  // skin has to reach every gap up to gap_tolerance (rho_i + rho_j) / 2, the widest at the two
  // largest radii. A tolerance beyond the skin (second neighbours, wide gaps in a polydisperse
  // packing) raises the skin, said at the start of the run, instead of leaving those pairs
  // unbonded.
  if (sc_.material.bond.enabled) {
    const double margin = sc_.material.deformable ? sc_.neighbor.strain_margin : 0.0;
    const double reach = rho_max_ * (sc_.material.bond.gap_tolerance - 2 * margin);
    if (reach >= skin_) skin_ = reach * (1 + 1e-6);
  }
}

void Simulation::distribute() {
  // Cells along a space-filling curve first, then METIS on the cell graph of the candidate
  // pairs at the current positions (t = 0, or the checkpoint's). One rank: nothing to do.
  if (size_ == 1) {
    rebalancer_.current() = {0, {n_global_}, {}, 1.0};
    return;
  }
  const CellGrid grid = make_cell_grid(comm_, p_, n_global_);
  migrate_particles(comm_, p_, curve_destinations(comm_, p_, grid));
  trace("curve cells");
  const double margin = sc_.material.deformable ? sc_.neighbor.strain_margin : 0.0;
  halo_.build(p_, ghost_range(margin));
  const std::vector<CandidatePair> pairs = candidate_pairs(margin);
  trace("curve cells with ghosts", pairs.size());
  const std::vector<int> dest =
      cell_graph_destinations(comm_, p_, pairs, grid, size_, &rebalancer_.current(), &halo_);
  p_.truncate_to_owned();
  migrate_particles(comm_, p_, dest);
  trace("cell-graph partition");
}

void Simulation::apply_sets(bool restart) {
  const auto resolve = [&](const std::string& set) {
    return resolve_set(comm_, find_set(sc_.sets, set, sc_.where), p_, n_global_, rho_min_,
                       sc_.where);
  };
  // A restart has its constraints in the particles' fix masks and must not get its initial
  // velocities again.
  if (!restart) {
    for (const auto& c : sc_.constraints)
      for (auto k : owned_members(resolve(c.set), p_)) p_.fix[k] |= c.fix;
    for (const auto& iv : sc_.initial_velocities)
      for (auto k : owned_members(resolve(iv.set), p_)) p_.v[k] = iv.velocity;
  }
  for (const auto& l : sc_.loads) loads_.push_back({l, resolve(l.set), {}});
  if (!sc_.monitor.top_set.empty()) {
    top_set_ = resolve(sc_.monitor.top_set);
    bottom_set_ = resolve(sc_.monitor.bottom_set);
  }
  locate_sets();
}

void Simulation::locate_probe() {
  if (sc_.monitor.probe_gid) {
    probe_gid_ = *sc_.monitor.probe_gid;
    if (probe_gid_ >= n_global_)
      throw InputError(sc_.where("monitor.probe.id") +
                       ": key 'monitor.probe.id': expected an id below " +
                       std::to_string(n_global_) + ", got " + std::to_string(probe_gid_));
  } else if (sc_.monitor.probe_position) {
    // The particle nearest at t = 0, the lowest id among equals: each rank's best, then the
    // best of those.
    struct Best {
      double d2;
      std::int64_t gid;
    } best{std::numeric_limits<double>::max(), -1};
    for (std::size_t i = 0; i < p_.n_owned; ++i) {
      const double d2 = norm2(p_.x0[i] - *sc_.monitor.probe_position);
      if (d2 < best.d2) best = {d2, p_.gid[i]};
    }
    for (const Best& b : all_gather_equal(comm_, std::vector<Best>{best}))
      if (b.gid >= 0 && (b.d2 < best.d2 || (b.d2 == best.d2 && (best.gid < 0 || b.gid < best.gid))))
        best = b;
    probe_gid_ = best.gid;
  }
}

void Simulation::locate_sets() {
  for (auto& l : loads_) l.local = owned_members(l.set, p_);
  if (top_set_) top_local_ = owned_members(*top_set_, p_);
  if (bottom_set_) bottom_local_ = owned_members(*bottom_set_, p_);
}

void Simulation::start() {
  const MaterialSpec& mat = sc_.material;
  rebuild({});
  check_initial_overlaps();
  if (mat.bond.enabled)
    contacts_.create_bonds(p_, mat.bond.gap_tolerance,
                           mat.bond.reference == BondReference::touching);
  rebalancer_.report(comm_, p_, contacts_, step_);
  rebalancer_.set_reference_imbalance(Rebalancer::load_imbalance(comm_, p_, contacts_));
  choose_time_step();
  if (choice_.automatic) choose_scheme_automatically();
  compute_forces();
  monitor_.work_local = 0;  // the set-up force pass did no work
  const Diagnostics d0 = diagnostics();
  monitor_.kinetic_local += balance_kinetic_energy(p_, 0.5 * dt_);
  const double kinetic = global_sum(comm_, monitor_.kinetic_local);
  monitor_.energy_initial = kinetic + d0.elastic;  // the balance's left side at t = 0, plus springs
}

void Simulation::choose_time_step() {
  dt_critical_ = estimate_critical_dt();
  dt_ = run_time_step(sc_, dt_critical_);  // start_checks.hpp, the fuzzer's check too
}

void Simulation::check_initial_overlaps() const {
  // The worst pair over all ranks (each pair judged by the owner of its `a` end).
  WorstOverlap worst = worst_initial_overlap(p_, contacts_.a, contacts_.b);
  const RankedValue global = global_maxloc(comm_, worst.value);
  if (!(global.value > sc_.specimen.max_overlap)) return;
  std::int64_t ids[2] = {worst.gid_a, worst.gid_b};
  broadcast(comm_, ids, 2, global.rank);
  check_initial_overlap(sc_, {global.value, ids[0], ids[1]});
}

TravellingHistories Simulation::restart_histories(const CheckpointData& ck) const {
  // The histories of our block's ids go to the particles' owners after the partition.
  const IdBlocks blocks{n_global_, size_};
  const std::int64_t begin = blocks.begin(rank_), end = blocks.end(rank_);
  const auto in_block = [&](std::int64_t gid) { return gid >= begin && gid < end; };
  TravellingHistories held;
  for (const ContactRecord& c : ck.contacts)
    if (in_block(c.gid_a) || in_block(c.gid_b)) held.contacts.push_back(c);
  for (const WallSpringRecord& s : ck.wall_springs)
    if (in_block(s.gid)) held.wall_springs.push_back(s);
  TravellingHistories mine = route_to_owners(comm_, p_, blocks, held);
  std::string error;
  for (const WallSpringRecord& s : mine.wall_springs)
    if (error.empty() && static_cast<std::size_t>(s.wall) >= walls_.size())
      error = "checkpoint: a wall spring refers to wall " + std::to_string(s.wall) +
              ", the scenario has " + std::to_string(walls_.size()) + " walls";
  if (std::string first = first_error(comm_, error); !first.empty()) throw InputError(first);
  return mine;
}

void Simulation::resume(const CheckpointData& ck) {
  const TravellingHistories mine = restart_histories(ck);
  time_ = ck.time;
  step_ = ck.step;
  dt_ = ck.dt;
  dt_critical_ = ck.dt_critical;
  monitor_.energy_initial = ck.energy_initial;
  monitor_.energy_input = ck.energy_input;
  rebuilds_ = ck.rebuilds;                           // the rebuild below counts as one more
  breaks_.count = rank_ == 0 ? ck.bonds_broken : 0;  // only the global sum is reported
  for (auto& w : walls_) w.point = w.spec.point + time_ * w.spec.velocity;
  // Histories with an owned end (sorted by key); rebuild() keeps those whose pair it finds.
  for (const WallSpringRecord& s : mine.wall_springs)
    if (owned_index(p_, s.gid) >= 0)
      walls_[static_cast<std::size_t>(s.wall)].spring[s.gid] = s.spring;
  rebuild(mine.contacts);
  rebalancer_.report(comm_, p_, contacts_, step_);
  rebalancer_.set_reference_imbalance(Rebalancer::load_imbalance(comm_, p_, contacts_));
  // As the last kick of the checkpointed step left it (the next step's stability test reads it).
  monitor_.kinetic_local = balance_kinetic_energy(p_, 0.5 * dt_);
  monitor_.strain_energy_local = 0;
  if (sc_.material.deformable)
    for (std::size_t i = 0; i < p_.n_owned; ++i)
      monitor_.strain_energy_local +=
          law::particle_strain_energy(sphere_volume(p_.radius[i]), p_.stress[i], p_.strain[i]);
}

CheckpointData Simulation::checkpoint_state() const {
  require_complete_step("checkpoint_state");
  CheckpointData d;
  d.step = step_;
  d.time = time_;
  d.dt = dt_;
  d.dt_critical = dt_critical_;
  d.n_particles = n_global_;
  d.scheme = scheme_tag();
  // Global sums: bonds broken, and the work not yet folded in by a step's reduction (added the
  // way the next step would add it, so the budget continues exactly).
  double sums[2] = {static_cast<double>(breaks_.count), monitor_.work_local};
  global_sum_in_place(comm_, sums, 2);
  d.bonds_broken = static_cast<std::int64_t>(sums[0]);
  d.rebuilds = rebuilds_;
  d.energy_initial = monitor_.energy_initial;
  d.energy_input = monitor_.energy_input + sums[1];
  d.scenario_yaml = sc_.resolved_yaml;
  d.particles = p_;
  d.particles.truncate_to_owned();
  // Each pair once: on the rank owning its `a` end, which holds all of that particle's pairs.
  for (std::size_t k = 0; k < contacts_.size(); ++k)
    if (contacts_.a[k] < p_.n_owned && contacts_.has_history(k))
      d.contacts.push_back(contacts_.record(p_, k));
  d.wall_springs = wall_spring_records(walls_);
  return d;
}

}  // namespace ddem
