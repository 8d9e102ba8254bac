#pragma once
// Shared by the uniaxial compression tests: a small bonded random packing (about 400
// particles, D = H = 15 mm, mean radius 1 mm) between two frictionless plates, the top one
// driven at constant velocity, with the `macro` section recording macro.csv; and the elastic
// fit over the plate stress range [10%, 50%] of the peak (as `ddem analyze` does).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "ddem/analysis/micro_macro.hpp"
#include "test_paths.hpp"

namespace ddem::test {

struct CompressionCase {
  bool deformable = true;
  double E_p = 7.0e10;  ///< Pa
  double nu_p = 0.25;
  double scale = 1;     ///< E_p, k_n (contacts and walls) times scale; time scaled by 1/sqrt(scale)
  double end = 2.0e-4;  ///< s, at scale 1 (plate travel 1e-5 m, strain 6.7e-4)
};

/// k_n / (E_p rho-bar) = 0.448 at E_p = 7e10 Pa and rho-bar = 1 mm (paper Section 5.2).
inline std::string compression_scenario(const CompressionCase& c, const std::string& out) {
  const double kn = 3.136e7 * c.scale, kw = 3.0e8 * c.scale;
  const double v = 0.05 * std::sqrt(c.scale), end = c.end / std::sqrt(c.scale);
  return "specimen:\n"
         "  packing:\n"
         "    cylinder: {diameter: 0.015, height: 0.015}\n"
         "    radius: {distribution: normal, mean: 1.0e-3, std: 0.15e-3, min: 0.7e-3, "
         "max: 1.3e-3}\n"
         "    porosity: 0.36\n"
         "    seed: 7\n"
         "material: {density: 2780, kn: " +
         exact(kn) + ", kt_over_kn: 0.1, friction: 0.5, xi_n: 0.3, xi_t: 0.3, deformable: " +
         (c.deformable ? "true" : "false") + ", E_p: " + exact(c.E_p * c.scale) +
         ", nu_p: " + exact(c.nu_p) +
         ",\n           bond: {enabled: true, gap_tolerance: 0.05}}\n"
         "damping: {alpha_t: 0.2, alpha_r: 0.2}\n"
         "walls:\n"
         "  - {name: base, point: [0, 0, 0], normal: [0, 0, 1], kn: " +
         exact(kw) +
         "}\n"
         "  - {name: plate, point: [0, 0, 0.015], normal: [0, 0, -1], velocity: [0, 0, " +
         exact(-v) + "], kn: " + exact(kw) +
         "}\n"
         "macro: {plate: plate, base: base, cylinder: auto, every: 100}\n"
         // The lagged scheme's iteration matrix has spectral radius 1.08 at E_p = 7e10 Pa,
         // nu_p = 0.25 for this packing (ddem stability): relaxed, it converges.
         "lagged: {relaxation: 0.6}\n"
         "time: {end: " +
         exact(end) +
         "}\n"
         "output: {directory: " +
         out + ", snapshot_every: 100000000, progress: false}\n";
}

/// macro.csv as columns.
inline std::map<std::string, std::vector<double>> read_macro_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
  std::map<std::string, std::vector<double>> t;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::size_t k = 0;
    for (std::string c; std::getline(ss, c, ','); ++k) t[names.at(k)].push_back(std::stod(c));
  }
  return t;
}

struct CompressionResult {
  micro::ElasticFit bagi;   ///< E from the Bagi axial strain, nu
  micro::ElasticFit plate;  ///< E from the plate strain (Eq. 57)
  std::map<std::string, std::vector<double>> table;
};

/// The fit over the samples before the peak whose plate stress is in [10%, 50%] of the peak.
inline CompressionResult elastic_fit(const std::string& dir) {
  CompressionResult r;
  r.table = read_macro_csv(dir + "/macro.csv");
  const auto& s = r.table.at("stress_plate");
  const std::size_t ipk =
      static_cast<std::size_t>(std::max_element(s.begin(), s.end()) - s.begin());
  std::vector<double> ea, er, ep, ss;
  for (std::size_t i = 0; i <= ipk; ++i) {
    if (s[i] < 0.1 * s[ipk] || s[i] > 0.5 * s[ipk]) continue;
    ea.push_back(r.table.at("strain_axial")[i]);
    er.push_back(r.table.at("strain_radial")[i]);
    ep.push_back(r.table.at("strain_plate")[i]);
    ss.push_back(s[i]);
  }
  const double inf = 1e300;
  r.bagi = micro::fit_elastic_constants(ea, er, ss, -inf, inf);
  r.plate = micro::fit_elastic_constants(ep, er, ss, -inf, inf);
  return r;
}

}  // namespace ddem::test
