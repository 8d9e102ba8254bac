#include "ddem/core/particles.hpp"

#include <type_traits>

namespace ddem {

void ParticleStore::resize(std::size_t n) {
  for_each_particle_field([&](const auto& row) {
    auto& field = this->*row.data;
    // std::vector would double its capacity here: appending the ghosts to exactly sized owned
    // arrays then leaves up to half of every field unused for the whole run. A sixteenth of
    // headroom still absorbs the ghost counts' drift between rebuilds.
    if (n > field.capacity()) field.reserve(n + n / 16);
    field.resize(n);
  });
  if (n_owned > n) n_owned = n;
}

void ParticleStore::reserve(std::size_t n) {
  for_each_particle_field([&](const auto& row) { (this->*row.data).reserve(n); });
}

void ParticleStore::select(const std::vector<std::size_t>& order) {
  for_each_particle_field([&](const auto& row) {
    auto& field = this->*row.data;
    std::remove_reference_t<decltype(field)> out;
    out.reserve(order.size());
    for (auto i : order) out.push_back(field[i]);
    field = std::move(out);
  });
  n_owned = order.size();
}

std::size_t ParticleStore::push_back(std::int64_t id, const Vec3& pos, double rho, double density) {
  const std::size_t k = size();
  resize(k + 1);
  set_at_rest(k, id, pos, rho, density);
  return k;
}

void ParticleStore::set_at_rest(std::size_t k, std::int64_t id, const Vec3& pos, double rho,
                                double density) {
  gid[k] = id;
  radius[k] = rho;
  mass[k] = density * sphere_volume(rho);
  x0[k] = pos;
  x[k] = pos;
}

std::size_t ParticleStore::bytes_per_particle() { return packed_bytes(sync_all); }

}  // namespace ddem
