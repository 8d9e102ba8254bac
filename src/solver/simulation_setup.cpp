// Simulation set-up: the specimen, its decomposition, sets, bonds and the time step, or the
// state of a checkpoint.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "ddem/parallel/collective.hpp"
#include "ddem/solver/simulation.hpp"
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

std::vector<std::uint32_t> owned_members(const ParticleStore& p,
                                         const std::vector<std::int64_t>& ids) {
  std::vector<std::uint32_t> local;
  for (auto id : ids)
    if (const auto k = owned_index(p, id); k >= 0) local.push_back(static_cast<std::uint32_t>(k));
  return local;
}

}  // namespace

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario)
    : Simulation(comm, scenario, nullptr) {}

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario, const CheckpointData& restart)
    : Simulation(comm, scenario, &restart) {}

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario, const CheckpointData* restart)
    : comm_(comm), rank_(rank_of(comm)), size_(size_of(comm)), sc_(scenario), halo_(comm) {
  choose_scheme();
  if (restart && restart->scheme != to_string(sc_.scheme))
    throw InputError("checkpoint: written by the " + restart->scheme +
                     " scheme, the scenario asks for " + to_string(sc_.scheme));
  elasticity_ = {sc_.material.E_p, sc_.material.nu_p};
  pass_.configure(sc_.material);

  // Sets are evaluated on the positions at t = 0: the specimen's, or x0 from the checkpoint.
  const SpecimenParticles specimen = initial_specimen(restart);
  n_global_ = static_cast<std::int64_t>(specimen.size());
  rho_min_ = *std::min_element(specimen.radius.begin(), specimen.radius.end());
  rho_max_ = *std::max_element(specimen.radius.begin(), specimen.radius.end());
  skin_ = sc_.neighbor.skin * rho_min_;
  distribute(specimen, restart);
  apply_sets(specimen, restart != nullptr);
  locate_probe(specimen);
  for (const auto& w : sc_.walls) walls_.push_back({w, w.point, {}, {}, {}});
  if (restart)
    resume(*restart);
  else
    start();
}

void Simulation::choose_scheme() {
  if (sc_.scheme == Scheme::converged) {
    if (!sc_.material.deformable)
      throw InputError(sc_.file +
                       ": key 'scheme': expected 'lagged' for rigid particles "
                       "(material.deformable is false: there is nothing to converge), "
                       "got 'converged'");
    solver_ = std::make_unique<StrainSolver>(comm_, "ddem_");
  } else if (sc_.scheme != Scheme::lagged) {
    throw InputError(sc_.file + ": key 'scheme': expected 'lagged' or 'converged', got '" +
                     to_string(sc_.scheme) + "'");
  }
}

SpecimenParticles Simulation::initial_specimen(const CheckpointData* restart) const {
  // Every rank holds the full specimen (deterministic), then keeps the particles it owns.
  if (!restart) return build_specimen(sc_.specimen);
  SpecimenParticles specimen;
  specimen.x = restart->particles.x0;
  specimen.radius = restart->particles.radius;
  return specimen;
}

void Simulation::distribute(const SpecimenParticles& specimen, const CheckpointData* restart) {
  // The partition graph at the current positions (t = 0, or the checkpoint's).
  std::vector<int> owner;
  {
    ParticleStore all;
    const std::vector<Vec3>& now = restart ? restart->particles.x : specimen.x;
    for (std::size_t i = 0; i < specimen.size(); ++i)
      all.push_back(static_cast<std::int64_t>(i), now[i], specimen.radius[i], sc_.material.density);
    all.n_owned = all.size();
    std::vector<CandidatePair> graph;
    if (size_ > 1)
      graph = find_candidate_pairs(all, sc_.material.deformable ? sc_.neighbor.strain_margin : 0.0,
                                   skin_);
    owner = partition_particles(comm_, specimen.size(), graph, &rebalancer_.current());
  }
  if (restart) {
    std::vector<std::size_t> mine;
    for (std::size_t i = 0; i < specimen.size(); ++i)
      if (owner[i] == rank_) mine.push_back(i);
    p_ = restart->particles;
    p_.select(mine);  // every field exactly as written, ids ascending
  } else {
    for (std::size_t i = 0; i < specimen.size(); ++i)
      if (owner[i] == rank_)
        p_.push_back(static_cast<std::int64_t>(i), specimen.x[i], specimen.radius[i],
                     sc_.material.density);
  }
  p_.n_owned = p_.size();
}

void Simulation::apply_sets(const SpecimenParticles& specimen, bool restart) {
  const auto members = [&](const std::string& set) {
    return select_particles(find_set(sc_.sets, set, sc_.file), specimen, sc_.file);
  };
  // A restart has its constraints in the particles' fix masks and must not get its initial
  // velocities again.
  if (!restart) {
    for (const auto& c : sc_.constraints)
      for (auto k : owned_members(p_, members(c.set))) p_.fix[k] |= c.fix;
    for (const auto& iv : sc_.initial_velocities)
      for (auto k : owned_members(p_, members(iv.set))) p_.v[k] = iv.velocity;
  }
  for (const auto& l : sc_.loads) loads_.push_back({l, members(l.set), {}});
  if (!sc_.monitor.top_set.empty()) {
    top_gids_ = members(sc_.monitor.top_set);
    bottom_gids_ = members(sc_.monitor.bottom_set);
  }
  locate_sets();
}

void Simulation::locate_probe(const SpecimenParticles& specimen) {
  if (sc_.monitor.probe_gid) {
    probe_gid_ = *sc_.monitor.probe_gid;
    if (probe_gid_ >= n_global_)
      throw InputError(sc_.file + ": key 'monitor.probe.id': expected an id below " +
                       std::to_string(n_global_) + ", got " + std::to_string(probe_gid_));
  } else if (sc_.monitor.probe_position) {
    double best = std::numeric_limits<double>::max();
    for (std::size_t i = 0; i < specimen.size(); ++i) {
      const double d2 = norm2(specimen.x[i] - *sc_.monitor.probe_position);
      if (d2 < best) {
        best = d2;
        probe_gid_ = static_cast<std::int64_t>(i);
      }
    }
  }
}

void Simulation::locate_sets() {
  for (auto& l : loads_) l.local = owned_members(p_, l.gids);
  top_local_ = owned_members(p_, top_gids_);
  bottom_local_ = owned_members(p_, bottom_gids_);
}

void Simulation::start() {
  const MaterialSpec& mat = sc_.material;
  rebuild();
  check_initial_overlaps();
  if (mat.bond.enabled)
    contacts_.create_bonds(p_, mat.bond.gap_tolerance,
                           mat.bond.reference == BondReference::touching);
  rebalancer_.report(comm_, p_, contacts_, step_);
  rebalancer_.set_reference_imbalance(Rebalancer::load_imbalance(comm_, p_, contacts_));
  choose_time_step();
  compute_forces();
  monitor_.work_local = 0;  // the set-up force pass did no work
  const Diagnostics d0 = diagnostics();
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    monitor_.kinetic_local += balance_kinetic_energy(p_, i, 0.5 * dt_);
  const double kinetic = global_sum(comm_, monitor_.kinetic_local);
  monitor_.energy_initial = kinetic + d0.elastic;  // the balance's left side at t = 0, plus springs
}

void Simulation::choose_time_step() {
  dt_critical_ = estimate_critical_dt();
  if (!std::isfinite(dt_critical_) && sc_.time.dt == 0.0)
    throw InputError(sc_.file +
                     ": key 'time.dt': expected a number, got auto, but there is no "
                     "contact or wall spring at t = 0 to estimate a time step from");
  if (sc_.time.dt == 0.0) {
    dt_ = sc_.time.safety * dt_critical_;
    return;
  }
  dt_ = sc_.time.dt;
  if (dt_ > dt_critical_ && !sc_.time.force_dt) {
    std::ostringstream msg;
    msg << sc_.file << ": key 'time.dt': expected at most the critical time step " << dt_critical_
        << " s (central differences with contact damping, docs/physics.md), got " << dt_
        << " s; set time.force_dt: true to run anyway";
    throw InputError(msg.str());
  }
}

void Simulation::check_initial_overlaps() const {
  // The worst pair over all ranks (each pair judged by the owner of its `a` end).
  double worst_local = -1.0;
  std::int64_t ids[2] = {-1, -1};
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const auto i = contacts_.a[k], j = contacts_.b[k];
    if (i >= p_.n_owned) continue;
    const double overlap = (p_.radius[i] + p_.radius[j] - norm(p_.x[j] - p_.x[i])) /
                           std::min(p_.radius[i], p_.radius[j]);
    if (overlap > worst_local) {
      worst_local = overlap;
      ids[0] = p_.gid[i];
      ids[1] = p_.gid[j];
    }
  }
  const RankedValue worst = global_maxloc(comm_, worst_local);
  if (!(worst.value > sc_.specimen.max_overlap)) return;
  broadcast(comm_, ids, 2, worst.rank);
  std::ostringstream msg;
  msg << sc_.file << ": key 'specimen.max_overlap': particles " << ids[0] << " and " << ids[1]
      << " overlap by " << worst.value << " of the smaller radius at t = 0, expected at most "
      << sc_.specimen.max_overlap
      << " (duplicated particles, or radii and positions in different units?)";
  throw InputError(msg.str());
}

void Simulation::resume(const CheckpointData& ck) {
  for (const WallSpringRecord& s : ck.wall_springs)
    if (static_cast<std::size_t>(s.wall) >= walls_.size())
      throw InputError("checkpoint: a wall spring refers to wall " + std::to_string(s.wall) +
                       ", the scenario has " + std::to_string(walls_.size()) + " walls");
  time_ = ck.time;
  step_ = ck.step;
  dt_ = ck.dt;
  dt_critical_ = ck.dt_critical;
  monitor_.energy_initial = ck.energy_initial;
  monitor_.energy_input = ck.energy_input;
  rebuilds_ = ck.rebuilds;                           // the rebuild below counts as one more
  breaks_.count = rank_ == 0 ? ck.bonds_broken : 0;  // only the global sum is reported
  for (auto& w : walls_) w.point = w.spec.point + time_ * w.spec.velocity;
  // Histories with an owned end; rebuild() keeps those whose pair it finds.
  std::vector<ContactRecord> imported;
  for (const ContactRecord& c : ck.contacts)
    if (owned_index(p_, c.gid_a) >= 0 || owned_index(p_, c.gid_b) >= 0) imported.push_back(c);
  for (const WallSpringRecord& s : ck.wall_springs)
    if (owned_index(p_, s.gid) >= 0)
      walls_[static_cast<std::size_t>(s.wall)].spring[s.gid] = s.spring;
  rebuild(imported);
  rebalancer_.report(comm_, p_, contacts_, step_);
  rebalancer_.set_reference_imbalance(Rebalancer::load_imbalance(comm_, p_, contacts_));
  // As the last kick of the checkpointed step left it (the next step's stability test reads it).
  monitor_.kinetic_local = 0;
  monitor_.strain_energy_local = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    monitor_.kinetic_local += balance_kinetic_energy(p_, i, 0.5 * dt_);
    if (sc_.material.deformable)
      monitor_.strain_energy_local +=
          law::particle_strain_energy(sphere_volume(p_.radius[i]), p_.stress[i], p_.strain[i]);
  }
}

CheckpointData Simulation::checkpoint_state() const {
  CheckpointData d;
  d.step = step_;
  d.time = time_;
  d.dt = dt_;
  d.dt_critical = dt_critical_;
  d.n_particles = n_global_;
  d.scheme = to_string(sc_.scheme);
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
      d.contacts.push_back(contacts_.record(k));
  d.wall_springs = wall_spring_records(walls_);
  return d;
}

}  // namespace ddem
