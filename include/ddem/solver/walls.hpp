#pragma once
// Particle-wall contacts (kernel layer): rigid planes that may move at constant velocity, each
// with a tangential spring per touching particle. The wall plays particle j of the contact laws.
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/io/scenario.hpp"

namespace ddem {

struct WallState {
  WallSpec spec;
  Vec3 point;                                     ///< current point of the plane, m
  std::unordered_map<std::int64_t, Vec3> spring;  ///< tangential spring per particle gid, N
  Vec3 force_on_wall;                             ///< this rank's share, current step, N
  std::vector<std::uint8_t> frozen;  ///< trial evaluations: owned particle may touch (1) or not
};

/// Overlap of owned particle i with the wall at the current positions, m: deformed by the
/// particle's strain (Eq. 29-31 with the wall as a rigid partner) when the particles are
/// deformable and the wall asks for it, else rho - distance.
double wall_overlap(const WallState& w, const ParticleStore& p, std::size_t i, bool deformable);

/// The wall pass: adds every wall's contact force, moment and stress contribution (Eq. 22) to
/// the owned particles touching it, and sums force_on_wall.
///   Reads: owned x, v, w, radius, mass, strain; the springs.
///   Writes: owned force, torque, stress, n_contacts (added to); force_on_wall.
/// Commit = false (a trial of the converged scheme): only the frozen contacts act, on copies of
/// their springs, and only stress and force_on_wall are written. stress, count false (a step
/// whose outputs do not read them, as the contact pass's): stress, n_contacts not written.
template <bool Commit>
void wall_forces(std::vector<WallState>& walls, ParticleStore& p, double dt, bool deformable,
                 bool stress = true, bool count = true);

/// Freezes which owned particles touch each wall at the current strains (converged scheme).
void freeze_wall_contacts(std::vector<WallState>& walls, const ParticleStore& p, bool deformable);

/// Adds the elastic energy stored in the wall contacts of the owned particles to `energy`, J
/// (one term at a time, wall by wall, so that the sum's rounding is reproducible).
void add_wall_elastic_energy(const std::vector<WallState>& walls, const ParticleStore& p,
                             bool deformable, double& energy);

/// The wall springs of the owned particles, by wall then ascending gid (reproducible order).
std::vector<WallSpringRecord> wall_spring_records(const std::vector<WallState>& walls);

}  // namespace ddem
