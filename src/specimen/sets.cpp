#include "ddem/specimen/sets.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ddem {

std::vector<std::int64_t> select_particles(const SetSpec& set, const SpecimenParticles& s,
                                           const std::string& scenario_file) {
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
          throw InputError(scenario_file + ": key 'sets." + set.name +
                           ".ids': expected ids in [0, " + std::to_string(n) + "), got " +
                           std::to_string(id));
        ids.push_back(id);
      }
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      break;
  }
  if (ids.empty())
    throw InputError(scenario_file + ": key 'sets." + set.name +
                     "': expected the predicate to select at least one particle, it selects none");
  return ids;
}

const SetSpec& find_set(const std::vector<SetSpec>& sets, const std::string& name,
                        const std::string& scenario_file) {
  for (const auto& s : sets)
    if (s.name == name) return s;
  throw InputError(scenario_file + ": set '" + name + "' is not defined under 'sets'");
}

}  // namespace ddem
