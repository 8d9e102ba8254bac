#pragma once
// Structure-of-arrays particle storage: owned particles first [0, n_owned), ghosts after
// [n_owned, size()). Every field is listed once in `particle_fields` below, with its ghost
// freshness class (GhostSync); halo packing, migration and checkpoints all walk that table, so
// adding a field is one member plus one table row (a static_assert catches a missing row).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <tuple>
#include <type_traits>
#include <vector>

#include "ddem/core/vec3.hpp"

namespace ddem {

/// Bit mask of prescribed (zero) displacement components.
enum FixMask : std::uint8_t { fix_none = 0, fix_x = 1, fix_y = 2, fix_z = 4 };

/// When the ghost entries of a field are valid (waLBerla mesa_pd's sync modes).
enum class GhostSync : std::uint8_t {
  at_build = 1,  ///< [static] copied when the ghost layer is built, never changes after
  motion = 2,    ///< [motion] refreshed every step by Halo::refresh_motion (after the drift)
  strain = 4,    ///< [strain] refreshed after each strain update (Halo::refresh_strain), or
                 ///< with the next step's motion (Halo::refresh_motion_and_strain)
  owned = 8,     ///< [owned]  meaningful for owned particles only; ghost entries unspecified
};
/// A set of GhostSync classes (bitwise or of their values).
using SyncMask = unsigned;
constexpr SyncMask operator|(GhostSync a, GhostSync b) {
  return static_cast<SyncMask>(a) | static_cast<SyncMask>(b);
}
constexpr SyncMask operator|(SyncMask a, GhostSync b) { return a | static_cast<SyncMask>(b); }
/// Every class: the whole state of a particle (migration, checkpoints).
constexpr SyncMask sync_all =
    GhostSync::at_build | GhostSync::motion | GhostSync::strain | GhostSync::owned;
/// What a fresh ghost receives: everything but the owner-only fields.
constexpr SyncMask sync_ghost = GhostSync::at_build | GhostSync::motion | GhostSync::strain;

struct ParticleStore {
  std::size_t n_owned = 0;

  std::vector<std::int64_t> gid;  ///< [static] global id, unique over all ranks
  std::vector<double> radius;     ///< [static] rho, m
  std::vector<double> mass;       ///< [static] kg
  std::vector<Vec3> x0;           ///< [static] position at t = 0, m
  std::vector<Vec3> x;            ///< [motion] position, m
  /// [motion] velocity, m/s. Between two steps that of the step's end, except after a step
  /// whose outputs nobody reads under Simulation::tally_on_request(): that of the half step.
  std::vector<Vec3> v;
  std::vector<Vec3> w;  ///< [motion] angular velocity, rad/s (as v)
  /// [strain] DDEM uniform strain (Eq. 24), -. The contact kernels form rho * strain with the
  /// shear components doubled (law::deformation_of) where they need it rather than storing it:
  /// six products per end against 48 B per particle.
  std::vector<Sym3> strain;
  std::vector<Vec3> force;   ///< [owned] resultant force of the current step, N
  std::vector<Vec3> torque;  ///< [owned] resultant moment, N m
  /// [owned] average stress (Eq. 22), Pa. Rigid particles: formed only on the steps whose
  /// outputs read it (Simulation::tally_on_request()); the motion does not depend on it.
  std::vector<Sym3> stress;
  std::vector<std::uint8_t> fix;  ///< [owned] FixMask of prescribed displacement components
  /// [owned] active contacts (particles and walls); formed only on the steps whose outputs read
  /// it (Simulation::tally_on_request()).
  std::vector<std::int32_t> n_contacts;
  std::vector<std::int32_t> n_broken;  ///< [owned] bonds of this particle broken so far

  std::size_t size() const { return gid.size(); }
  std::size_t n_ghost() const { return size() - n_owned; }

  /// Resizes every field to n entries (new entries value-initialised). Growing past the
  /// capacity reserves n + n/16, not the doubling of std::vector.
  void resize(std::size_t n);
  /// Reserves room for n entries in every field (before appending a known number).
  void reserve(std::size_t n);
  /// Appends one particle with the given static data at rest; returns its local index.
  std::size_t push_back(std::int64_t id, const Vec3& pos, double rho, double density);
  /// Entry k (already there, value-initialised) becomes that particle at rest: what push_back
  /// appends, without growing every field one entry at a time.
  void set_at_rest(std::size_t k, std::int64_t id, const Vec3& pos, double rho, double density);
  /// Keeps the entries listed in `order`, in that order, as the owned particles (no ghosts).
  void select(const std::vector<std::size_t>& order);
  /// Drops all ghosts (keeps owned particles).
  void truncate_to_owned() { resize(n_owned); }

  /// Bytes of heap memory held per particle slot (for the benchmark).
  static std::size_t bytes_per_particle();
};

static_assert(std::is_trivially_copyable_v<Vec3> && std::is_trivially_copyable_v<Sym3>,
              "fields are packed as raw bytes");

/// One row of the field table: the array, its name (the checkpoint dataset particles/<name>)
/// and its ghost freshness class.
template <class T>
struct ParticleField {
  using value_type = T;
  std::vector<T> ParticleStore::*data;
  const char* name;
  GhostSync sync;
};

/// The field table: every per-particle array of ParticleStore, once.
inline constexpr auto particle_fields = std::make_tuple(
    ParticleField<std::int64_t>{&ParticleStore::gid, "id", GhostSync::at_build},
    ParticleField<double>{&ParticleStore::radius, "radius", GhostSync::at_build},
    ParticleField<double>{&ParticleStore::mass, "mass", GhostSync::at_build},
    ParticleField<Vec3>{&ParticleStore::x0, "x0", GhostSync::at_build},
    ParticleField<Vec3>{&ParticleStore::x, "x", GhostSync::motion},
    ParticleField<Vec3>{&ParticleStore::v, "v", GhostSync::motion},
    ParticleField<Vec3>{&ParticleStore::w, "w", GhostSync::motion},
    ParticleField<Sym3>{&ParticleStore::strain, "strain", GhostSync::strain},
    ParticleField<Vec3>{&ParticleStore::force, "force", GhostSync::owned},
    ParticleField<Vec3>{&ParticleStore::torque, "torque", GhostSync::owned},
    ParticleField<Sym3>{&ParticleStore::stress, "stress", GhostSync::owned},
    ParticleField<std::uint8_t>{&ParticleStore::fix, "fix", GhostSync::owned},
    ParticleField<std::int32_t>{&ParticleStore::n_contacts, "n_contacts", GhostSync::owned},
    ParticleField<std::int32_t>{&ParticleStore::n_broken, "n_broken", GhostSync::owned});

// A member without its table row would be lost by halo, migration and checkpoints.
static_assert(sizeof(ParticleStore) ==
                  sizeof(std::size_t) +
                      std::tuple_size_v<decltype(particle_fields)> * sizeof(std::vector<double>),
              "every ParticleStore array needs a row in particle_fields");

/// Calls f(row) for every row of the field table, in table order.
template <class F>
constexpr void for_each_particle_field(F&& f) {
  std::apply([&](const auto&... row) { (f(row), ...); }, particle_fields);
}

/// Bytes one particle takes when the fields of the classes in `mask` are packed.
constexpr std::size_t packed_bytes(SyncMask mask) {
  std::size_t bytes = 0;
  for_each_particle_field([&](const auto& row) {
    if (mask & static_cast<SyncMask>(row.sync))
      bytes += sizeof(typename std::decay_t<decltype(row)>::value_type);
  });
  return bytes;
}

/// Copies the fields of the classes in `Mask` of particle i to `out` (raw bytes, table order)
/// and advances it. Bit-exact: unpack() restores the same values.
template <SyncMask Mask>
inline void pack_particle(const ParticleStore& p, std::size_t i, unsigned char*& out) {
  for_each_particle_field([&](const auto& row) {
    if (Mask & static_cast<SyncMask>(row.sync)) {
      using T = typename std::decay_t<decltype(row)>::value_type;
      std::memcpy(out, &(p.*row.data)[i], sizeof(T));
      out += sizeof(T);
    }
  });
}

/// The inverse of pack_particle: fills particle slot i from `in` and advances it.
template <SyncMask Mask>
inline void unpack_particle(ParticleStore& p, std::size_t i, const unsigned char*& in) {
  for_each_particle_field([&](const auto& row) {
    if (Mask & static_cast<SyncMask>(row.sync)) {
      using T = typename std::decay_t<decltype(row)>::value_type;
      std::memcpy(static_cast<void*>(&(p.*row.data)[i]), in, sizeof(T));
      in += sizeof(T);
    }
  });
}

inline double sphere_volume(double rho) { return 4.18879020478639098 * rho * rho * rho; }

/// Moment of inertia of a solid sphere of mass m (kg) and radius rho (m), 2/5 m rho^2 (kg m^2).
/// Computed where it is needed rather than stored: three products against 8 B per particle.
inline double sphere_inertia(double mass, double rho) { return 0.4 * mass * rho * rho; }

}  // namespace ddem
