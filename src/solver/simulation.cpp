#include "ddem/solver/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <sstream>

#include "ddem/specimen/sets.hpp"
#include "ddem/io/checkpoint.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/solver/strain_solver.hpp"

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

class ScopedTimer {
 public:
  explicit ScopedTimer(double& sink) : sink_(sink), start_(MPI_Wtime()) {}
  ~ScopedTimer() { sink_ += MPI_Wtime() - start_; }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  double& sink_;
  double start_;
};

}  // namespace

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario)
    : Simulation(comm, scenario, nullptr) {}

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario, const CheckpointData& restart)
    : Simulation(comm, scenario, &restart) {}

Simulation::Simulation(MPI_Comm comm, const Scenario& scenario, const CheckpointData* restart)
    : comm_(comm), sc_(scenario), halo_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
  const MaterialSpec& mat = sc_.material;
  if (sc_.scheme == Scheme::converged) {
    if (!mat.deformable)
      throw InputError(sc_.file +
                       ": key 'scheme': expected 'lagged' for rigid particles "
                       "(material.deformable is false: there is nothing to converge), "
                       "got 'converged'");
    solver_ = std::make_unique<StrainSolver>(comm_, "ddem_");
  } else if (sc_.scheme != Scheme::lagged) {
    throw InputError(sc_.file + ": key 'scheme': expected 'lagged' or 'converged', got '" +
                     to_string(sc_.scheme) + "'");
  }
  elasticity_ = {mat.E_p, mat.nu_p};
  strength_ = {mat.bond.normal_strength, mat.bond.shear_strength};

  // Every rank holds the full specimen (deterministic), then keeps the particles it owns. Sets
  // are evaluated on the positions at t = 0: the specimen's, or x0 from the checkpoint.
  SpecimenParticles specimen;
  if (restart) {
    if (restart->scheme != to_string(sc_.scheme))
      throw InputError("checkpoint: written by the " + restart->scheme +
                       " scheme, the scenario asks for " + to_string(sc_.scheme));
    specimen.x = restart->particles.x0;
    specimen.radius = restart->particles.radius;
  } else {
    specimen = build_specimen(sc_.specimen);
  }
  n_global_ = static_cast<std::int64_t>(specimen.size());
  rho_min_ = *std::min_element(specimen.radius.begin(), specimen.radius.end());
  rho_max_ = *std::max_element(specimen.radius.begin(), specimen.radius.end());
  skin_ = sc_.neighbor.skin * rho_min_;

  std::vector<int> owner(specimen.size(), 0);
  {
    // The partition graph at the current positions (t = 0, or the checkpoint's).
    ParticleStore all;
    const std::vector<Vec3>& now = restart ? restart->particles.x : specimen.x;
    for (std::size_t i = 0; i < specimen.size(); ++i)
      all.push_back(static_cast<std::int64_t>(i), now[i], specimen.radius[i], mat.density);
    all.n_owned = all.size();
    std::vector<CandidatePair> graph;
    if (size_ > 1)
      graph = find_candidate_pairs(all, mat.deformable ? sc_.neighbor.strain_margin : 0.0, skin_);
    owner = partition_particles(comm_, specimen.size(), graph, &partition_);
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
        p_.push_back(static_cast<std::int64_t>(i), specimen.x[i], specimen.radius[i], mat.density);
  }
  p_.n_owned = p_.size();

  // Boundary conditions, loads and monitors, from sets evaluated at t = 0. A restart has its
  // constraints in the particles' fix masks and must not get its initial velocities again.
  if (!restart) {
    for (const auto& c : sc_.constraints) {
      const auto ids = select_particles(find_set(sc_.sets, c.set, sc_.file), specimen, sc_.file);
      for (auto k : owned_members(p_, ids)) p_.fix[k] |= c.fix;
    }
    for (const auto& iv : sc_.initial_velocities) {
      const auto ids = select_particles(find_set(sc_.sets, iv.set, sc_.file), specimen, sc_.file);
      for (auto k : owned_members(p_, ids)) p_.v[k] = iv.velocity;
    }
  }
  for (const auto& l : sc_.loads)
    loads_.push_back(
        {l, select_particles(find_set(sc_.sets, l.set, sc_.file), specimen, sc_.file), {}});
  if (!sc_.monitor.top_set.empty()) {
    top_gids_ =
        select_particles(find_set(sc_.sets, sc_.monitor.top_set, sc_.file), specimen, sc_.file);
    bottom_gids_ =
        select_particles(find_set(sc_.sets, sc_.monitor.bottom_set, sc_.file), specimen, sc_.file);
  }
  locate_sets();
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
  for (const auto& w : sc_.walls) walls_.push_back({w, w.point, {}, {}, {}});

  if (restart) {
    resume(*restart);
    return;
  }
  rebuild();
  check_initial_overlaps();
  if (mat.bond.enabled)
    contacts_.create_bonds(p_, mat.bond.gap_tolerance,
                           mat.bond.reference == BondReference::touching);
  report_partition();
  imbalance_after_partition_ = load_imbalance();

  dt_critical_ = estimate_critical_dt();
  if (!std::isfinite(dt_critical_) && sc_.time.dt == 0.0)
    throw InputError(sc_.file +
                     ": key 'time.dt': expected a number, got auto, but there is no "
                     "contact or wall spring at t = 0 to estimate a time step from");
  if (sc_.time.dt == 0.0) {
    dt_ = sc_.time.safety * dt_critical_;
  } else {
    dt_ = sc_.time.dt;
    if (dt_ > dt_critical_ && !sc_.time.force_dt) {
      std::ostringstream msg;
      msg << sc_.file << ": key 'time.dt': expected at most the critical time step " << dt_critical_
          << " s (central differences with contact damping, PHYSICS.md), got " << dt_
          << " s; set time.force_dt: true to run anyway";
      throw InputError(msg.str());
    }
  }
  compute_forces();
  work_local_ = 0;  // the set-up force pass did no work
  const Diagnostics d0 = diagnostics();
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    kinetic_local_ += balance_kinetic_energy(i, 0.5 * dt_);
  double kinetic = 0;
  MPI_Allreduce(&kinetic_local_, &kinetic, 1, MPI_DOUBLE, MPI_SUM, comm_);
  energy_initial_ = kinetic + d0.elastic;  // the balance's left side at t = 0, plus the springs
}

void Simulation::check_initial_overlaps() const {
  // The worst pair over all ranks (each pair judged by the owner of its `a` end).
  struct {
    double overlap;
    int rank;
  } local{-1.0, rank_}, worst{-1.0, 0};
  std::int64_t ids[2] = {-1, -1};
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const auto i = contacts_.a[k], j = contacts_.b[k];
    if (i >= p_.n_owned) continue;
    const double overlap = (p_.radius[i] + p_.radius[j] - norm(p_.x[j] - p_.x[i])) /
                           std::min(p_.radius[i], p_.radius[j]);
    if (overlap > local.overlap) {
      local.overlap = overlap;
      ids[0] = p_.gid[i];
      ids[1] = p_.gid[j];
    }
  }
  MPI_Allreduce(&local, &worst, 1, MPI_DOUBLE_INT, MPI_MAXLOC, comm_);
  if (!(worst.overlap > sc_.specimen.max_overlap)) return;
  MPI_Bcast(ids, 2, MPI_INT64_T, worst.rank, comm_);
  std::ostringstream msg;
  msg << sc_.file << ": key 'specimen.max_overlap': particles " << ids[0] << " and " << ids[1]
      << " overlap by " << worst.overlap << " of the smaller radius at t = 0, expected at most "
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
  energy_initial_ = ck.energy_initial;
  energy_input_ = ck.energy_input;
  rebuilds_ = ck.rebuilds;                           // the rebuild below counts as one more
  broken_local_ = rank_ == 0 ? ck.bonds_broken : 0;  // only the global sum is reported
  for (auto& w : walls_) w.point = w.spec.point + time_ * w.spec.velocity;
  // Histories with an owned end; rebuild() keeps those whose pair it finds.
  std::vector<ContactRecord> imported;
  for (const ContactRecord& c : ck.contacts)
    if (owned_index(p_, c.gid_a) >= 0 || owned_index(p_, c.gid_b) >= 0) imported.push_back(c);
  for (const WallSpringRecord& s : ck.wall_springs)
    if (owned_index(p_, s.gid) >= 0)
      walls_[static_cast<std::size_t>(s.wall)].spring[s.gid] = s.spring;
  rebuild(imported);
  report_partition();
  imbalance_after_partition_ = load_imbalance();
  // As the last kick of the checkpointed step left it (the next step's stability test reads it).
  kinetic_local_ = 0;
  strain_energy_local_ = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    kinetic_local_ += balance_kinetic_energy(i, 0.5 * dt_);
    if (sc_.material.deformable)
      strain_energy_local_ +=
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
  double local[2] = {static_cast<double>(broken_local_), work_local_}, global[2];
  MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_SUM, comm_);
  d.bonds_broken = static_cast<std::int64_t>(global[0]);
  d.rebuilds = rebuilds_;
  d.energy_initial = energy_initial_;
  d.energy_input = energy_input_ + global[1];
  d.scenario_yaml = sc_.resolved_yaml;
  d.particles = p_;
  d.particles.truncate_to_owned();
  // Each pair once: on the rank owning its `a` end, which holds all of that particle's pairs.
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    if (contacts_.a[k] >= p_.n_owned) continue;
    if (contacts_.state[k] == BondState::none && contacts_.f_te[k] == Vec3{}) continue;
    d.contacts.push_back({contacts_.gid_a[k], contacts_.gid_b[k], contacts_.state[k],
                          contacts_.d0[k], contacts_.f_te[k]});
  }
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    std::vector<std::int64_t> ids;
    for (const auto& [gid, spring] : walls_[w].spring) ids.push_back(gid);
    std::sort(ids.begin(), ids.end());  // unordered_map order is not reproducible
    for (auto gid : ids)
      d.wall_springs.push_back({static_cast<std::int32_t>(w), gid, walls_[w].spring.at(gid)});
  }
  return d;
}

double Simulation::ghost_range(double strain_margin) const {
  return search_distance(rho_max_, rho_max_, strain_margin, skin_);
}

void Simulation::rebuild(const std::vector<ContactRecord>& imported) {
  double margin = 0;
  if (sc_.material.deformable) {
    double eps = 0;
    for (std::size_t i = 0; i < p_.n_owned; ++i) eps = std::max(eps, frobenius(p_.strain[i]));
    double global = eps;
    MPI_Allreduce(&eps, &global, 1, MPI_DOUBLE, MPI_MAX, comm_);
    // Headroom so that a slowly growing strain does not force a rebuild every step.
    margin = std::max(sc_.neighbor.strain_margin, 1.5 * global);
  }
  halo_.build(p_, ghost_range(margin));
  contacts_.rebuild(p_, find_candidate_pairs(p_, margin, skin_), imported);
  tracker_.record(p_, skin_, margin);
  contact_normal_.assign(contacts_.size(), Vec3{});
  // Damping coefficients depend only on the pair's masses: computed once per rebuild.
  contact_cn_.resize(contacts_.size());
  contact_ct_.resize(contacts_.size());
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const law::ContactParams prm = pair_params(contacts_.a[k], contacts_.b[k]);
    contact_cn_[k] = prm.cn;
    contact_ct_[k] = prm.ct;
  }
  ++rebuilds_;
}

void Simulation::rebuild_if_needed() {
  // One small reduction per step: list staleness, the previous step's speed flag, kinetic energy
  // and external work, and the run-control requests posted since the last step.
  const double motion_limit = sc_.instability.max_step_motion * rho_min_;
  double local[6] = {tracker_.stale(p_) ? 1.0 : 0.0,
                     max_speed_local_ * dt_ <= motion_limit ? 0.0 : 1.0,  // also catches NaN
                     kinetic_local_ + strain_energy_local_,
                     work_local_,
                     (posted_ & request_stop) ? 1.0 : 0.0,
                     (posted_ & request_checkpoint) ? 1.0 : 0.0};
  double global[6];
  if (size_ > 1)
    MPI_Allreduce(local, global, 6, MPI_DOUBLE, MPI_SUM, comm_);
  else
    std::copy(local, local + 6, global);
  posted_ = 0;
  work_local_ = 0;
  energy_input_ += global[3];
  requests_ = (global[4] > 0 ? request_stop : 0u) | (global[5] > 0 ? request_checkpoint : 0u);
  if (!assess_stability(global[2], global[1] > 0)) return;
  const bool periodic = sc_.partition.enabled && sc_.partition.every > 0 && size_ > 1 &&
                        (step_ + 1) % sc_.partition.every == 0;
  if (periodic) {
    repartition();  // rebuilds as well
  } else if (global[0] > 0) {
    rebuild();
    maybe_repartition();
  }
}

void Simulation::maybe_repartition() {
  if (!sc_.partition.enabled || size_ == 1) return;
  const double imbalance = load_imbalance();
  // Repartition only if it can help: METIS itself leaves a few percent, so a threshold below
  // what the last partition achieved would trigger at every rebuild.
  if (imbalance > sc_.partition.imbalance_threshold &&
      imbalance > 1.05 * imbalance_after_partition_)
    repartition();
}

double Simulation::load_imbalance() const {
  double work = static_cast<double>(p_.n_owned) + static_cast<double>(contacts_.adj_contact.size());
  double sum = 0, max = 0;
  MPI_Allreduce(&work, &sum, 1, MPI_DOUBLE, MPI_SUM, comm_);
  MPI_Allreduce(&work, &max, 1, MPI_DOUBLE, MPI_MAX, comm_);
  const double mean = sum / size_;
  return mean > 0 ? max / mean : 1.0;
}

void Simulation::locate_sets() {
  for (auto& l : loads_) l.local = owned_members(p_, l.gids);
  top_local_ = owned_members(p_, top_gids_);
  bottom_local_ = owned_members(p_, bottom_gids_);
}

void Simulation::report_partition() {
  std::int64_t counts[2] = {static_cast<std::int64_t>(p_.n_owned),
                            static_cast<std::int64_t>(p_.n_ghost())};
  std::vector<std::int64_t> all(2 * size_);
  MPI_Allgather(counts, 2, MPI_INT64_T, all.data(), 2, MPI_INT64_T, comm_);
  partition_.owned_per_rank.resize(size_);
  partition_.ghost_per_rank.resize(size_);
  for (int r = 0; r < size_; ++r) {
    partition_.owned_per_rank[r] = all[2 * r];
    partition_.ghost_per_rank[r] = all[2 * r + 1];
  }
  partition_.imbalance = load_imbalance();
  partition_history_.push_back({step_, partition_});
}

void Simulation::repartition() {
  // The interaction graph, gathered on every rank: vertices are particles (weight: candidate
  // contacts + 1), edges the candidate pairs, each counted by the owner of its `a` end.
  std::vector<std::int64_t> edges;
  for (std::size_t k = 0; k < contacts_.size(); ++k)
    if (contacts_.a[k] < p_.n_owned) {
      edges.push_back(contacts_.gid_a[k]);
      edges.push_back(contacts_.gid_b[k]);
    }
  int n_local = static_cast<int>(edges.size());
  std::vector<int> counts(size_), displs(size_, 0);
  MPI_Allgather(&n_local, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_);
  for (int r = 1; r < size_; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<std::int64_t> all(static_cast<std::size_t>(displs[size_ - 1] + counts[size_ - 1]));
  MPI_Allgatherv(edges.data(), n_local, MPI_INT64_T, all.data(), counts.data(), displs.data(),
                 MPI_INT64_T, comm_);
  std::vector<CandidatePair> graph(all.size() / 2);
  for (std::size_t e = 0; e < graph.size(); ++e)
    graph[e] = {static_cast<std::uint32_t>(all[2 * e]), static_cast<std::uint32_t>(all[2 * e + 1])};
  // Canonical edge order, so that METIS sees the same graph whatever the decomposition.
  std::sort(graph.begin(), graph.end(), [](const CandidatePair& l, const CandidatePair& r) {
    return l.a != r.a ? l.a < r.a : l.b < r.b;
  });
  const std::vector<int> owner =
      partition_particles(comm_, static_cast<std::size_t>(n_global_), graph, &partition_);
  migrate(owner);
  imbalance_after_partition_ = partition_history_.back().second.imbalance;
}

void Simulation::migrate(const std::vector<int>& new_owner) {
  // Per destination: particles (kParticleDoubles each), then the histories of their contacts
  // (7 doubles), then their wall springs (5 doubles), after a 3-double header of counts.
  constexpr int kParticleDoubles = 43;  // 7 scalars, 6 vectors, 3 tensors
  const auto bits = [](std::int64_t g) {
    double d;
    std::memcpy(&d, &g, sizeof d);
    return d;
  };
  const auto unbits = [](double d) {
    std::int64_t g;
    std::memcpy(&g, &d, sizeof g);
    return g;
  };
  std::vector<std::vector<double>> out(size_);
  std::vector<std::vector<std::uint32_t>> leaving(size_);
  std::vector<std::uint8_t> stays(p_.n_owned, 1);
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const int to = new_owner[static_cast<std::size_t>(p_.gid[i])];
    if (to == rank_) continue;
    stays[i] = 0;
    leaving[to].push_back(static_cast<std::uint32_t>(i));
  }
  for (int r = 0; r < size_; ++r) {
    if (leaving[r].empty()) continue;
    std::vector<double>& buf = out[r];
    std::vector<double> contacts, springs;
    buf.assign(3, 0.0);
    for (auto i : leaving[r]) {
      const Vec3* vecs[] = {&p_.x0[i], &p_.x[i], &p_.v[i], &p_.w[i], &p_.force[i], &p_.torque[i]};
      const Sym3* syms[] = {&p_.strain[i], &p_.deformation[i], &p_.stress[i]};
      buf.insert(buf.end(), {bits(p_.gid[i]), p_.radius[i], p_.mass[i], p_.inertia[i],
                             static_cast<double>(p_.fix[i]), static_cast<double>(p_.n_contacts[i]),
                             static_cast<double>(p_.n_broken[i])});
      for (const Vec3* v : vecs) buf.insert(buf.end(), {v->x, v->y, v->z});
      for (const Sym3* s : syms) buf.insert(buf.end(), {s->xx, s->yy, s->zz, s->xy, s->yz, s->xz});
      for (auto e = contacts_.adj_offset[i]; e < contacts_.adj_offset[i + 1]; ++e) {
        const auto k = contacts_.adj_contact[e];
        if (contacts_.state[k] == BondState::none && contacts_.f_te[k] == Vec3{}) continue;
        contacts.insert(contacts.end(),
                        {bits(contacts_.gid_a[k]), bits(contacts_.gid_b[k]),
                         static_cast<double>(contacts_.state[k]), contacts_.d0[k],
                         contacts_.f_te[k].x, contacts_.f_te[k].y, contacts_.f_te[k].z});
      }
      for (std::size_t w = 0; w < walls_.size(); ++w) {
        const auto it = walls_[w].spring.find(p_.gid[i]);
        if (it == walls_[w].spring.end()) continue;
        springs.insert(springs.end(), {static_cast<double>(w), bits(p_.gid[i]), it->second.x,
                                       it->second.y, it->second.z});
        walls_[w].spring.erase(it);
      }
    }
    buf[0] = static_cast<double>(leaving[r].size());
    buf[1] = static_cast<double>(contacts.size() / 7);
    buf[2] = static_cast<double>(springs.size() / 5);
    buf.insert(buf.end(), contacts.begin(), contacts.end());
    buf.insert(buf.end(), springs.begin(), springs.end());
  }

  // Exchange (sizes first; this runs only at repartitioning).
  std::vector<int> send_n(size_), recv_n(size_);
  for (int r = 0; r < size_; ++r) send_n[r] = static_cast<int>(out[r].size());
  MPI_Alltoall(send_n.data(), 1, MPI_INT, recv_n.data(), 1, MPI_INT, comm_);
  std::vector<std::vector<double>> in(size_);
  std::vector<MPI_Request> req;
  for (int r = 0; r < size_; ++r) {
    if (recv_n[r] > 0) {
      in[r].resize(recv_n[r]);
      req.emplace_back();
      MPI_Irecv(in[r].data(), recv_n[r], MPI_DOUBLE, r, 104, comm_, &req.back());
    }
    if (send_n[r] > 0) {
      req.emplace_back();
      MPI_Isend(out[r].data(), send_n[r], MPI_DOUBLE, r, 104, comm_, &req.back());
    }
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);

  // Keep the staying particles, append the arrivals, restore ascending gid order.
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    if (stays[i]) keep.push_back(i);
  p_.truncate_to_owned();
  p_.select(keep);
  std::vector<ContactRecord> imported;
  for (int r = 0; r < size_; ++r) {
    if (in[r].empty()) continue;
    const double* d = in[r].data();
    const std::size_t np = static_cast<std::size_t>(d[0]), nc = static_cast<std::size_t>(d[1]),
                      ns = static_cast<std::size_t>(d[2]);
    d += 3;
    for (std::size_t q = 0; q < np; ++q, d += kParticleDoubles) {
      const std::size_t k = p_.size();
      p_.resize(k + 1);
      p_.gid[k] = unbits(d[0]);
      p_.radius[k] = d[1];
      p_.mass[k] = d[2];
      p_.inertia[k] = d[3];
      p_.fix[k] = static_cast<std::uint8_t>(d[4]);
      p_.n_contacts[k] = static_cast<std::int32_t>(d[5]);
      p_.n_broken[k] = static_cast<std::int32_t>(d[6]);
      Vec3* vecs[] = {&p_.x0[k], &p_.x[k], &p_.v[k], &p_.w[k], &p_.force[k], &p_.torque[k]};
      const double* v = d + 7;
      for (Vec3* x : vecs) {
        *x = {v[0], v[1], v[2]};
        v += 3;
      }
      Sym3* syms[] = {&p_.strain[k], &p_.deformation[k], &p_.stress[k]};
      for (Sym3* s : syms) {
        *s = {v[0], v[1], v[2], v[3], v[4], v[5]};
        v += 6;
      }
    }
    for (std::size_t q = 0; q < nc; ++q, d += 7)
      imported.push_back({unbits(d[0]),
                          unbits(d[1]),
                          static_cast<BondState>(d[2]),
                          d[3],
                          {d[4], d[5], d[6]}});
    for (std::size_t q = 0; q < ns; ++q, d += 5)
      walls_[static_cast<std::size_t>(d[0])].spring[unbits(d[1])] = {d[2], d[3], d[4]};
  }
  p_.n_owned = p_.size();
  std::vector<std::size_t> order(p_.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t l, std::size_t r) { return p_.gid[l] < p_.gid[r]; });
  p_.select(order);
  locate_sets();
  rebuild(imported);
  report_partition();
}

double Simulation::energy_bound() const {
  // A passive system cannot hold more kinetic energy than it started with plus the work done
  // on it; damping, friction and breakage only remove energy. A factor above 1 absorbs the
  // integration error, and a floor (one contact compressed by 1e-4 of the smallest radius)
  // keeps a run that starts at rest from tripping on round-off.
  const double floor = 0.5 * sc_.material.kn * (1e-4 * rho_min_) * (1e-4 * rho_min_);
  return sc_.instability.energy_factor * std::max(0.0, energy_initial_ + energy_input_) + floor;
}

bool Simulation::healthy() {
  if (unstable()) return false;
  const double motion_limit = sc_.instability.max_step_motion * rho_min_;
  double local[2] = {max_speed_local_ * dt_ <= motion_limit ? 0.0 : 1.0,
                     kinetic_local_ + strain_energy_local_};
  double global[2];
  MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_SUM, comm_);
  return assess_stability(global[1], global[0] > 0);
}

bool Simulation::assess_stability(double kinetic, bool too_fast) {
  const double bound = energy_bound();
  const bool energy_runaway = !(kinetic <= bound);  // NaN counts as runaway
  if (!too_fast && !energy_runaway) return true;

  // The worst particles over all ranks, by speed (NaN first).
  constexpr int kWorst = 3;
  struct Worst {
    double speed, gid, x, y, z;
  };
  std::vector<Worst> mine;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const double sp = norm(p_.v[i]);
    mine.push_back({std::isfinite(sp) ? sp : std::numeric_limits<double>::infinity(),
                    static_cast<double>(p_.gid[i]), p_.x[i].x, p_.x[i].y, p_.x[i].z});
  }
  const auto faster = [](const Worst& l, const Worst& r) {
    return l.speed != r.speed ? l.speed > r.speed : l.gid < r.gid;
  };
  std::sort(mine.begin(), mine.end(), faster);
  mine.resize(kWorst, Worst{-1, -1, 0, 0, 0});
  std::vector<Worst> all(static_cast<std::size_t>(kWorst * size_));
  MPI_Allgather(mine.data(), 5 * kWorst, MPI_DOUBLE, all.data(), 5 * kWorst, MPI_DOUBLE, comm_);
  std::sort(all.begin(), all.end(), faster);

  std::ostringstream msg;
  msg << "unstable at step " << step_ << " (t = " << time_ << " s): ";
  if (energy_runaway)
    msg << "kinetic " << (sc_.material.deformable ? "+ particle strain energy " : "energy ")
        << kinetic << " J exceeds " << sc_.instability.energy_factor
        << " x (initial energy + work of loads and walls = " << energy_initial_ + energy_input_
        << " J): the integration is creating energy";
  if (energy_runaway && too_fast) msg << "; ";
  if (too_fast)
    msg << "a particle moves more than " << sc_.instability.max_step_motion
        << " x the smallest radius (" << rho_min_ << " m) per step";
  msg << ". Fastest particles:";
  for (int k = 0; k < kWorst && k < static_cast<int>(all.size()); ++k) {
    if (all[k].gid < 0) break;
    msg << (k ? "," : "") << " id " << static_cast<long long>(all[k].gid) << " at (" << all[k].x
        << ", " << all[k].y << ", " << all[k].z << ") m, speed " << all[k].speed << " m/s";
  }
  msg << ". Likely causes: the time step (dt = " << dt_ << " s, critical estimate " << dt_critical_
      << " s; lower time.safety or time.dt)";
  if (sc_.material.deformable && !solver_) {
    const double c = 3.0 * sc_.material.kn / (M_PI * sc_.material.E_p * rho_min_);
    msg << ", or the lagged DDEM scheme beyond its convergence limit: 3 k_n (1 + nu_p) / (pi E_p "
           "rho_min) = "
        << c * (1.0 + sc_.material.nu_p)
        << " (Eq. B16 needs < 1 for a simple cubic packing; `ddem stability` computes the limit "
           "of this specimen, lagged.relaxation or scheme: converged lift it)";
  }
  instability_ = msg.str();
  return false;
}

law::ContactParams Simulation::pair_params(std::size_t i, std::size_t j) const {
  const MaterialSpec& m = sc_.material;
  const double kt = m.kn * m.kt_over_kn;
  return {m.kn, kt, m.xi_n * law::critical_damping(p_.mass[i], p_.mass[j], m.kn),
          kt > 0 ? m.xi_t * law::critical_damping(p_.mass[i], p_.mass[j], kt) : 0.0, m.friction};
}

void Simulation::compute_forces() {
  contact_forces();
  gather_resultants();
  wall_forces<true>();
  update_strains();
  external_loads_and_damping();
}

// ---------------------------------------------------------------------------------------------
// The time step: velocity Verlet (kick-drift-kick) form of central differences.
void Simulation::step() {
  if (unstable()) return;
  {
    ScopedTimer t(times_.integrate);
    kick(0.5 * dt_, false);  // v^{n+1/2} from the forces of step n
    drift();                 // x^{n+1}
  }
  {
    ScopedTimer t(times_.halo);
    halo_.refresh_motion(p_);  // ghost x, v, w
  }
  {
    ScopedTimer t(times_.neighbor);
    rebuild_if_needed();
  }
  if (unstable()) return;
  if (solver_) {
    ScopedTimer t(times_.solve);
    solve_strains();  // converged scheme: strains consistent with the forces of this step
    if (unstable()) return;
  }
  {
    ScopedTimer t(times_.contact);
    contact_forces();  // Eq. 8-21 with the deformed overlap (Eq. 29-31) of the lagged strains (Eq.
                       // 37)
  }
  {
    ScopedTimer t(times_.gather);
    gather_resultants();  // Eq. 4, 5 and the particle stress Eq. 22
  }
  {
    ScopedTimer t(times_.wall);
    wall_forces<true>();
  }
  {
    ScopedTimer t(times_.strain);
    update_strains();  // Eq. 24-26, used by the next step's contacts
  }
  {
    ScopedTimer t(times_.loads);
    external_loads_and_damping();  // point loads, Eq. 6-7
  }
  {
    ScopedTimer t(times_.integrate);
    kick(0.5 * dt_, true);  // v^{n+1}
  }
  ++step_;
}

void Simulation::kick(double h, bool end_of_step) {
  double vmax = 0, kinetic = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const double inv_m = h / p_.mass[i];
    Vec3& v = p_.v[i];
    const std::uint8_t fix = p_.fix[i];
    v.x = (fix & fix_x) ? 0.0 : v.x + inv_m * p_.force[i].x;
    v.y = (fix & fix_y) ? 0.0 : v.y + inv_m * p_.force[i].y;
    v.z = (fix & fix_z) ? 0.0 : v.z + inv_m * p_.force[i].z;
    p_.w[i] += (h / p_.inertia[i]) * p_.torque[i];
    if (end_of_step) {
      kinetic += balance_kinetic_energy(i, h);
      continue;
    }
    const double s2 = norm2(v);
    // Written so that a NaN, once seen, stays (a later finite value must not replace it).
    vmax = (s2 > vmax || std::isnan(s2)) && !std::isnan(vmax) ? s2 : vmax;
  }
  // The first half kick gives the speed of the drift, the second the energy of the step's end.
  if (end_of_step)
    kinetic_local_ = kinetic;
  else
    max_speed_local_ = std::sqrt(vmax);  // NaN if any velocity is NaN
}

double Simulation::balance_kinetic_energy(std::size_t i, double h) const {
  // Leapfrog's discrete energy balance: KE^{n+1} - h^2 |F^{n+1}|^2 / (2 m) = KE^0 - h^2 |F^0|^2
  // / (2 m) + the trapezoidal work of the forces over the drifts. The last half kick's share is
  // paid by the next drift, so it is left out (else a run starting from rest under a load would
  // seem to create energy in its first step).
  const std::uint8_t fix = p_.fix[i];
  const Vec3 f{(fix & fix_x) ? 0.0 : p_.force[i].x, (fix & fix_y) ? 0.0 : p_.force[i].y,
               (fix & fix_z) ? 0.0 : p_.force[i].z};
  return 0.5 * (p_.mass[i] * norm2(p_.v[i]) + p_.inertia[i] * norm2(p_.w[i]) -
                h * h * (norm2(f) / p_.mass[i] + norm2(p_.torque[i]) / p_.inertia[i]));
}

void Simulation::drift() {
  for (std::size_t i = 0; i < p_.n_owned; ++i) p_.x[i] += dt_ * p_.v[i];
  time_ += dt_;
  for (auto& w : walls_) w.point = w.spec.point + time_ * w.spec.velocity;
}

void Simulation::contact_forces() {
  // Separate instantiations so that the rigid loop carries no DDEM work at all.
  if (sc_.material.deformable)
    contact_forces_kernel<true, true>();
  else
    contact_forces_kernel<false, true>();
}

// Commit = false: a trial evaluation of the converged scheme. Topology and bond states are
// frozen (no breakage), tangential springs are advanced on copies.
template <bool Deformable, bool Commit>
void Simulation::contact_forces_kernel() {
  const double kn = sc_.material.kn, kt = kn * sc_.material.kt_over_kn, mu = sc_.material.friction;
  ContactStore& c = contacts_;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const std::uint32_t i = c.a[k], j = c.b[k];
    const Vec3 d = p_.x[j] - p_.x[i];
    const double dist = norm(d);
    const Vec3 n = (1.0 / dist) * d;
    contact_normal_[k] = n;
    const double ri = p_.radius[i], rj = p_.radius[j];
    double deform = 0.0;  // Eq. 29-30: rho_i n.eps_i.n + rho_j n.eps_j.n
    if constexpr (Deformable)
      deform = law::deformation_dot_nn(p_.deformation[i] + p_.deformation[j], n);
    // Deformed overlap from touching (for broken bonds: from d0 if shorter).
    const double touch = law::touching_distance(c.state[k], ri, rj, c.d0[k]);
    const double delta_free = touch - dist + deform;
    const bool bonded = c.state[k] == BondState::intact;
    // Frozen topology in trials: unbonded pairs keep the contact state of the solve's start.
    const bool frozen_touching = !Commit && !bonded && frozen_contact_[k];
    if (!Commit && !bonded && !frozen_touching) {
      c.active[k] = 0;
      c.delta_c[k] = delta_free;
      continue;
    }
    if (!bonded && delta_free <= 0.0 && !frozen_touching) {  // open pair: no law call
      c.active[k] = 0;
      if constexpr (Commit) c.f_te[k] = {};
      c.delta_c[k] = delta_free;
      continue;
    }
    const Vec3 s_i = ri * n, s_j = -rj * n;
    law::ContactKinematics kin;
    kin.n = n;
    kin.delta_c = bonded ? c.d0[k] - dist + deform : delta_free;
    kin.delta_c_free = delta_free;
    kin.v_rel = (p_.v[j] + cross(p_.w[j], s_j)) - (p_.v[i] + cross(p_.w[i], s_i));
    kin.dt = dt_;
    kin.frozen_in_contact = frozen_touching;
    const law::ContactParams prm{kn, kt, contact_cn_[k], contact_ct_[k], mu};
    Vec3 trial_spring = c.f_te[k];
    Vec3& spring = Commit ? c.f_te[k] : trial_spring;
    const law::ContactForce f =
        bonded ? law::bonded_contact(prm, Commit ? strength_ : law::BondStrength{}, kin, spring)
               : law::frictional_contact(prm, kin, spring);
    if (Commit && f.broke) {
      c.state[k] = BondState::broken;
      if (i < p_.n_owned) {  // the owner of `a` (the lower id) records the event
        ++broken_local_;
        ++p_.n_broken[i];
        bond_breaks_.push_back({step_ + 1, time_, c.gid_a[k], c.gid_b[k], p_.x[i] + ri * n, n,
                                f.failure_fn, f.failure_ft, f.failure});
      }
      if (j < p_.n_owned) ++p_.n_broken[j];
    }
    c.force[k] = f.force_i;
    c.active[k] = f.active ? 1 : 0;
    c.delta_c[k] = f.broke ? delta_free : kin.delta_c;
  }
}

void Simulation::gather_resultants() {
  const ContactStore& c = contacts_;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    Vec3 f, t;
    Sym3 s;
    std::int32_t n_active = 0;
    const double rho = p_.radius[i];
    for (auto e = c.adj_offset[i]; e < c.adj_offset[i + 1]; ++e) {
      const std::uint32_t k = c.adj_contact[e];
      if (!c.active[k]) continue;
      const bool is_a = c.adj_is_a[e];
      const Vec3 fk = is_a ? c.force[k] : -c.force[k];
      const Vec3 arm = (is_a ? rho : -rho) * contact_normal_[k];
      f += fk;
      t += cross(arm, fk);
      s += law::stress_contribution(arm, fk);
      ++n_active;
    }
    p_.force[i] = f;
    p_.torque[i] = t;
    p_.stress[i] = (1.0 / sphere_volume(rho)) * s;
    p_.n_contacts[i] = n_active;
  }
}

// Overlap of owned particle i with wall w at the current positions (deformed by its strain
// when the particles and the wall contact are deformable, Eq. 29-31), m.
double Simulation::wall_overlap(const WallState& w, std::size_t i) const {
  const double rho = p_.radius[i];
  const double delta = rho - dot(p_.x[i] - w.point, w.spec.normal);
  return sc_.material.deformable && w.spec.deformed_overlap
             ? law::deformed_wall_overlap(delta, w.spec.normal, rho, p_.strain[i])
             : delta;
}

template <bool Commit>
void Simulation::wall_forces() {
  for (auto& w : walls_) {
    w.force_on_wall = {};
    const WallSpec& ws = w.spec;
    for (std::size_t i = 0; i < p_.n_owned; ++i) {
      const double rho = p_.radius[i];
      const double delta_c = wall_overlap(w, i);
      const bool frozen_touching = !Commit && w.frozen[i];
      if ((delta_c <= 0.0 && !frozen_touching) || (!Commit && !frozen_touching)) {
        if (Commit && !w.spring.empty()) w.spring.erase(p_.gid[i]);
        continue;
      }
      // The wall plays particle j: the normal points from the particle to the wall.
      const Vec3 n = -ws.normal;
      const Vec3 arm = rho * n;
      law::ContactKinematics kin;
      kin.n = n;
      kin.delta_c = delta_c;
      kin.delta_c_free = delta_c;
      kin.v_rel = ws.velocity - (p_.v[i] + cross(p_.w[i], arm));
      kin.dt = dt_;
      kin.frozen_in_contact = frozen_touching;
      const double m = p_.mass[i];
      const law::ContactParams prm{ws.kn, ws.kt, ws.xi_n * law::critical_damping_wall(m, ws.kn),
                                   ws.kt > 0 ? ws.xi_t * law::critical_damping_wall(m, ws.kt) : 0.0,
                                   ws.friction};
      // A trial evaluation (converged scheme) works on a copy of the spring.
      Vec3 trial;
      if constexpr (!Commit) {
        const auto it = w.spring.find(p_.gid[i]);
        if (it != w.spring.end()) trial = it->second;
      }
      Vec3& spring = Commit ? w.spring[p_.gid[i]] : trial;
      const law::ContactForce f = law::frictional_contact(prm, kin, spring);
      p_.force[i] += f.force_i;
      p_.torque[i] += cross(arm, f.force_i);
      p_.stress[i] += (1.0 / sphere_volume(rho)) * law::stress_contribution(arm, f.force_i);
      ++p_.n_contacts[i];
      w.force_on_wall -= f.force_i;
    }
  }
}

void Simulation::strain_residual(const double* eps, double* r) {
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const double* e = eps + 6 * i;
    p_.strain[i] = {e[0], e[1], e[2], e[3], e[4], e[5]};
    p_.deformation[i] = law::deformation_of(p_.radius[i], p_.strain[i]);
  }
  halo_.refresh_strain(p_);
  contact_forces_kernel<true, false>();
  gather_resultants();
  wall_forces<false>();
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const Sym3 g = law::strain_from_stress(p_.stress[i], elasticity_);
    const double* e = eps + 6 * i;
    double* out = r + 6 * i;
    out[0] = e[0] - g.xx;
    out[1] = e[1] - g.yy;
    out[2] = e[2] - g.zz;
    out[3] = e[3] - g.xy;
    out[4] = e[4] - g.yz;
    out[5] = e[5] - g.xz;
  }
}

Simulation::LaggedSpectrum Simulation::lagged_spectrum(int max_iterations, double tolerance,
                                                       double wall_reach) {
  if (!sc_.material.deformable) return {};
  const std::size_t n = 6 * p_.n_owned;
  // Saved state: the evaluations below overwrite strains, stresses and forces.
  const std::vector<Sym3> strain = p_.strain, deformation = p_.deformation, stress = p_.stress;
  const std::vector<Vec3> force = p_.force, torque = p_.torque;
  const std::vector<std::int32_t> n_contacts = p_.n_contacts;
  const ContactStore contacts = contacts_;

  freeze_topology();  // linearise about the current contact state
  // Particles within wall_reach radii of a wall count as touching it, as loading will make them.
  if (wall_reach > 0)
    for (auto& w : walls_)
      for (std::size_t i = 0; i < p_.n_owned; ++i)
        if (dot(p_.x[i] - w.point, w.spec.normal) <= (1.0 + wall_reach) * p_.radius[i])
          w.frozen[i] = 1;
  std::vector<double> eps0(n), g0(n), trial(n), r(n);
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const Sym3& e = strain[i];
    double* out = eps0.data() + 6 * i;
    out[0] = e.xx, out[1] = e.yy, out[2] = e.zz, out[3] = e.xy, out[4] = e.yz, out[5] = e.xz;
  }
  auto G = [&](const std::vector<double>& eps, std::vector<double>& g) {
    strain_residual(eps.data(), r.data());
    for (std::size_t k = 0; k < n; ++k) g[k] = eps[k] - r[k];
  };
  auto dot = [&](const std::vector<double>& a, const std::vector<double>& b) {
    double local = 0, global = 0;
    for (std::size_t k = 0; k < n; ++k) local += a[k] * b[k];
    MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, comm_);
    return global;
  };
  G(eps0, g0);
  // J v by a difference: exact up to round-off where the map is affine (bonded contacts).
  const double step = 1e-6;
  auto apply = [&](const std::vector<double>& v, double shift, std::vector<double>& out) {
    for (std::size_t k = 0; k < n; ++k) trial[k] = eps0[k] + step * v[k];
    G(trial, out);
    for (std::size_t k = 0; k < n; ++k) out[k] = (out[k] - g0[k]) / step - shift * v[k];
  };
  // Start vector from the global ids, so that it is the same on any number of ranks.
  std::vector<double> v(n), w(n);
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    for (int c = 0; c < 6; ++c) {
      std::uint64_t z = static_cast<std::uint64_t>(p_.gid[i]) * 6 + c + 0x9E3779B97F4A7C15ULL;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      v[6 * i + c] = static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53 - 0.5;
    }
  LaggedSpectrum out;
  auto power = [&](double shift, std::vector<double> x, bool& ok) {
    double norm_x = std::sqrt(dot(x, x));
    for (auto& e : x) e /= norm_x;
    double lambda = 0, previous = 0;
    ok = false;
    for (int it = 0; it < max_iterations; ++it) {
      apply(x, shift, w);
      lambda = dot(x, w);  // Rayleigh quotient, |x| = 1
      ++out.iterations;
      const double nw = std::sqrt(dot(w, w));
      if (nw == 0) break;
      for (std::size_t k = 0; k < n; ++k) x[k] = w[k] / nw;
      if (it > 10 && std::abs(lambda - previous) <= tolerance * std::abs(lambda)) {
        ok = true;
        break;
      }
      previous = lambda;
    }
    return lambda;
  };
  bool ok1 = false, ok2 = false;
  out.dominant = power(0.0, v, ok1);
  out.other_end = power(out.dominant, v, ok2) + out.dominant;
  out.converged = ok1 && ok2;

  p_.strain = strain;
  p_.deformation = deformation;
  p_.stress = stress;
  p_.force = force;
  p_.torque = torque;
  p_.n_contacts = n_contacts;
  contacts_ = contacts;
  halo_.refresh_strain(p_);
  return out;
}

void Simulation::freeze_topology() {
  // Contacts touching at the current strains (the solve's initial guess) may carry force during
  // the trial evaluations; the others stay open. Without this, a pair at zero overlap (a plate
  // touching a layer, say) switches on and off between evaluations and the map is not smooth.
  const bool deformable = sc_.material.deformable;
  frozen_contact_.assign(contacts_.size(), 0);
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const auto i = contacts_.a[k], j = contacts_.b[k];
    const Vec3 d = p_.x[j] - p_.x[i];
    const double dist = norm(d);
    const Vec3 n = (1.0 / dist) * d;
    const double deform =
        deformable ? law::deformation_dot_nn(p_.deformation[i] + p_.deformation[j], n) : 0.0;
    const double touch =
        law::touching_distance(contacts_.state[k], p_.radius[i], p_.radius[j], contacts_.d0[k]);
    frozen_contact_[k] = touch - dist + deform > 0.0 ? 1 : 0;
  }
  for (auto& w : walls_) {
    w.frozen.assign(p_.n_owned, 0);
    for (std::size_t i = 0; i < p_.n_owned; ++i) {
      w.frozen[i] = wall_overlap(w, i) > 0.0 ? 1 : 0;
    }
  }
}

void Simulation::solve_strains() {
  // Eq. 32 at the positions of this step: eps = D : sigma(F(R, eps)), starting from the strains
  // of the previous step. Topology and bond states stay frozen until the commit pass.
  freeze_topology();
  std::vector<double> eps(6 * p_.n_owned);
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const Sym3& e = p_.strain[i];
    double* out = eps.data() + 6 * i;
    out[0] = e.xx, out[1] = e.yy, out[2] = e.zz, out[3] = e.xy, out[4] = e.yz, out[5] = e.xz;
  }
  const StrainSolver::Result res = solver_->solve(
      eps.size(), eps.data(), [this](const double* x, double* r) { strain_residual(x, r); });
  last_solve_ = res;
  solver_iterations_total_ += res.iterations;
  solver_evals_total_ += res.function_evals;
  if (!res.converged) {
    std::ostringstream msg;
    msg << "the converged scheme's nonlinear solve failed at step " << step_ + 1
        << " (t = " << time_ << " s): SNES reason " << res.reason << " after " << res.iterations
        << " iterations, residual norm " << res.residual_norm
        << ". Try more iterations (-ddem_snes_max_it 200), another method (-ddem_snes_type "
           "ngmres or anderson), a line search (-ddem_snes_linesearch_type bt), or a smaller "
           "time step; -ddem_snes_monitor -ddem_snes_converged_reason show the iterations";
    instability_ = msg.str();
    return;
  }
  // Leave the converged strains in place for the commit pass.
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const double* e = eps.data() + 6 * i;
    p_.strain[i] = {e[0], e[1], e[2], e[3], e[4], e[5]};
    p_.deformation[i] = law::deformation_of(p_.radius[i], p_.strain[i]);
  }
  halo_.refresh_strain(p_);
}

void Simulation::update_strains() {
  if (!sc_.material.deformable) return;
  const double w = solver_ ? 1.0 : sc_.lagged_relaxation;
  double energy = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const Sym3 fresh = law::strain_from_stress(p_.stress[i], elasticity_);
    // Relaxed lagging: eps = (1 - w) eps_old + w eps_new (w = 1: Eq. 37 as in the paper).
    p_.strain[i] = w == 1.0 ? fresh : (1.0 - w) * p_.strain[i] + w * fresh;
    p_.deformation[i] = law::deformation_of(p_.radius[i], p_.strain[i]);
    energy += law::particle_strain_energy(sphere_volume(p_.radius[i]), p_.stress[i], p_.strain[i]);
  }
  // A diverging lagged scheme shows first as growing particle strain energy (the strains
  // oscillate with growing amplitude while the particles barely move): it joins the kinetic
  // energy in the instability check.
  strain_energy_local_ = energy;
  ScopedTimer t(times_.halo);
  halo_.refresh_strain(p_);
}

void Simulation::external_loads_and_damping() {
  // Work over the drift just made, x^{n+1} - x^n = dt v^{n+1/2}, with the mean of the loads at
  // both ends (for the instability check's energy budget).
  double work = 0;
  for (const auto& l : loads_) {
    const Vec3 f = l.spec.curve.at(time_) * l.spec.direction;
    const Vec3 f_mean = 0.5 * (f + l.spec.curve.at(time_ - dt_) * l.spec.direction);
    for (auto i : l.local) {
      p_.force[i] += f;
      work += dot(f_mean, p_.v[i]);
    }
  }
  // A moving wall works on the particles with the opposite of the force they exert on it.
  for (const auto& w : walls_) work -= dot(w.force_on_wall, w.spec.velocity);
  work_local_ += dt_ * work;
  const DampingSpec& d = sc_.damping;
  if (d.alpha_t == 0.0 && d.alpha_r == 0.0) return;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    p_.force[i] += law::nonviscous_damping(d.alpha_t, p_.force[i], p_.v[i]);
    p_.torque[i] += law::nonviscous_damping(d.alpha_r, p_.torque[i], p_.w[i]);
  }
}

double Simulation::estimate_critical_dt() {
  // Element counts: candidate pairs bound the contacts a particle can have until the next
  // rebuild; each wall may add one. Counted by the owner (which sees all of a particle's pairs)
  // and copied to the ghosts, so that the bound is the same on any number of ranks.
  std::vector<double> count(p_.size(), 0.0);
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    count[i] =
        static_cast<double>(contacts_.adj_offset[i + 1] - contacts_.adj_offset[i] + walls_.size());
  halo_.refresh_values(p_, count);
  std::vector<int> nc(count.begin(), count.end());
  CriticalStepBound bound;
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const auto i = contacts_.a[k], j = contacts_.b[k];
    const law::ContactParams prm = pair_params(i, j);
    bound.add_pair(prm.kn, prm.kt, prm.cn, prm.ct, p_.mass[i], std::max(nc[i], 1), p_.mass[j],
                   std::max(nc[j], 1));
  }
  for (const auto& w : walls_)
    for (std::size_t i = 0; i < p_.n_owned; ++i) {
      const double m = p_.mass[i];
      const WallSpec& ws = w.spec;
      bound.add_wall(ws.kn, ws.kt, ws.xi_n * law::critical_damping_wall(m, ws.kn),
                     ws.kt > 0 ? ws.xi_t * law::critical_damping_wall(m, ws.kt) : 0.0, m,
                     std::max(nc[i], 1));
    }
  double local[2] = {bound.lambda_max(), bound.beta_max()}, global[2];
  MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_MAX, comm_);
  bound.merge(global[0], global[1]);
  return bound.critical();
}

Diagnostics Simulation::diagnostics() const {
  Diagnostics d;
  d.time = time_;
  d.step = step_;
  for (const auto& l : loads_)
    d.applied_load += std::abs(l.spec.curve.at(time_)) * static_cast<double>(l.gids.size());

  const std::size_t nw = walls_.size();
  // Sums: kinetic, elastic, u_top, u_bottom, probe u (3), wall forces (3 nw), counts (3).
  std::vector<double> sum(7 + 3 * nw + 3, 0.0);
  const MaterialSpec& m = sc_.material;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    sum[0] += 0.5 * p_.mass[i] * norm2(p_.v[i]) + 0.5 * p_.inertia[i] * norm2(p_.w[i]);
    if (m.deformable)
      sum[1] +=
          law::particle_strain_energy(sphere_volume(p_.radius[i]), p_.stress[i], p_.strain[i]);
    if (p_.gid[i] == probe_gid_) {
      const Vec3 u = p_.x[i] - p_.x0[i];
      sum[4] = u.x;
      sum[5] = u.y;
      sum[6] = u.z;
    }
  }
  const int ax = sc_.monitor.axis;
  for (auto i : top_local_) sum[2] += p_.x[i][ax] - p_.x0[i][ax];
  for (auto i : bottom_local_) sum[3] += p_.x[i][ax] - p_.x0[i][ax];
  const ContactStore& c = contacts_;
  double intact = 0, active = 0;
  // The stored energy needs the stiffnesses only (no damping coefficients).
  const law::ContactParams springs{m.kn, m.kn * m.kt_over_kn, 0, 0, 0};
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (c.a[k] >= p_.n_owned) continue;  // each pair counted by the owner of its `a` side
    if (c.state[k] == BondState::intact) intact += 1;
    if (!c.active[k]) continue;
    active += 1;
    sum[1] += law::contact_elastic_energy(springs, c.delta_c[k], c.f_te[k]);
  }
  for (std::size_t w = 0; w < nw; ++w) {
    const WallState& ws = walls_[w];
    sum[7 + 3 * w] = ws.force_on_wall.x;
    sum[8 + 3 * w] = ws.force_on_wall.y;
    sum[9 + 3 * w] = ws.force_on_wall.z;
    for (std::size_t i = 0; i < p_.n_owned; ++i) {
      const double dc = wall_overlap(ws, i);
      if (dc <= 0) continue;
      const auto it = ws.spring.find(p_.gid[i]);
      const Vec3 spring = it == ws.spring.end() ? Vec3{} : it->second;
      sum[1] += law::contact_elastic_energy({ws.spec.kn, ws.spec.kt, 0, 0, 0}, dc, spring);
    }
  }
  sum[7 + 3 * nw] = intact;
  sum[8 + 3 * nw] = static_cast<double>(broken_local_);
  sum[9 + 3 * nw] = active;
  std::vector<double> total(sum.size());
  MPI_Allreduce(sum.data(), total.data(), static_cast<int>(sum.size()), MPI_DOUBLE, MPI_SUM, comm_);
  double vmax = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) vmax = std::max(vmax, norm(p_.v[i]));
  MPI_Allreduce(&vmax, &d.max_speed, 1, MPI_DOUBLE, MPI_MAX, comm_);

  d.kinetic = total[0];
  d.elastic = total[1];
  if (!top_gids_.empty() && !bottom_gids_.empty())
    d.shortening = total[3] / static_cast<double>(bottom_gids_.size()) -
                   total[2] / static_cast<double>(top_gids_.size());
  d.probe_u = {total[4], total[5], total[6]};
  for (std::size_t w = 0; w < nw; ++w) {
    d.wall_force.push_back({total[7 + 3 * w], total[8 + 3 * w], total[9 + 3 * w]});
    d.wall_travel.push_back(dot(walls_[w].point - walls_[w].spec.point, walls_[w].spec.normal));
  }
  d.solver_iterations = last_solve_.iterations;
  d.solver_linear_iterations = last_solve_.linear_iterations;
  d.solver_function_evals = last_solve_.function_evals;
  d.solver_residual = last_solve_.residual_norm;
  d.bonds_intact = static_cast<std::int64_t>(total[7 + 3 * nw]);
  d.bonds_broken = static_cast<std::int64_t>(total[8 + 3 * nw]);
  d.contacts_active = static_cast<std::int64_t>(total[9 + 3 * nw]);
  return d;
}

micro::AverageStress Simulation::average_stress(double volume) const {
  return micro::average_stress(comm_, p_, contacts_, volume);
}

}  // namespace ddem
