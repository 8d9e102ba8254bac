#include "ddem/particles.hpp"

namespace ddem {

void ParticleStore::resize(std::size_t n) {
  gid.resize(n);
  radius.resize(n);
  mass.resize(n);
  inertia.resize(n);
  x0.resize(n);
  x.resize(n);
  v.resize(n);
  w.resize(n);
  strain.resize(n);
  deformation.resize(n);
  force.resize(n);
  torque.resize(n);
  stress.resize(n);
  fix.resize(n);
  n_contacts.resize(n);
  n_broken.resize(n);
  if (n_owned > n) n_owned = n;
}

std::size_t ParticleStore::push_back(std::int64_t id, const Vec3& pos, double rho, double density) {
  const std::size_t k = size();
  resize(k + 1);
  gid[k] = id;
  radius[k] = rho;
  mass[k] = density * sphere_volume(rho);
  inertia[k] = 0.4 * mass[k] * rho * rho;
  x0[k] = pos;
  x[k] = pos;
  return k;
}

std::size_t ParticleStore::bytes_per_particle() {
  return sizeof(std::int64_t) + 3 * sizeof(double) + 5 * sizeof(Vec3) + 3 * sizeof(Sym3) +
         sizeof(std::uint8_t) + 2 * sizeof(std::int32_t);
}

}  // namespace ddem
