#pragma once
// Structure-of-arrays particle storage: owned particles first [0, n_owned), ghosts after
// [n_owned, size()). Each field says when its ghost entries are valid:
//   [static] copied when the ghost layer is built, never changes after
//   [motion] refreshed every step by Halo::refresh_motion (after the drift)
//   [strain] refreshed every step by Halo::refresh_strain (after the strain update)
//   [owned]  meaningful for owned particles only; ghost entries are unspecified
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ddem/core/vec3.hpp"

namespace ddem {

/// Bit mask of prescribed (zero) displacement components.
enum FixMask : std::uint8_t { fix_none = 0, fix_x = 1, fix_y = 2, fix_z = 4 };

struct ParticleStore {
  std::size_t n_owned = 0;

  std::vector<std::int64_t> gid;  ///< [static] global id, unique over all ranks
  std::vector<double> radius;     ///< [static] rho, m
  std::vector<double> mass;       ///< [static] kg
  std::vector<double> inertia;    ///< [static] moment of inertia 2/5 m rho^2, kg m^2
  std::vector<Vec3> x0;           ///< [static] position at t = 0, m
  std::vector<Vec3> x;            ///< [motion] position, m
  std::vector<Vec3> v;            ///< [motion] velocity, m/s
  std::vector<Vec3> w;            ///< [motion] angular velocity, rad/s
  std::vector<Sym3> strain;       ///< [owned] DDEM uniform strain (Eq. 24), -
  /// [strain] rho * strain with the shear components doubled, so that the contact-point
  /// displacement along a unit n (Eq. 29-30) is the plain sum deformation : (n n) (m).
  std::vector<Sym3> deformation;
  std::vector<Vec3> force;               ///< [owned] resultant force of the current step, N
  std::vector<Vec3> torque;              ///< [owned] resultant moment, N m
  std::vector<Sym3> stress;              ///< [owned] average stress (Eq. 22), Pa
  std::vector<std::uint8_t> fix;         ///< [owned] FixMask of prescribed displacement components
  std::vector<std::int32_t> n_contacts;  ///< [owned] active contacts (particles and walls)
  std::vector<std::int32_t> n_broken;    ///< [owned] bonds of this particle broken so far

  std::size_t size() const { return gid.size(); }
  std::size_t n_ghost() const { return size() - n_owned; }

  /// Resizes every field to n entries (new entries value-initialised).
  void resize(std::size_t n);
  /// Appends one particle with the given static data at rest; returns its local index.
  std::size_t push_back(std::int64_t id, const Vec3& pos, double rho, double density);
  /// Keeps the entries listed in `order`, in that order, as the owned particles (no ghosts).
  void select(const std::vector<std::size_t>& order);
  /// Drops all ghosts (keeps owned particles).
  void truncate_to_owned() { resize(n_owned); }
  /// Calls f(field) for every per-particle array (the one list to extend with a new field).
  template <class F>
  void for_each_field(F&& f) {
    f(gid), f(radius), f(mass), f(inertia), f(x0), f(x), f(v), f(w), f(strain), f(deformation);
    f(force), f(torque), f(stress), f(fix), f(n_contacts), f(n_broken);
  }

  /// Bytes of heap memory held per particle slot (for the benchmark).
  static std::size_t bytes_per_particle();
};

inline double sphere_volume(double rho) { return 4.18879020478639098 * rho * rho * rho; }

}  // namespace ddem
