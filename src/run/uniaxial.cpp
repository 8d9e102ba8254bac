#include "ddem/run/uniaxial.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "io/text_file.hpp"

namespace ddem {

namespace {

constexpr double kPi = 3.14159265358979323846;

double diagonal(const Sym3& s, int axis) { return axis == 0 ? s.xx : axis == 1 ? s.yy : s.zz; }
double component(const Vec3& v, int axis) { return axis == 0 ? v.x : axis == 1 ? v.y : v.z; }

std::size_t wall_index(const Scenario& sc, const std::string& name) {
  for (std::size_t w = 0; w < sc.walls.size(); ++w)
    if (sc.walls[w].name == name) return w;
  throw InputError(sc.where("macro") + ": key 'macro': no wall named '" + name + "'");
}

}  // namespace

std::vector<std::string> uniaxial_columns() {
  return {"time",         "step",          "force_plate",   "force_base",      "height",
          "stress_plate", "stress_avg",    "stress_avg_pp", "stress_rel_diff", "strain_plate",
          "strain_axial", "strain_radial", "poisson",       "bonds_broken",    "bonds_intact"};
}

std::vector<double> uniaxial_row(const UniaxialSample& s, std::int64_t step, double bonds_broken,
                                 double bonds_intact) {
  return {s.time,
          static_cast<double>(step),
          s.force_plate,
          s.force_base,
          s.height,
          s.stress_plate,
          s.stress_avg,
          s.stress_avg_pp,
          s.stress_rel_diff,
          s.strain_plate,
          s.strain_axial,
          s.strain_radial,
          s.poisson,
          bonds_broken,
          bonds_intact};
}

UniaxialSample uniaxial_sample(double time, int axis, double force_plate, double force_base,
                               double height0, double shortening, double diameter,
                               const micro::AverageStress& stress, const Sym3& bagi_strain) {
  UniaxialSample s;
  s.time = time;
  s.force_plate = force_plate;
  s.force_base = force_base;
  s.height = height0 - shortening;
  s.stress_plate = micro::uniaxial_stress(force_plate, diameter);  // Eq. 55
  s.stress_avg = -diagonal(stress.particles, axis);
  s.stress_avg_pp = -diagonal(stress.contacts, axis);  // Eq. 42
  s.stress_rel_diff = s.stress_plate != 0 ? s.stress_avg / s.stress_plate - 1 : 0.0;
  s.strain_plate = -micro::axial_strain_from_shortening(shortening, height0);  // Eq. 57
  const double axial = diagonal(bagi_strain, axis);
  const double trace = bagi_strain.xx + bagi_strain.yy + bagi_strain.zz;
  s.strain_axial = -axial;                                                    // Eq. 58
  s.strain_radial = -0.5 * (trace - axial);                                   // Eq. 58
  s.poisson = s.strain_axial != 0 ? -s.strain_radial / s.strain_axial : 0.0;  // Eq. 56
  return s;
}

std::string format_uniaxial_specimen_csv(const UniaxialSpecimen& s) {
  char line[512];
  std::snprintf(line, sizeof line,
                "particles,contacts,coordination,porosity,mean_radius,mean_square_radius,"
                "mean_cube_radius,diameter,height,volume\n"
                "%lld,%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                static_cast<long long>(s.particles), static_cast<long long>(s.contacts),
                s.coordination, s.porosity, s.mean_radius, s.mean_square_radius, s.mean_cube_radius,
                s.diameter, s.height, s.volume);
  return line;
}

std::string uniaxial_summary(const UniaxialRecorder& r) {
  const UniaxialSpecimen& s = r.specimen();
  const UniaxialSample& pk = r.peak();
  char line[512];
  std::snprintf(line, sizeof line,
                "  macro: cylinder D %.6g m, H %.6g m, %lld particles, n_c %.4g, porosity %.4g\n"
                "  peak axial stress (plate, Eq. 55) %.6e Pa at t = %.6g s: plate strain %.6e, "
                "Bagi axial %.6e, radial %.6e; averaged stress %.6e Pa (%+.3f%%)\n",
                s.diameter, s.height, static_cast<long long>(s.particles), s.coordination,
                s.porosity, pk.stress_plate, pk.time, pk.strain_plate, pk.strain_axial,
                pk.strain_radial, pk.stress_avg, 100 * pk.stress_rel_diff);
  return line;
}

UniaxialRecorder::UniaxialRecorder(MPI_Comm comm, const Simulation& sim, const MacroSpec& spec,
                                   const std::string& dir, std::int64_t resume_step,
                                   const Diagnostics& d0)
    : spec_(spec),
      plate_(wall_index(sim.scenario(), spec.plate)),
      base_(wall_index(sim.scenario(), spec.base)),
      bagi_(comm, sim.particles()) {
  const Scenario& sc = sim.scenario();
  const WallSpec& plate = sc.walls[plate_];
  const WallSpec& base = sc.walls[base_];
  const int a = spec.axis, b = (a + 1) % 3, c = (a + 2) % 3;
  if (std::abs(std::abs(component(base.normal, a)) - 1) > 1e-9 ||
      norm(plate.normal + base.normal) > 1e-9)
    throw InputError(sc.where("macro") + ": key 'macro': the walls '" + plate.name + "' and '" +
                     base.name + "' must face each other with normals along the macro axis");
  const double h0 = dot(plate.point - base.point, base.normal);
  if (!(h0 > 0))
    throw InputError(sc.where("macro") + ": key 'macro': the plate '" + plate.name +
                     "' is not on the particle side of '" + base.name + "'");

  const ParticleStore& p = sim.particles();
  // Bounding box across the axis, then the bounding cylinder about its centre.
  double lo[2] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  double hi[2] = {-lo[0], -lo[1]};
  double sums[5] = {0, 0, 0, 0, 0};  // N, rho, rho^2, rho^3, solid volume
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const double r = p.radius[i];
    lo[0] = std::min(lo[0], component(p.x0[i], b) - r);
    lo[1] = std::min(lo[1], component(p.x0[i], c) - r);
    hi[0] = std::max(hi[0], component(p.x0[i], b) + r);
    hi[1] = std::max(hi[1], component(p.x0[i], c) + r);
    sums[0] += 1, sums[1] += r, sums[2] += r * r, sums[3] += r * r * r;
    sums[4] += 4.0 / 3.0 * kPi * r * r * r;
  }
  double glo[2], ghi[2], gsum[5];
  MPI_Allreduce(lo, glo, 2, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(hi, ghi, 2, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(sums, gsum, 5, MPI_DOUBLE, MPI_SUM, comm);
  double diameter = spec.diameter, height = spec.height;
  if (!(diameter > 0)) {
    const double cb = 0.5 * (glo[0] + ghi[0]), cc = 0.5 * (glo[1] + ghi[1]);
    double reach = 0;
    for (std::size_t i = 0; i < p.n_owned; ++i)
      reach = std::max(
          reach, std::hypot(component(p.x0[i], b) - cb, component(p.x0[i], c) - cc) + p.radius[i]);
    double greach = 0;
    MPI_Allreduce(&reach, &greach, 1, MPI_DOUBLE, MPI_MAX, comm);
    diameter = 2 * greach;
    height = h0;
  }
  spec_.diameter = diameter;
  spec_.height = height;
  if (spec_.every <= 0) spec_.every = 1;  // the runner passes the resolved cadence

  UniaxialSpecimen& s = specimen_;
  s.particles = static_cast<std::int64_t>(gsum[0]);
  s.contacts = d0.bonds_intact > 0 ? d0.bonds_intact : d0.contacts_active;
  s.coordination = micro::coordination_number(static_cast<double>(s.contacts), gsum[0]);
  s.mean_radius = gsum[1] / gsum[0];
  s.mean_square_radius = gsum[2] / gsum[0];
  s.mean_cube_radius = gsum[3] / gsum[0];
  s.diameter = diameter;
  s.height = height;
  s.volume = kPi * diameter * diameter / 4 * height;
  s.porosity = 1 - gsum[4] / s.volume;

  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (resume_step < 0) {
    write_text_on_rank0(comm, dir + "/specimen_stats.csv", format_uniaxial_specimen_csv(s),
                        "specimen statistics");
    writer_ = std::make_unique<TimeSeriesWriter>(comm, dir + "/macro.csv", uniaxial_columns());
  } else {
    writer_ = std::make_unique<TimeSeriesWriter>(
        comm, dir + "/macro.csv", uniaxial_columns(),
        TimeSeriesWriter::Continue{"step", static_cast<double>(resume_step)});
  }
}

const UniaxialSample& UniaxialRecorder::record(const Simulation& sim, const Diagnostics& d) {
  const Scenario& sc = sim.scenario();
  // Force of the particles on each wall, against the wall's normal: positive in compression.
  const double fp = -dot(d.wall_force[plate_], sc.walls[plate_].normal);
  const double fb = -dot(d.wall_force[base_], sc.walls[base_].normal);
  // Both walls' travel is along their own normal, towards the particles.
  const double shortening = d.wall_travel[plate_] + d.wall_travel[base_];
  const double h0 = spec_.height;
  const double volume = kPi * spec_.diameter * spec_.diameter / 4 * (h0 - shortening);
  const micro::AverageStress stress = sim.average_stress(volume);
  const Sym3 strain = bagi_.strain(sim.particles());
  last_ =
      uniaxial_sample(d.time, spec_.axis, fp, fb, h0, shortening, spec_.diameter, stress, strain);
  writer_->row(uniaxial_row(last_, d.step, static_cast<double>(d.bonds_broken),
                            static_cast<double>(d.bonds_intact)));
  if (last_.stress_plate > peak_.stress_plate) peak_ = last_;
  return last_;
}

}  // namespace ddem
