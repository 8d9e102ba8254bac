#include "ddem/specimen/specimen.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>

#include "ddem/core/random.hpp"
#include "ddem/specimen/packing.hpp"
#include "ddem/specimen/specimen_io.hpp"

namespace ddem {

namespace {

// Randomised radii and jittered centres, before placement. Four draws per particle in generation
// order: radius factor, then x, y, z jitter, all four whichever options are on. std::fma makes the
// rounding explicit, so no compiler contraction of a * b + c can change the bits.
void randomise(SpecimenParticles& s, const LatticeSpec& spec, double spacing) {
  if (spec.jitter == 0 && spec.radius_variation == 0) return;  // the perfect lattice, untouched
  SplitMix64 rng(spec.seed);
  const double amplitude = spec.jitter * spacing;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double ur = rng.symmetric();
    const double ux = rng.symmetric(), uy = rng.symmetric(), uz = rng.symmetric();
    if (spec.radius_variation != 0) s.radius[i] *= std::fma(spec.radius_variation, ur, 1.0);
    if (spec.jitter != 0) {
      Vec3& x = s.x[i];
      x.x = std::fma(amplitude, ux, x.x);
      x.y = std::fma(amplitude, uy, x.y);
      x.z = std::fma(amplitude, uz, x.z);
    }
  }
}

// A cell as it appears in messages: quoted, and cut short if it is long.
std::string quoted(const std::string& cell) {
  constexpr std::size_t kMax = 40;
  return "'" + (cell.size() <= kMax ? cell : cell.substr(0, kMax) + "...") + "'";
}

void place(SpecimenParticles& s, const LatticeSpec& spec) {
  if (s.x.empty()) return;
  Vec3 lo = s.x[0], hi = s.x[0];
  for (const auto& x : s.x)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], x[k]);
      hi[k] = std::max(hi[k], x[k]);
    }
  Vec3 shift;
  if (spec.placement == Placement::origin) {
    shift = spec.origin - lo;
  } else {  // centred_xy
    shift = {-0.5 * (lo.x + hi.x), -0.5 * (lo.y + hi.y), -lo.z};
  }
  for (auto& x : s.x) x += shift;
}

}  // namespace

SpecimenParticles generate_lattice(const LatticeSpec& spec) {
  SpecimenParticles s;
  const double rho = spec.radius;
  const auto [nx, ny, nz] = spec.counts;
  double a = 0;  // the spacing used: SC centre distance, BCC/FCC cell size
  auto add = [&](double x, double y, double z) {
    s.x.push_back({x, y, z});
    s.radius.push_back(rho);
  };
  switch (spec.type) {
    case LatticeType::simple_cubic:
      a = spec.spacing > 0 ? spec.spacing : 2.0 * rho;
      for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
          for (int i = 0; i < nx; ++i) add(i * a, j * a, k * a);
      break;
    case LatticeType::body_centred_cubic:
      a = spec.spacing > 0 ? spec.spacing : 4.0 * rho / std::sqrt(3.0);
      // Layer by layer along z: corner layers at k a, centre layers at (k + 1/2) a.
      for (int k = 0; k < nz; ++k) {
        for (int j = 0; j < ny; ++j)
          for (int i = 0; i < nx; ++i) add(i * a, j * a, k * a);
        if (k + 1 < nz)
          for (int j = 0; j + 1 < ny; ++j)
            for (int i = 0; i + 1 < nx; ++i) add((i + 0.5) * a, (j + 0.5) * a, (k + 0.5) * a);
      }
      break;
    case LatticeType::face_centred_cubic:
      a = spec.spacing > 0 ? spec.spacing : 2.0 * std::sqrt(2.0) * rho;
      for (int k = 0; k <= 2 * (nz - 1); ++k)
        for (int j = 0; j <= 2 * (ny - 1); ++j)
          for (int i = 0; i <= 2 * (nx - 1); ++i)
            if ((i + j + k) % 2 == 0) add(0.5 * i * a, 0.5 * j * a, 0.5 * k * a);
      break;
    default:  // only a value cast from outside the enum
      throw InputError("specimen.lattice.type: unknown lattice " +
                       std::to_string(static_cast<int>(spec.type)));
  }
  if (!(spec.jitter >= 0 && spec.jitter < 0.5))
    throw InputError("specimen.lattice.jitter: expected a number in [0, 0.5), got " +
                     std::to_string(spec.jitter));
  if (!(spec.radius_variation >= 0 && spec.radius_variation < 1))
    throw InputError("specimen.lattice.radius_variation: expected a number in [0, 1), got " +
                     std::to_string(spec.radius_variation));
  randomise(s, spec, a);
  place(s, spec);
  return s;
}

SpecimenParticles read_particle_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open particle file '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError("cannot read particle file '" + path + "'");
  return parse_particle_csv(text.str(), path);
}

namespace {

/// Names of the CSV columns, so that messages can say "column 3 (z)" rather than a bare number.
constexpr const char* kColumn[] = {"x", "y", "z", "radius", "id"};

/// Column k (0-based) named as in messages: "column 3 (z)".
std::string column_name(std::size_t k) {
  return "column " + std::to_string(k + 1) + (k < 5 ? std::string(" (") + kColumn[k] + ")" : "");
}

/// Cells between commas, trimmed; a trailing comma makes an empty last cell, so that it is
/// reported as a non-number instead of silently dropped.
std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> cells;
  for (std::size_t start = 0;;) {
    const auto comma = line.find(',', start);
    const std::string cell = line.substr(start, comma == std::string::npos ? comma : comma - start);
    const auto b = cell.find_first_not_of(" \t"), e = cell.find_last_not_of(" \t");
    cells.push_back(b == std::string::npos ? std::string() : cell.substr(b, e - b + 1));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return cells;
}

/// The leading cells that parse as numbers: fewer than the cells marks a header or a bad cell.
std::vector<double> leading_numbers(const std::vector<std::string>& cells) {
  std::vector<double> values;
  for (const auto& cell : cells) {
    double v = 0;
    const auto res = std::from_chars(cell.data(), cell.data() + cell.size(), v);
    if (cell.empty() || res.ec != std::errc() || res.ptr != cell.data() + cell.size()) break;
    values.push_back(v);
  }
  return values;
}

/// Checks a data row's values one by one, so that the first bad column is the one reported.
void check_row_values(const std::vector<double>& values, const std::vector<std::string>& cells,
                      const std::string& where) {
  for (std::size_t k = 0; k < values.size(); ++k)
    if (!std::isfinite(values[k]))
      throw InputError(where + column_name(k) + ": expected a finite number, got " +
                       quoted(cells[k]));
  if (!(values[3] > 0))
    throw InputError(where + column_name(3) + ": expected a number > 0 (m), got " +
                     quoted(cells[3]));
}

/// Reorders the rows by their id column, which must be a permutation of 0..n-1, so that the
/// particle index is the one the file names rather than its row order.
SpecimenParticles order_by_id(const SpecimenParticles& s, const std::vector<long long>& ids,
                              const std::vector<int>& id_lines, const std::string& path) {
  const std::size_t n = s.x.size();
  std::vector<long long> order(n, -1);
  for (std::size_t r = 0; r < n; ++r) {
    if (ids[r] >= static_cast<long long>(n) || order[ids[r]] >= 0)
      throw InputError(path + ":" + std::to_string(id_lines[r]) +
                       ": id: expected a permutation of 0.." + std::to_string(n - 1) + ", got id " +
                       std::to_string(ids[r]) +
                       (ids[r] >= static_cast<long long>(n) ? " (out of range)" : " (repeated)"));
    order[ids[r]] = static_cast<long long>(r);
  }
  SpecimenParticles sorted;
  for (std::size_t i = 0; i < n; ++i) {
    sorted.x.push_back(s.x[order[i]]);
    sorted.radius.push_back(s.radius[order[i]]);
  }
  return sorted;
}

}  // namespace

SpecimenParticles parse_particle_csv(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  SpecimenParticles s;
  std::vector<long long> ids;
  std::vector<int> id_lines;  // line of each id, for messages
  std::string line;
  int line_no = 0;
  bool seen_data = false, seen_header_or_data = false;
  std::size_t columns = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::vector<std::string> cells = split_cells(line);
    const std::vector<double> values = leading_numbers(cells);
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    if (values.size() < cells.size()) {
      if (!seen_header_or_data) {  // the first line may be a header
        seen_header_or_data = true;
        continue;
      }
      const std::size_t k = values.size();
      throw InputError(where + column_name(k) + ": expected a number, got " + quoted(cells[k]) +
                       " (rows are x,y,z,radius[,id])");
    }
    if (values.size() != 4 && values.size() != 5)
      throw InputError(where + "expected 4 or 5 columns (x,y,z,radius[,id]), got " +
                       std::to_string(values.size()));
    if (seen_data && values.size() != columns)
      throw InputError(where + "expected " + std::to_string(columns) +
                       " columns like the first row, got " + std::to_string(values.size()));
    columns = values.size();
    seen_data = true;
    seen_header_or_data = true;
    check_row_values(values, cells, where);
    s.x.push_back({values[0], values[1], values[2]});
    s.radius.push_back(values[3]);
    if (values.size() == 5) {
      // Bounded before the conversion: a double beyond long long's range is undefined to cast.
      const double id = values[4];
      if (!(id >= 0 && id <= 0x1p53 && id == std::floor(id)))
        throw InputError(where + column_name(4) + ": expected an integer in [0, 2^53], got " +
                         quoted(cells[4]));
      ids.push_back(static_cast<long long>(id));
      id_lines.push_back(line_no);
    }
  }
  if (s.x.empty()) throw InputError(path + ": expected at least one particle row, found none");
  if (!ids.empty()) return order_by_id(s, ids, id_lines, path);
  return s;
}

SpecimenParticles build_specimen(const SpecimenSpec& spec,
                                 const PackingProgressCallback& progress) {
  if (spec.lattice) return generate_lattice(*spec.lattice);
  if (spec.packing) return generate_packing(*spec.packing, progress).particles;
  return read_specimen_file(spec.file);
}

}  // namespace ddem
