#pragma once
// Uniaxial compression measurements of a run (paper Section 5.2, Eq. 42, 55-58): the scenario's
// `macro` section names the loading plate and the base wall of a cylindrical specimen; every
// `macro.every` steps the run records, in macro.csv, the axial stress from the plate force
// (Eq. 55) and by averaging (Eq. 42), Bagi's axial and radial strains (Eq. 43, 56, 58), the
// plate-displacement strain (Eq. 57) and Poisson's ratio.
//
// Signs in macro.csv (as in the paper's figures): compression positive for every stress and
// strain, i.e. the negatives of the library's tension-positive tensors. A shortening gives a
// positive axial strain, a lateral expansion a negative radial strain, and nu = -eps_r / eps_a
// holds unchanged.
//
// Two layers: uniaxial_sample() is a stateless function of already reduced quantities;
// UniaxialRecorder (infrastructure) owns the Bagi triangulation and the CSV writer.
#include <mpi.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ddem/analysis/bagi_strain.hpp"
#include "ddem/analysis/micro_macro.hpp"
#include "ddem/io/output.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"

namespace ddem {

/// One row of macro.csv (compression positive, see above).
struct UniaxialSample {
  double time = 0;             ///< s
  double force_plate = 0;      ///< force of the particles on the plate against its normal, N
  double force_base = 0;       ///< the same for the base wall, N
  double height = 0;           ///< current wall distance H = H0 - Delta H, m
  double stress_plate = 0;     ///< Eq. 55: force_plate / (pi D^2 / 4), Pa
  double stress_avg = 0;       ///< -sigma_aa, particle-stress form incl. the wall contacts, Pa
  double stress_avg_pp = 0;    ///< -sigma_aa of Eq. 42 over the particle pairs only, Pa
  double stress_rel_diff = 0;  ///< stress_avg / stress_plate - 1 (0 if stress_plate = 0), -
  double strain_plate = 0;     ///< Eq. 57: Delta H / H0, -
  double strain_axial = 0;     ///< Bagi, Eq. 58: -eps_aa, -
  double strain_radial = 0;    ///< Bagi, Eq. 58: -(eps_bb + eps_cc) / 2 over the other axes, -
  double poisson = 0;          ///< Eq. 56: -strain_radial / strain_axial (0 if no strain), -
};

/// Column names of macro.csv, in the order of uniaxial_row().
std::vector<std::string> uniaxial_columns();
/// The values of `s` plus step, bonds broken and intact, in column order.
std::vector<double> uniaxial_row(const UniaxialSample& s, std::int64_t step, double bonds_broken,
                                 double bonds_intact);

/// Stateless: a sample from the reduced quantities. `axis` 0..2; forces on plate and base (N,
/// compression positive), H0 (m), shortening Delta H (m, > 0 shortens), diameter D (m), the
/// averaged stress (Pa, tension positive, over V = pi D^2 / 4 (H0 - Delta H)) and Bagi's
/// strain (tension positive).
UniaxialSample uniaxial_sample(double time, int axis, double force_plate, double force_base,
                               double height0, double shortening, double diameter,
                               const micro::AverageStress& stress, const Sym3& bagi_strain);

/// Specimen figures the analysis needs (written once to specimen_stats.csv).
struct UniaxialSpecimen {
  std::int64_t particles = 0;
  std::int64_t contacts = 0;        ///< N_c: bonded pairs at t = 0 (active pairs if no bonds)
  double coordination = 0;          ///< Eq. 46: 2 N_c / N_p
  double porosity = 0;              ///< 1 - sum 4/3 pi rho^3 / V0
  double mean_radius = 0;           ///< m
  double mean_square_radius = 0;    ///< Eq. 59, m^2
  double mean_cube_radius = 0;      ///< m^3
  double diameter = 0, height = 0;  ///< the cylinder, m
  double volume = 0;                ///< V0 = pi D^2 / 4 H0, m^3
};

/// Records a run's uniaxial measurements. Collective construction and record().
class UniaxialRecorder {
 public:
  /// Resolves the cylinder (auto: bounding cylinder of the spheres about the axis through the
  /// centre of their bounding box; height the wall distance at t = 0), triangulates the
  /// reference centres once (ParallelBagiStrain), opens `dir`/macro.csv (continued after
  /// `resume_step` >= 0 for a restart) and, on a fresh start, writes `dir`/specimen_stats.csv.
  /// Throws InputError if the walls are not parallel and facing each other along the axis.
  UniaxialRecorder(MPI_Comm comm, const Simulation& sim, const MacroSpec& spec,
                   const std::string& dir, std::int64_t resume_step, const Diagnostics& d0);
  /// Collective: samples the current state (forces of the current step) and writes a row.
  const UniaxialSample& record(const Simulation& sim, const Diagnostics& d);
  const UniaxialSpecimen& specimen() const { return specimen_; }
  /// The largest plate stress recorded so far and the sample it occurred at.
  const UniaxialSample& peak() const { return peak_; }
  int every() const { return spec_.every; }

 private:
  MacroSpec spec_;
  std::size_t plate_ = 0, base_ = 0;  // wall indices
  UniaxialSpecimen specimen_;
  ParallelBagiStrain bagi_;
  std::unique_ptr<TimeSeriesWriter> writer_;
  UniaxialSample last_, peak_;
};

/// Lines for summary.txt: the cylinder, the peak plate stress (Eq. 55) and the strains there.
std::string uniaxial_summary(const UniaxialRecorder& r);

/// specimen_stats.csv: a header line of the field names and one line of values (SI units).
std::string format_uniaxial_specimen_csv(const UniaxialSpecimen& s);

}  // namespace ddem
