#include "ddem/solver/walls.hpp"

#include <algorithm>

#include "ddem/laws/contact_laws.hpp"
#include "ddem/laws/deformation.hpp"

namespace ddem {

double wall_overlap(const WallState& w, const ParticleStore& p, std::size_t i, bool deformable) {
  const double rho = p.radius[i];
  const double delta = rho - dot(p.x[i] - w.point, w.spec.normal);
  return deformable && w.spec.deformed_overlap
             ? law::deformed_wall_overlap(delta, w.spec.normal, rho, p.strain[i])
             : delta;
}

template <bool Commit>
void wall_forces(std::vector<WallState>& walls, ParticleStore& p, double dt, bool deformable,
                 bool stress, bool count) {
  for (auto& w : walls) {
    w.force_on_wall = {};
    const WallSpec& ws = w.spec;
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      const double rho = p.radius[i];
      const double delta_c = wall_overlap(w, p, i, deformable);
      const bool frozen_touching = !Commit && w.frozen[i];
      if ((delta_c <= 0.0 && !frozen_touching) || (!Commit && !frozen_touching)) {
        if (Commit && !w.spring.empty()) w.spring.erase(p.gid[i]);
        continue;
      }
      // The wall plays particle j: the normal points from the particle to the wall.
      const Vec3 n = -ws.normal;
      const Vec3 arm = rho * n;
      law::ContactKinematics kin;
      kin.n = n;
      kin.delta_c = delta_c;
      kin.delta_c_free = delta_c;
      kin.v_rel = ws.velocity - (p.v[i] + cross(p.w[i], arm));
      kin.dt = dt;
      kin.frozen_in_contact = frozen_touching;
      const double m = p.mass[i];
      const law::ContactParams prm{ws.kn, ws.kt, ws.xi_n * law::critical_damping_wall(m, ws.kn),
                                   ws.kt > 0 ? ws.xi_t * law::critical_damping_wall(m, ws.kt) : 0.0,
                                   ws.friction};
      // A trial evaluation (converged scheme) works on a copy of the spring.
      Vec3 trial;
      if constexpr (!Commit) {
        const auto it = w.spring.find(p.gid[i]);
        if (it != w.spring.end()) trial = it->second;
      }
      Vec3& spring = Commit ? w.spring[p.gid[i]] : trial;
      const law::ContactForce f = law::frictional_contact(prm, kin, spring);
      if (stress)
        p.stress[i] += (1.0 / sphere_volume(rho)) * law::stress_contribution(arm, f.force_i);
      w.force_on_wall -= f.force_i;
      if constexpr (!Commit) continue;  // a trial (converged scheme) needs the stress only
      p.force[i] += f.force_i;
      p.torque[i] += cross(arm, f.force_i);
      if (count) ++p.n_contacts[i];
    }
  }
}

template void wall_forces<true>(std::vector<WallState>&, ParticleStore&, double, bool, bool, bool);
template void wall_forces<false>(std::vector<WallState>&, ParticleStore&, double, bool, bool, bool);

void freeze_wall_contacts(std::vector<WallState>& walls, const ParticleStore& p, bool deformable) {
  for (auto& w : walls) {
    w.frozen.assign(p.n_owned, 0);
    for (std::size_t i = 0; i < p.n_owned; ++i)
      w.frozen[i] = wall_overlap(w, p, i, deformable) > 0.0 ? 1 : 0;
  }
}

void add_wall_elastic_energy(const std::vector<WallState>& walls, const ParticleStore& p,
                             bool deformable, double& energy) {
  for (const WallState& ws : walls)
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      const double dc = wall_overlap(ws, p, i, deformable);
      if (dc <= 0) continue;
      const auto it = ws.spring.find(p.gid[i]);
      const Vec3 spring = it == ws.spring.end() ? Vec3{} : it->second;
      energy += law::contact_elastic_energy({ws.spec.kn, ws.spec.kt, 0, 0, 0}, dc, spring);
    }
}

std::vector<WallSpringRecord> wall_spring_records(const std::vector<WallState>& walls) {
  std::vector<WallSpringRecord> out;
  for (std::size_t w = 0; w < walls.size(); ++w) {
    std::vector<std::int64_t> ids;
    for (const auto& [gid, spring] : walls[w].spring) ids.push_back(gid);
    std::sort(ids.begin(), ids.end());  // unordered_map order is not reproducible
    for (auto gid : ids)
      out.push_back({static_cast<std::int32_t>(w), gid, walls[w].spring.at(gid)});
  }
  return out;
}

}  // namespace ddem
