#include "ddem/specimen/sets.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ddem/parallel/collective.hpp"

namespace ddem {

std::vector<std::int64_t> select_particles(const SetSpec& set, const SpecimenParticles& s,
                                           const KeyLocations& where) {
  std::vector<std::int64_t> ids;
  const std::size_t n = s.size();
  double tol = set.tolerance;
  if (tol < 0) {
    const double rmin = n ? *std::min_element(s.radius.begin(), s.radius.end()) : 0.0;
    tol = 0.5 * rmin;
  }
  switch (set.kind) {
    case SetSpec::Kind::all:
      for (std::size_t i = 0; i < n; ++i) ids.push_back(static_cast<std::int64_t>(i));
      break;
    case SetSpec::Kind::layer: {
      double extreme = set.layer_max ? std::numeric_limits<double>::lowest()
                                     : std::numeric_limits<double>::max();
      for (const auto& x : s.x)
        extreme = set.layer_max ? std::max(extreme, x[set.axis]) : std::min(extreme, x[set.axis]);
      for (std::size_t i = 0; i < n; ++i)
        if (std::abs(s.x[i][set.axis] - extreme) <= tol)
          ids.push_back(static_cast<std::int64_t>(i));
      break;
    }
    case SetSpec::Kind::plane:
      for (std::size_t i = 0; i < n; ++i)
        if (std::abs(s.x[i][set.axis] - set.value) <= tol)
          ids.push_back(static_cast<std::int64_t>(i));
      break;
    case SetSpec::Kind::box:
      for (std::size_t i = 0; i < n; ++i) {
        bool in = true;
        for (int k = 0; k < 3; ++k)
          in = in && s.x[i][k] >= set.box_min[k] && s.x[i][k] <= set.box_max[k];
        if (in) ids.push_back(static_cast<std::int64_t>(i));
      }
      break;
    case SetSpec::Kind::ids:
      for (auto id : set.ids) {
        if (id < 0 || id >= static_cast<std::int64_t>(n))
          throw InputError(where("sets." + set.name + ".ids") + ": key 'sets." + set.name +
                           ".ids': expected ids in [0, " + std::to_string(n) + "), got " +
                           std::to_string(id));
        ids.push_back(id);
      }
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      break;
  }
  if (ids.empty())
    throw InputError(where("sets." + set.name) + ": key 'sets." + set.name +
                     "': expected the predicate to select at least one particle, it selects none");
  return ids;
}

bool ResolvedSet::contains(std::int64_t id, const Vec3& x0) const {
  switch (spec.kind) {
    case SetSpec::Kind::all:
      return true;
    case SetSpec::Kind::layer:
      return std::abs(x0[spec.axis] - extreme) <= tolerance;
    case SetSpec::Kind::plane:
      return std::abs(x0[spec.axis] - spec.value) <= tolerance;
    case SetSpec::Kind::box: {
      bool in = true;
      for (int k = 0; k < 3; ++k) in = in && x0[k] >= spec.box_min[k] && x0[k] <= spec.box_max[k];
      return in;
    }
    case SetSpec::Kind::ids:
      return std::binary_search(spec.ids.begin(), spec.ids.end(), id);
  }
  return false;
}

ResolvedSet resolve_set(MPI_Comm comm, const SetSpec& set, const ParticleStore& p,
                        std::int64_t n_global, double rho_min, const KeyLocations& where) {
  ResolvedSet r;
  r.spec = set;
  r.tolerance = set.tolerance < 0 ? 0.5 * (n_global > 0 ? rho_min : 0.0) : set.tolerance;
  if (set.kind == SetSpec::Kind::layer) {
    // max of -x is -min x: one max reduction serves both ends, exactly.
    double extreme = std::numeric_limits<double>::lowest();
    for (std::size_t i = 0; i < p.n_owned; ++i)
      extreme = std::max(extreme, set.layer_max ? p.x0[i][set.axis] : -p.x0[i][set.axis]);
    extreme = global_max(comm, extreme);
    r.extreme = set.layer_max ? extreme : -extreme;
  }
  if (set.kind == SetSpec::Kind::ids) {
    for (auto id : set.ids)
      if (id < 0 || id >= n_global)
        throw InputError(where("sets." + set.name + ".ids") + ": key 'sets." + set.name +
                         ".ids': expected ids in [0, " + std::to_string(n_global) + "), got " +
                         std::to_string(id));
    std::sort(r.spec.ids.begin(), r.spec.ids.end());
    r.spec.ids.erase(std::unique(r.spec.ids.begin(), r.spec.ids.end()), r.spec.ids.end());
  }
  r.count =
      static_cast<std::int64_t>(global_sum(comm, static_cast<double>(owned_members(r, p).size())));
  if (r.count == 0)
    throw InputError(where("sets." + set.name) + ": key 'sets." + set.name +
                     "': expected the predicate to select at least one particle, it selects none");
  return r;
}

std::vector<std::uint32_t> owned_members(const ResolvedSet& set, const ParticleStore& p) {
  std::vector<std::uint32_t> local;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    if (set.contains(p.gid[i], p.x0[i])) local.push_back(static_cast<std::uint32_t>(i));
  return local;
}

const SetSpec& find_set(const std::vector<SetSpec>& sets, const std::string& name,
                        const KeyLocations& where) {
  for (const auto& s : sets)
    if (s.name == name) return s;
  throw InputError(where.file + ": set '" + name + "' is not defined under 'sets'");
}

}  // namespace ddem
