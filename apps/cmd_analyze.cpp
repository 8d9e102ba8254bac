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
  // A FIFO or device in place of the run's CSV would block or never end: regular files only.
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw InputError(path + ": expected a regular file (a run's CSV output), got " +
                     (fs::exists(path, ec) ? "a special file or a directory" : "nothing there"));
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

/// The command line of `ddem analyze`, parsed before any file is touched.
struct Options {
  std::string dir;
  bool range_given = false;
  double lo = 0, hi = 0;
  std::string strain = "bagi";
  std::string json_path;
};

/// Parses `ddem analyze DIR [--range LO HI] [--strain bagi|plate] [--json FILE]`, so that a bad
/// command line is reported before the run directory is read.
Options parse_options(int argc, char** argv) {
  Options o;
  for (int k = 2; k < argc; ++k) {
    const std::string arg = argv[k];
    if (arg == "--json") {
      if (k + 1 >= argc) throw InputError("--json needs a file name");
      o.json_path = argv[++k];
      if (o.json_path.empty()) throw InputError("--json needs a file name");
    } else if (arg == "--range") {
      if (k + 2 >= argc) throw InputError("--range needs two strains LO HI");
      o.lo = parse_number(argv[k + 1], "--range LO");
      o.hi = parse_number(argv[k + 2], "--range HI");
      k += 2;
      o.range_given = true;
    } else if (arg == "--strain") {
      if (k + 1 >= argc) throw InputError("--strain needs bagi or plate");
      o.strain = argv[++k];
      if (o.strain != "bagi" && o.strain != "plate")
        throw InputError("--strain: expected bagi or plate, got '" + o.strain + "'");
    } else if (!arg.empty() && arg[0] == '-') {
      throw InputError("unknown option '" + arg + "'");
    } else if (o.dir.empty()) {
      o.dir = arg;
    } else {
      throw InputError("unexpected argument '" + arg + "'");
    }
  }
  if (o.dir.empty()) throw InputError("analyze needs a run directory");
  return o;
}

/// The files of a run that analyze reads.
struct RunFiles {
  std::string yaml, macro, stats;
};

/// Checks that `dir` is a run directory with macro data, so that a wrong path or a run without
/// a `macro` section gets a message saying so rather than a bare "cannot open".
RunFiles run_files(const std::string& dir) {
  RunFiles f;
  f.yaml = dir + "/scenario.resolved.yaml";
  if (!fs::is_directory(dir) || !fs::exists(f.yaml))
    throw InputError("'" + dir + "' is not a run directory (no scenario.resolved.yaml)");
  f.macro = dir + "/macro.csv";
  f.stats = dir + "/specimen_stats.csv";
  if (!fs::exists(f.macro) || !fs::exists(f.stats))
    throw InputError("'" + dir +
                     "' has no macro data (macro.csv, specimen_stats.csv): add a `macro` section "
                     "to the scenario");
  return f;
}

/// The samples of the loading branch (up to the peak plate stress) inside the linear range.
struct LinearRange {
  std::vector<double> xs, rs, ss, ps;  ///< fit strain, radial strain, stress, plate strain
  std::size_t ipk = 0;                 ///< row of the peak plate stress
  double peak = 0;                     ///< the peak plate stress, Pa
};

/// Selects the linear range of the loading branch: the given strain range, or else 10-50 % of
/// the peak stress, since only the branch before the peak is elastic.
LinearRange select_linear_range(const std::vector<double>& stress, const std::vector<double>& ex,
                                const std::vector<double>& er, const std::vector<double>& ep,
                                const Options& o, const std::string& macro_path) {
  LinearRange lr;
  lr.ipk =
      static_cast<std::size_t>(std::max_element(stress.begin(), stress.end()) - stress.begin());
  lr.peak = stress[lr.ipk];
  const double peak = lr.peak;
  if (!(peak > 0)) throw InputError(macro_path + ": the specimen is never compressed");
  for (std::size_t i = 0; i <= lr.ipk; ++i) {
    const bool in = o.range_given ? ex[i] >= std::min(o.lo, o.hi) && ex[i] <= std::max(o.lo, o.hi)
                                  : stress[i] >= 0.1 * peak && stress[i] <= 0.5 * peak;
    if (!in) continue;
    lr.xs.push_back(ex[i]);
    lr.rs.push_back(er[i]);
    lr.ss.push_back(stress[i]);
    lr.ps.push_back(ep[i]);
  }
  if (lr.xs.size() < 2)
    throw InputError(std::to_string(lr.xs.size()) + " samples in the linear range of " +
                     macro_path +
                     ", need at least 2 (record more often with macro.every, or give --range)");
  return lr;
}

/// The packing statistics of specimen_stats.csv that the dimensionless forms need.
struct SpecimenStats {
  double np, nc_count, nc, e, rho, rho2, volume;
};

/// Reads the first row of specimen_stats.csv, one named column at a time so that a missing
/// column is named in the message.
SpecimenStats read_specimen_stats(const std::map<std::string, std::vector<double>>& stats,
                                  const std::string& stats_path) {
  auto stat = [&](const char* name) {
    const auto& v = column(stats, name, stats_path);
    if (v.empty()) throw InputError(stats_path + " has no values");
    return v[0];
  };
  SpecimenStats st;
  st.np = stat("particles");
  st.nc_count = stat("contacts");
  st.nc = stat("coordination");
  st.e = stat("porosity");
  st.rho = stat("mean_radius");
  st.rho2 = stat("mean_square_radius");
  st.volume = stat("volume");
  return st;
}

/// Everything analyze reports, gathered once so that the text and the JSON cannot disagree.
struct Analysis {
  std::size_t rows = 0;     ///< rows of macro.csv
  std::size_t samples = 0;  ///< samples in the linear range
  ddem::micro::ElasticFit fit, fit_plate;
  SpecimenStats st{};
  double r = 0;  ///< k_t / k_n
  double e_hat = 0, voigt_E = 0, voigt_E_eq = 0, voigt_nu = 0, voigt_e_hat = 0;
  double peak = 0, peak_strain_plate = 0, peak_strain_bagi = 0, peak_stress_avg = 0;
};

/// Voigt's predictions (Eq. 44-48, 59) and the dimensionless modulus (Eq. 51-54), the
/// comparison the command exists for.
void compute_moduli(Analysis& a, const ddem::MaterialSpec& m) {
  const SpecimenStats& st = a.st;
  a.r = m.kt_over_kn;
  const double r = a.r;
  a.e_hat = ddem::micro::dimensionless_youngs_modulus(a.fit.E, st.rho, m.kn, st.nc, st.e);
  a.voigt_E = ddem::micro::voigt_youngs_modulus(m.kn, r, st.nc_count, st.volume, st.rho2);
  a.voigt_E_eq = ddem::micro::voigt_youngs_modulus_packing(m.kn, r, st.nc, st.e, st.rho);  // Eq. 48
  a.voigt_nu = ddem::micro::voigt_poisson_ratio(r);
  a.voigt_e_hat = ddem::micro::dimensionless_youngs_modulus(a.voigt_E, st.rho, m.kn, st.nc, st.e);
}

/// Prints the analysis for a reader, each value with the equation it comes from.
void print_report(const Options& o, const ddem::MaterialSpec& m, const Analysis& a) {
  const SpecimenStats& st = a.st;
  const double r = a.r;
  const std::string& strain = o.strain;
  std::printf("ddem analyze: %s (%zu rows of macro.csv)\n", o.dir.c_str(), a.rows);
  std::printf("  specimen: N_p %.0f, N_c %.0f, n_c %.4f (Eq. 46), porosity e %.4f,\n", st.np,
              st.nc_count, st.nc, st.e);
  std::printf("            mean radius %.6e m, mean square radius %.6e m^2 (Eq. 59)\n", st.rho,
              st.rho2);
  std::printf("  material: k_n %.6e N/m, r = k_t/k_n %.4g, %s", m.kn, r,
              m.deformable ? "deformable" : "rigid");
  if (m.deformable)
    std::printf(", E_p %.6e Pa, nu_p %.4g, k_n/(E_p rho) %.4g", m.E_p, m.nu_p,
                m.kn / (m.E_p * st.rho));
  std::printf("\n");
  if (o.range_given)
    std::printf("  linear range: %s strain in [%g, %g], %zu samples before the peak\n",
                strain.c_str(), std::min(o.lo, o.hi), std::max(o.lo, o.hi), a.samples);
  else
    std::printf("  linear range: plate stress in [10%%, 50%%] of the peak, %zu samples\n",
                a.samples);
  std::printf("  E = %.6e Pa (%s strain), correlation %.6f\n", a.fit.E, strain.c_str(),
              a.fit.stress_strain.correlation);
  std::printf("  E_plate = %.6e Pa (plate strain, Eq. 57), correlation %.6f\n", a.fit_plate.E,
              a.fit_plate.stress_strain.correlation);
  std::printf("  nu = %.6f (Bagi radial vs %s axial strain, Eq. 56), correlation %.6f\n", a.fit.nu,
              strain.c_str(), a.fit.lateral.correlation);
  std::printf(
      "  E_hat = E rho/(k_n n_c (1-e)) = %.6f (Eq. 51/53);  Voigt %.6f (Eq. 44 + 59), "
      "%.6f (Eq. 48)\n",
      a.e_hat, a.voigt_e_hat, ddem::micro::voigt_phi_E(r));
  std::printf("  Voigt E = %.6e Pa (Eq. 44 with Eq. 59), %.6e Pa (Eq. 48, equal radii)\n",
              a.voigt_E, a.voigt_E_eq);
  std::printf("  nu_hat = %.6f (Eq. 52/54);  Voigt nu %.6f (Eq. 45)\n", a.fit.nu, a.voigt_nu);
  std::printf("  E / E_Voigt = %.4f, nu - nu_Voigt = %+.4f\n", a.fit.E / a.voigt_E,
              a.fit.nu - a.voigt_nu);
  std::printf(
      "  peak stress = %.6e Pa (plate, Eq. 55) at plate strain %.6e, Bagi strain %.6e; "
      "averaged %.6e Pa\n",
      a.peak, a.peak_strain_plate, a.peak_strain_bagi, a.peak_stress_avg);
}

/// Writes every printed value, at full precision, for scripts (micro_macro_sweep.py).
void write_json(const Options& o, const ddem::MaterialSpec& m, const Analysis& a) {
  const std::string& json_path = o.json_path;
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
  const SpecimenStats& st = a.st;
  const double r = a.r;
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  js << "{\n";
  str("run_dir", o.dir);
  num("macro_rows", static_cast<double>(a.rows));
  num("particles", st.np);
  num("contacts", st.nc_count);
  num("coordination", st.nc);
  num("porosity", st.e);
  num("mean_radius", st.rho);
  num("mean_square_radius", st.rho2);
  num("volume", st.volume);
  num("kn", m.kn);
  num("kt_over_kn", r);
  js << "  \"deformable\": " << (m.deformable ? "true" : "false") << ",\n";
  num("E_p", m.deformable ? m.E_p : nan);
  num("nu_p", m.deformable ? m.nu_p : nan);
  num("kn_over_Ep_rho", m.deformable ? m.kn / (m.E_p * st.rho) : nan);
  str("range_kind", o.range_given ? "strain" : "stress_fraction");
  str("strain", o.strain);
  num("range_lo", o.range_given ? std::min(o.lo, o.hi) : 0.1);
  num("range_hi", o.range_given ? std::max(o.lo, o.hi) : 0.5);
  num("range_samples", static_cast<double>(a.samples));
  num("E", a.fit.E);
  num("E_correlation", a.fit.stress_strain.correlation);
  num("E_plate", a.fit_plate.E);
  num("E_plate_correlation", a.fit_plate.stress_strain.correlation);
  num("nu", a.fit.nu);
  num("nu_correlation", a.fit.lateral.correlation);
  num("E_hat", a.e_hat);
  num("voigt_E_hat", a.voigt_e_hat);
  num("voigt_phi_E", ddem::micro::voigt_phi_E(r));
  num("voigt_E", a.voigt_E);
  num("voigt_E_eq48", a.voigt_E_eq);
  num("voigt_nu", a.voigt_nu);
  num("E_over_voigt_E", a.fit.E / a.voigt_E);
  num("nu_minus_voigt_nu", a.fit.nu - a.voigt_nu);
  num("peak_stress", a.peak);
  num("peak_strain_plate", a.peak_strain_plate);
  num("peak_strain_bagi", a.peak_strain_bagi);
  num("peak_stress_avg", a.peak_stress_avg, true);
  js << "}\n";
  if (!js) throw InputError("cannot write --json file '" + json_path + "'");
}

int analyze(int argc, char** argv) {
  const Options o = parse_options(argc, argv);
  const RunFiles files = run_files(o.dir);
  const ddem::Scenario sc = ddem::parse_scenario(files.yaml);
  const auto table = read_csv(files.macro);
  const auto stats = read_csv(files.stats);
  const std::vector<double>& stress = column(table, "stress_plate", files.macro);
  const std::vector<double>& ea = column(table, "strain_axial", files.macro);
  const std::vector<double>& er = column(table, "strain_radial", files.macro);
  const std::vector<double>& ep = column(table, "strain_plate", files.macro);
  const std::vector<double>& avg = column(table, "stress_avg", files.macro);
  if (stress.size() < 2) throw InputError(files.macro + " has fewer than 2 rows");
  const std::vector<double>& ex = o.strain == "bagi" ? ea : ep;

  const LinearRange lr = select_linear_range(stress, ex, er, ep, o, files.macro);
  constexpr double inf = std::numeric_limits<double>::infinity();
  Analysis a;
  a.rows = stress.size();
  a.samples = lr.xs.size();
  a.fit = ddem::micro::fit_elastic_constants(lr.xs, lr.rs, lr.ss, -inf, inf);
  a.fit_plate = ddem::micro::fit_elastic_constants(lr.ps, lr.rs, lr.ss, -inf, inf);
  a.st = read_specimen_stats(stats, files.stats);
  compute_moduli(a, sc.material);
  a.peak = lr.peak;
  a.peak_strain_plate = ep[lr.ipk];
  a.peak_strain_bagi = ea[lr.ipk];
  a.peak_stress_avg = avg[lr.ipk];

  print_report(o, sc.material, a);
  if (!o.json_path.empty()) write_json(o, sc.material, a);
  return 0;
}

}  // namespace

namespace ddem::cli {

const char* const kAnalyzeHelp =
    "usage: ddem analyze RUN_DIR [--range LO HI] [--strain bagi|plate] [--json FILE]\n"
    "\n"
    "E and nu of a uniaxial compression run with a `macro` section (its macro.csv,\n"
    "specimen_stats.csv and scenario.resolved.yaml) over the linear range, their dimensionless\n"
    "forms, Voigt's estimates and the peak stress. Runs on the calling process only.\n"
    "\n"
    "options:\n"
    "  --range LO HI            the linear range as axial strains (compression positive);\n"
    "                           default the loading branch with the plate stress in 10-50% of\n"
    "                           the peak\n"
    "  --strain bagi|plate      the axial strain of the fit and of --range: Bagi's (default) or\n"
    "                           the plate strain\n"
    "  --json FILE              also write every printed value to FILE (JSON, full precision)\n"
    "  --help, -h               this help\n"
    "\n"
    "exit status: 0 done, 2 bad arguments, not a run directory, no macro data or too few\n"
    "samples in range\n";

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
