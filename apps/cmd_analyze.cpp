// `ddem analyze`: reads macro.csv, specimen_stats.csv and scenario.resolved.yaml of a run,
// fits E and nu over the linear range (micro::fit_elastic_constants) and prints them with
// their dimensionless forms (Eq. 51-54), Voigt's predictions (Eq. 44-48, 59) and the peak.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "ddem/analysis/micro_macro.hpp"
#include "ddem/io/scenario.hpp"

namespace {

namespace fs = std::filesystem;
using ddem::InputError;

/// A CSV table of numbers with a header line: column name -> values.
std::map<std::string, std::vector<double>> read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open " + path);
  std::string line;
  if (!std::getline(in, line)) throw InputError(path + " is empty");
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) names.push_back(cell);
  }
  std::map<std::string, std::vector<double>> table;
  for (const auto& n : names) table[n];
  for (int row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::size_t k = 0;
    for (std::string cell; std::getline(ss, cell, ','); ++k) {
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (k >= names.size() || end == cell.c_str())
        throw InputError(path + ":" + std::to_string(row) + ": expected " +
                         std::to_string(names.size()) + " numbers");
      table[names[k]].push_back(v);
    }
    if (k != names.size())
      throw InputError(path + ":" + std::to_string(row) + ": expected " +
                       std::to_string(names.size()) + " numbers, got " + std::to_string(k));
  }
  return table;
}

const std::vector<double>& column(const std::map<std::string, std::vector<double>>& t,
                                  const std::string& name, const std::string& path) {
  const auto it = t.find(name);
  if (it == t.end()) throw InputError(path + " has no column '" + name + "'");
  return it->second;
}

double parse_number(const std::string& text, const std::string& what) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(v))
    throw InputError(what + ": expected a number, got '" + text + "'");
  return v;
}

int analyze(int argc, char** argv) {
  std::string dir;
  bool range_given = false;
  double lo = 0, hi = 0;
  std::string strain = "bagi";
  std::string json_path;
  for (int k = 2; k < argc; ++k) {
    const std::string arg = argv[k];
    if (arg == "--json") {
      if (k + 1 >= argc) throw InputError("--json needs a file name");
      json_path = argv[++k];
      if (json_path.empty()) throw InputError("--json needs a file name");
    } else if (arg == "--range") {
      if (k + 2 >= argc) throw InputError("--range needs two strains LO HI");
      lo = parse_number(argv[k + 1], "--range LO");
      hi = parse_number(argv[k + 2], "--range HI");
      k += 2;
      range_given = true;
    } else if (arg == "--strain") {
      if (k + 1 >= argc) throw InputError("--strain needs bagi or plate");
      strain = argv[++k];
      if (strain != "bagi" && strain != "plate")
        throw InputError("--strain: expected bagi or plate, got '" + strain + "'");
    } else if (!arg.empty() && arg[0] == '-') {
      throw InputError("unknown option '" + arg + "'");
    } else if (dir.empty()) {
      dir = arg;
    } else {
      throw InputError("unexpected argument '" + arg + "'");
    }
  }
  if (dir.empty()) throw InputError("analyze needs a run directory");
  const std::string yaml = dir + "/scenario.resolved.yaml";
  if (!fs::is_directory(dir) || !fs::exists(yaml))
    throw InputError("'" + dir + "' is not a run directory (no scenario.resolved.yaml)");
  const std::string macro_path = dir + "/macro.csv";
  const std::string stats_path = dir + "/specimen_stats.csv";
  if (!fs::exists(macro_path) || !fs::exists(stats_path))
    throw InputError("'" + dir +
                     "' has no macro data (macro.csv, specimen_stats.csv): add a `macro` section "
                     "to the scenario");
  const ddem::Scenario sc = ddem::parse_scenario(yaml);
  const auto table = read_csv(macro_path);
  const auto stats = read_csv(stats_path);
  auto stat = [&](const char* name) {
    const auto& v = column(stats, name, stats_path);
    if (v.empty()) throw InputError(stats_path + " has no values");
    return v[0];
  };
  const std::vector<double>& stress = column(table, "stress_plate", macro_path);
  const std::vector<double>& ea = column(table, "strain_axial", macro_path);
  const std::vector<double>& er = column(table, "strain_radial", macro_path);
  const std::vector<double>& ep = column(table, "strain_plate", macro_path);
  const std::vector<double>& avg = column(table, "stress_avg", macro_path);
  if (stress.size() < 2) throw InputError(macro_path + " has fewer than 2 rows");
  const std::vector<double>& ex = strain == "bagi" ? ea : ep;

  // The loading branch up to the peak plate stress.
  const std::size_t ipk =
      static_cast<std::size_t>(std::max_element(stress.begin(), stress.end()) - stress.begin());
  const double peak = stress[ipk];
  if (!(peak > 0)) throw InputError(macro_path + ": the specimen is never compressed");
  std::vector<double> xs, rs, ss, ps;
  for (std::size_t i = 0; i <= ipk; ++i) {
    const bool in = range_given ? ex[i] >= std::min(lo, hi) && ex[i] <= std::max(lo, hi)
                                : stress[i] >= 0.1 * peak && stress[i] <= 0.5 * peak;
    if (!in) continue;
    xs.push_back(ex[i]);
    rs.push_back(er[i]);
    ss.push_back(stress[i]);
    ps.push_back(ep[i]);
  }
  if (xs.size() < 2)
    throw InputError(std::to_string(xs.size()) + " samples in the linear range of " + macro_path +
                     ", need at least 2 (record more often with macro.every, or give --range)");
  constexpr double inf = std::numeric_limits<double>::infinity();
  const ddem::micro::ElasticFit fit = ddem::micro::fit_elastic_constants(xs, rs, ss, -inf, inf);
  const ddem::micro::ElasticFit fit_plate =
      ddem::micro::fit_elastic_constants(ps, rs, ss, -inf, inf);

  const double np = stat("particles"), nc_count = stat("contacts"), nc = stat("coordination");
  const double e = stat("porosity"), rho = stat("mean_radius"), rho2 = stat("mean_square_radius");
  const double volume = stat("volume");
  const ddem::MaterialSpec& m = sc.material;
  const double r = m.kt_over_kn;
  const double e_hat = ddem::micro::dimensionless_youngs_modulus(fit.E, rho, m.kn, nc, e);
  const double voigt_E = ddem::micro::voigt_youngs_modulus(m.kn, r, nc_count, volume, rho2);
  const double voigt_E_eq =
      ddem::micro::voigt_youngs_modulus_packing(m.kn, r, nc, e, rho);  // Eq. 48
  const double voigt_nu = ddem::micro::voigt_poisson_ratio(r);
  const double voigt_e_hat = ddem::micro::dimensionless_youngs_modulus(voigt_E, rho, m.kn, nc, e);

  std::printf("ddem analyze: %s (%zu rows of macro.csv)\n", dir.c_str(), stress.size());
  std::printf("  specimen: N_p %.0f, N_c %.0f, n_c %.4f (Eq. 46), porosity e %.4f,\n", np, nc_count,
              nc, e);
  std::printf("            mean radius %.6e m, mean square radius %.6e m^2 (Eq. 59)\n", rho, rho2);
  std::printf("  material: k_n %.6e N/m, r = k_t/k_n %.4g, %s", m.kn, r,
              m.deformable ? "deformable" : "rigid");
  if (m.deformable)
    std::printf(", E_p %.6e Pa, nu_p %.4g, k_n/(E_p rho) %.4g", m.E_p, m.nu_p,
                m.kn / (m.E_p * rho));
  std::printf("\n");
  if (range_given)
    std::printf("  linear range: %s strain in [%g, %g], %zu samples before the peak\n",
                strain.c_str(), std::min(lo, hi), std::max(lo, hi), xs.size());
  else
    std::printf("  linear range: plate stress in [10%%, 50%%] of the peak, %zu samples\n",
                xs.size());
  std::printf("  E = %.6e Pa (%s strain), correlation %.6f\n", fit.E, strain.c_str(),
              fit.stress_strain.correlation);
  std::printf("  E_plate = %.6e Pa (plate strain, Eq. 57), correlation %.6f\n", fit_plate.E,
              fit_plate.stress_strain.correlation);
  std::printf("  nu = %.6f (Bagi radial vs %s axial strain, Eq. 56), correlation %.6f\n", fit.nu,
              strain.c_str(), fit.lateral.correlation);
  std::printf(
      "  E_hat = E rho/(k_n n_c (1-e)) = %.6f (Eq. 51/53);  Voigt %.6f (Eq. 44 + 59), "
      "%.6f (Eq. 48)\n",
      e_hat, voigt_e_hat, ddem::micro::voigt_phi_E(r));
  std::printf("  Voigt E = %.6e Pa (Eq. 44 with Eq. 59), %.6e Pa (Eq. 48, equal radii)\n", voigt_E,
              voigt_E_eq);
  std::printf("  nu_hat = %.6f (Eq. 52/54);  Voigt nu %.6f (Eq. 45)\n", fit.nu, voigt_nu);
  std::printf("  E / E_Voigt = %.4f, nu - nu_Voigt = %+.4f\n", fit.E / voigt_E, fit.nu - voigt_nu);
  std::printf(
      "  peak stress = %.6e Pa (plate, Eq. 55) at plate strain %.6e, Bagi strain %.6e; "
      "averaged %.6e Pa\n",
      peak, ep[ipk], ea[ipk], avg[ipk]);

  if (!json_path.empty()) {
    // Every printed value, at full precision, for scripts (micro_macro_sweep.py).
    std::ofstream js(json_path);
    if (!js) throw InputError("cannot write --json file '" + json_path + "'");
    js << std::setprecision(17);
    auto num = [&](const char* key, double v, bool last = false) {
      js << "  \"" << key << "\": ";
      if (std::isfinite(v))
        js << v;
      else
        js << "null";
      js << (last ? "\n" : ",\n");
    };
    auto str = [&](const char* key, const std::string& v) {
      std::string q;
      for (const char c : v) {
        if (c == '"' || c == '\\') q += '\\';
        if (static_cast<unsigned char>(c) >= 0x20) q += c;
      }
      js << "  \"" << key << "\": \"" << q << "\",\n";
    };
    js << "{\n";
    str("run_dir", dir);
    num("macro_rows", static_cast<double>(stress.size()));
    num("particles", np);
    num("contacts", nc_count);
    num("coordination", nc);
    num("porosity", e);
    num("mean_radius", rho);
    num("mean_square_radius", rho2);
    num("volume", volume);
    num("kn", m.kn);
    num("kt_over_kn", r);
    js << "  \"deformable\": " << (m.deformable ? "true" : "false") << ",\n";
    num("E_p", m.deformable ? m.E_p : std::numeric_limits<double>::quiet_NaN());
    num("nu_p", m.deformable ? m.nu_p : std::numeric_limits<double>::quiet_NaN());
    num("kn_over_Ep_rho",
        m.deformable ? m.kn / (m.E_p * rho) : std::numeric_limits<double>::quiet_NaN());
    str("range_kind", range_given ? "strain" : "stress_fraction");
    str("strain", strain);
    num("range_lo", range_given ? std::min(lo, hi) : 0.1);
    num("range_hi", range_given ? std::max(lo, hi) : 0.5);
    num("range_samples", static_cast<double>(xs.size()));
    num("E", fit.E);
    num("E_correlation", fit.stress_strain.correlation);
    num("E_plate", fit_plate.E);
    num("E_plate_correlation", fit_plate.stress_strain.correlation);
    num("nu", fit.nu);
    num("nu_correlation", fit.lateral.correlation);
    num("E_hat", e_hat);
    num("voigt_E_hat", voigt_e_hat);
    num("voigt_phi_E", ddem::micro::voigt_phi_E(r));
    num("voigt_E", voigt_E);
    num("voigt_E_eq48", voigt_E_eq);
    num("voigt_nu", voigt_nu);
    num("E_over_voigt_E", fit.E / voigt_E);
    num("nu_minus_voigt_nu", fit.nu - voigt_nu);
    num("peak_stress", peak);
    num("peak_strain_plate", ep[ipk]);
    num("peak_strain_bagi", ea[ipk]);
    num("peak_stress_avg", avg[ipk], true);
    js << "}\n";
    if (!js) throw InputError("cannot write --json file '" + json_path + "'");
  }
  return 0;
}

}  // namespace

namespace ddem::cli {

int analyze_command(int argc, char** argv) {
  try {
    return analyze(argc, argv);
  } catch (const InputError& e) {
    std::fprintf(stderr, "ddem: error: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "ddem: error: %s\n", e.what());
    return 2;
  }
}

}  // namespace ddem::cli
