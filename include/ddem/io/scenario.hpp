#pragma once
// The scenario: everything a run needs, read from a YAML file and validated strictly.
// The key reference (names, units, defaults, ranges) is in README.md, section "Scenario reference";
// parse_scenario() is the one place that enforces it.
#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ddem/core/vec3.hpp"

namespace ddem {

/// Bad input: a message naming the file, the line, the key and what was expected.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An output that could not be written (a full disk, a file size limit, a vanished directory):
/// a message naming the file and the system's reason. Writers throw it collectively, on every
/// rank with the same message, having removed their temporary files; `ddem` prints it once and
/// exits with status 1. What was written before stays whole (every file is replaced by rename).
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Choice keys. Each is an enum, parsed once by parse_scenario(); its spelling in YAML, in the
// resolved scenario and in messages comes from one table, listed in the order messages name the
// options ("one of a | b | c").

/// One spelling of a choice: the enumerator and its YAML word.
template <class E>
struct ChoiceName {
  E value;
  std::string_view name;
};

/// Time integration of the particle strains (top-level `scheme`).
enum class Scheme {
  lagged,     ///< strains of the previous step (Eq. 37)
  converged,  ///< strains consistent with this step's forces (Eq. 32, PETSc SNES)
  /// `auto`: chosen at t = 0 from the lagged iteration matrix's spectrum (Simulation's
  /// SchemeChoice): lagged, relaxed lagged or converged.
  automatic
};
inline constexpr ChoiceName<Scheme> kSchemeNames[] = {
    {Scheme::lagged, "lagged"}, {Scheme::converged, "converged"}, {Scheme::automatic, "auto"}};

/// Lattice of a generated specimen (specimen.lattice.type).
enum class LatticeType { simple_cubic, body_centred_cubic, face_centred_cubic };
inline constexpr ChoiceName<LatticeType> kLatticeTypeNames[] = {
    {LatticeType::simple_cubic, "simple_cubic"},
    {LatticeType::body_centred_cubic, "body_centred_cubic"},
    {LatticeType::face_centred_cubic, "face_centred_cubic"}};

/// Where a lattice sits (specimen.lattice.placement); see LatticeSpec::placement.
enum class Placement { centred_xy, origin };
inline constexpr ChoiceName<Placement> kPlacementNames[] = {{Placement::centred_xy, "centred_xy"},
                                                            {Placement::origin, "origin"}};

/// Radius distribution of a packing (specimen.packing.radius.distribution).
enum class RadiusDistribution { uniform, normal, lognormal };
inline constexpr ChoiceName<RadiusDistribution> kRadiusDistributionNames[] = {
    {RadiusDistribution::uniform, "uniform"},
    {RadiusDistribution::normal, "normal"},
    {RadiusDistribution::lognormal, "lognormal"}};

/// Reference distance of a bond (material.bond.reference); see BondSpec::reference.
enum class BondReference { initial, touching };
inline constexpr ChoiceName<BondReference> kBondReferenceNames[] = {
    {BondReference::initial, "initial"}, {BondReference::touching, "touching"}};

/// The spelling table of each choice enum (found by overload on the enum type).
constexpr std::span<const ChoiceName<Scheme>> choice_names(Scheme) { return kSchemeNames; }

/// Converged scheme: the Newton Jacobian (top-level `converged.jacobian`).
enum class ConvergedJacobian {
  assembled,    ///< block-sparse Jacobian of Eq. 32 from the frozen contact set (6 x 6 blocks)
  matrix_free,  ///< finite-difference Jacobian-vector products (MatCreateSNESMF), no preconditioner
  /// the exact Jacobian applied contact by contact (its rank-one blocks, never stored), with the
  /// assembled block diagonal as preconditioner
  contact_operator
};
inline constexpr ChoiceName<ConvergedJacobian> kConvergedJacobianNames[] = {
    {ConvergedJacobian::assembled, "assembled"},
    {ConvergedJacobian::matrix_free, "matrix_free"},
    {ConvergedJacobian::contact_operator, "contact_operator"}};
constexpr std::span<const ChoiceName<ConvergedJacobian>> choice_names(ConvergedJacobian) {
  return kConvergedJacobianNames;
}
constexpr std::span<const ChoiceName<LatticeType>> choice_names(LatticeType) {
  return kLatticeTypeNames;
}
constexpr std::span<const ChoiceName<Placement>> choice_names(Placement) { return kPlacementNames; }
constexpr std::span<const ChoiceName<RadiusDistribution>> choice_names(RadiusDistribution) {
  return kRadiusDistributionNames;
}
constexpr std::span<const ChoiceName<BondReference>> choice_names(BondReference) {
  return kBondReferenceNames;
}

/// The YAML word of a choice ("lagged", "simple_cubic", ...).
template <class E>
requires requires(E e) { choice_names(e); }
std::string to_string(E value) {
  for (const auto& c : choice_names(value))
    if (c.value == value) return std::string(c.name);
  return "?";  // not reached: every enumerator is in its table
}

/// The choice spelled `word`, if it is one of the table's words (exact, case-sensitive).
template <class E>
std::optional<E> parse_choice(std::string_view word) {
  for (const auto& c : choice_names(E{}))
    if (c.name == word) return c.value;
  return std::nullopt;
}

/// Lattice generator (specimen.lattice).
struct LatticeSpec {
  LatticeType type = LatticeType::simple_cubic;
  std::array<int, 3> counts{1, 1, 1};  ///< cells (simple cubic: particles) along x, y, z, >= 1
  double radius = 0;                   ///< m, > 0
  double spacing = 0;  ///< centre distance of nearest SC neighbors, m; 0 -> 2 radius
  /// Where the specimen sits: "centred_xy" puts the x-y centre at 0 and the bottom layer at z = 0
  /// (the paper's Section 5.1 layout, symmetric about x = 0 and y = 0); "origin" puts the first
  /// particle centre at `origin`.
  Placement placement = Placement::centred_xy;
  Vec3 origin{};
  /// Randomisation (0 and 0: the perfect lattice, bit for bit). Per particle, in generation order,
  /// four numbers u in [-1, 1) are drawn from splitmix64(seed): the radius factor, then the x, y,
  /// z jitter; all four are drawn whenever either option is non-zero. Jitter is applied before
  /// placement. Same seed -> bitwise identical specimen on every machine and rank.
  double jitter = 0;  ///< centre displacement per coordinate, u * jitter * spacing; in [0, 0.5)
  double radius_variation = 0;  ///< radius = radius * (1 + radius_variation * u); in [0, 1)
  std::uint64_t seed = 1;       ///< splitmix64 seed (YAML integer >= 0)
};

/// A region particles fill: a cylinder (axis z, bottom face centred at `base`) or a box.
struct DomainSpec {
  enum class Shape { cylinder, box } shape = Shape::cylinder;
  double diameter = 0;  ///< cylinder: m, > 0
  double height = 0;    ///< cylinder: m, > 0
  Vec3 base{};          ///< cylinder: centre of the bottom face, m (packings: the origin)
  Vec3 min{}, max{};    ///< box: lowest and highest corners, m (max > min componentwise)
};

/// Radius distribution of a packing (specimen.packing.radius). Normal and lognormal draws are
/// truncated to [min, max] by rejection (redrawn until inside), so `mean` and `std_dev` are those
/// of the parent distribution; uniform draws are uniform in [min, max].
struct RadiusDistributionSpec {
  RadiusDistribution kind = RadiusDistribution::normal;
  double mean = 0;     ///< m, > 0 (normal, lognormal)
  double std_dev = 0;  ///< m, >= 0 (normal, lognormal)
  double min = 0;      ///< m, > 0
  double max = 0;      ///< m, >= min
};

/// Dense random packing generator (specimen.packing); the algorithm is described in packing.hpp.
struct PackingSpec {
  DomainSpec domain;
  RadiusDistributionSpec radius;
  /// Target porosity 1 - sum(4/3 pi rho^3) / V: radii are drawn until the solid volume reaches
  /// (1 - porosity) V. In (0, 1). Ignored if `count` > 0.
  double porosity = 0.36;
  std::int64_t count = 0;  ///< number of particles (> 0 replaces the porosity target)
  std::uint64_t seed = 1;  ///< splitmix64 seed (YAML integer >= 0)
  /// Relaxation effort: the most relaxation iterations in all (integer >= 1000).
  std::int64_t max_iterations = 200000;
  /// Jammed packings: pull near neighbours into contact after the radius exchanges (packing.hpp
  /// step 6); false keeps the frictionless energy minimum (fewer contacts, smaller overlaps).
  bool gap_closing = true;
};

struct SpecimenSpec {
  std::optional<LatticeSpec> lattice;  ///< exactly one of lattice / packing / file
  std::optional<PackingSpec> packing;
  std::string file;  ///< particle file: CSV x,y,z,radius[,id] (m) or HDF5 (.h5, .hdf5)
  /// Largest overlap allowed between two particles at t = 0, as a fraction of the smaller
  /// radius; in [0, 2]. A sanity check against duplicated particles or mixed units (dense
  /// packings overlap up to about 0.3).
  double max_overlap = 0.5;
  /// Most particles a specimen may have (not a scenario key: the command line's
  /// --max-particles); lattice and packing counts are checked before anything is allocated.
  std::int64_t max_particles = 100'000'000;
};

struct BondSpec {
  double normal_strength = kInf;  ///< phi_n, N, > 0 (Eq. 20)
  double shear_strength = kInf;   ///< phi_t, N, > 0 (Eq. 21)
  /// Pairs whose gap at t = 0 is at most gap_tolerance * (rho_i + rho_j) / 2 are bonded. >= 0.
  double gap_tolerance = 1e-6;
  /// "initial": reference distance = distance at t = 0 (stress-free specimen);
  /// "touching": reference distance = rho_i + rho_j.
  BondReference reference = BondReference::initial;
  bool enabled = true;  ///< false: no bonds, only frictional contacts
};

struct MaterialSpec {
  double density = 0;     ///< kg/m^3, > 0
  double kn = 0;          ///< normal contact stiffness k_n, N/m, > 0
  double kt_over_kn = 0;  ///< k_t / k_n, >= 0
  double xi_n = 0;        ///< normal damping ratio of critical (Eq. 17), >= 0
  double xi_t = 0;        ///< tangential damping ratio (Eq. 18), >= 0
  double friction = 0;    ///< Coulomb coefficient mu of unbonded contacts, >= 0
  BondSpec bond;
  bool deformable = false;  ///< true: DDEM (Section 3); false: rigid particles (standard DEM)
  double E_p = 0;           ///< particle Young's modulus, Pa, > 0 (required if deformable)
  double nu_p = 0;          ///< particle Poisson's ratio, in (-1, 0.5)
};

struct DampingSpec {
  double alpha_t = 0;  ///< translational non-viscous damping factor (Eq. 6), in [0, 1)
  double alpha_r = 0;  ///< rotational non-viscous damping factor (Eq. 7), in [0, 1)
};

/// A geometric predicate selecting particles by their position at t = 0. Exactly one kind.
struct SetSpec {
  std::string name;
  enum class Kind { layer, plane, box, ids, all } kind = Kind::all;
  int axis = 2;                   ///< layer, plane: 0 = x, 1 = y, 2 = z
  bool layer_max = true;          ///< layer: top (max) or bottom (min) along axis
  double value = 0;               ///< plane: coordinate of the plane, m
  double tolerance = -1;          ///< layer, plane: distance tolerance, m; < 0 -> 0.5 min radius
  Vec3 box_min{}, box_max{};      ///< box corners, m
  std::vector<std::int64_t> ids;  ///< ids: global ids
};

struct ConstraintSpec {
  std::string set;
  std::uint8_t fix = 0;  ///< FixMask of components held at zero displacement
};

/// Piecewise-linear load curve: (time s, value) points with strictly increasing times; constant
/// beyond the last point, and the first value before the first.
struct LoadCurve {
  std::vector<std::pair<double, double>> points;
  double at(double t) const;
};

struct LoadSpec {
  std::string set;
  Vec3 direction{0, 0, -1};  ///< unit vector (normalised on input)
  LoadCurve curve;           ///< force magnitude per particle, N
};

/// Initial translational velocity of a particle set at t = 0 (later entries override earlier).
struct InitialVelocitySpec {
  std::string set;
  Vec3 velocity{};  ///< m/s
};

/// Rigid planar wall (plate): particles stay on the side its normal points to.
struct WallSpec {
  std::string name;
  Vec3 point{};          ///< a point of the plane at t = 0, m
  Vec3 normal{0, 0, 1};  ///< unit normal towards the particles (normalised on input)
  Vec3 velocity{};       ///< prescribed velocity, m/s
  double kn = 0;         ///< particle-wall normal stiffness, N/m, > 0
  double kt = 0;         ///< particle-wall tangential stiffness, N/m, >= 0
  double xi_n = 0;       ///< damping ratio, >= 0
  double xi_t = 0;
  double friction = 0;  ///< >= 0
  /// Deformable particles: whether the wall contact sees the particle's strain (Eq. 29-31 with
  /// the wall as the partner, no strain of its own). The wall force always enters the particle
  /// stress (Eq. 22). With `false` the contact uses the undeformed overlap, which removes the
  /// particle-wall loop of the lagged scheme, 3 k_w / (4 pi E_p rho) per particle: a stiff plate
  /// (Table 3's 950 MN/m on 0.4-2 mm particles at E_p = 7e10 Pa gives 3 to 8) makes it diverge.
  bool deformed_overlap = true;
};

struct TimeSpec {
  double end = 0;         ///< s, > 0
  double dt = 0;          ///< s; 0 -> automatic (key value "auto")
  double safety = 0.8;    ///< factor on the critical time step, in (0, 1]
  bool force_dt = false;  ///< accept a dt above the critical estimate
};

struct NeighborSpec {
  double skin = 0.2;            ///< Verlet skin as a fraction of the smallest radius, > 0
  double strain_margin = 0.02;  ///< DDEM strain headroom in the search distance, >= 0
  /// The candidate list of a rank holds at most this many pairs per particle it stores
  /// (owned and ghosts); more is bad input (exit 2), checked as the list grows.
  int max_pairs_per_particle = 256;
};

struct OutputSpec {
  std::string directory = "ddem-out";
  int snapshot_every = 0;          ///< steps between HDF5 snapshots; 0 -> 20 snapshots per run
  int series_every = 0;            ///< steps between time-series rows; 0 -> ~1000 rows per run
  bool progress = true;            ///< progress lines on the terminal (rank 0)
  double progress_interval = 2.0;  ///< seconds of wall time between progress lines
};

struct MonitorSpec {
  std::string top_set;  ///< shortening = mean u_axis(bottom) - mean u_axis(top)
  std::string bottom_set;
  int axis = 2;
  std::optional<std::int64_t> probe_gid;  ///< probe particle by id ...
  std::optional<Vec3> probe_position;     ///< ... or the particle nearest to this point at t = 0
};

/// Optional expected values printed by `ddem run` beside the computed ones.
struct ReferenceSpec {
  std::optional<double> shortening;  ///< m
  std::optional<double> probe_ux;    ///< m, x displacement of the probe particle
  std::string source;                ///< where the value comes from
  /// s, the time the values are for: `reference.time`, by default the scenario file's own
  /// time.end (before --set), so that a shortened run does not compare against them.
  std::optional<double> time;
};

/// Dynamic load balancing (top-level `partition`).
struct PartitionSpec {
  /// Repartition when max/mean per-rank contact work (contacts + 1 per particle) exceeds this;
  /// > 1 (inf: never on imbalance).
  double imbalance_threshold = 1.1;
  int every = 0;        ///< also repartition every N steps; 0 = never (integer >= 0)
  bool enabled = true;  ///< false: keep the initial partition for the whole run
};

/// When a run counts as unstable (checked every step, in the step's one reduction).
struct InstabilitySpec {
  /// Kinetic energy plus particle strain energy may not exceed this factor times (initial
  /// energy + work of loads and walls); > 1 (inf: no energy check).
  double energy_factor = 4.0;
  /// No particle may move more than this fraction of the smallest radius per step; in (0, 1].
  double max_step_motion = 0.5;
};

/// Checkpoints (top-level `checkpoint`): the complete state, for `ddem run --restart`.
struct CheckpointSpec {
  int every = 0;        ///< steps between checkpoints; 0 = none by step count (integer >= 0)
  double interval = 0;  ///< wall-clock seconds between checkpoints; 0 = none by time (>= 0)
  bool at_end = true;   ///< also write one when the run ends (if every or interval is set)
  std::string file = "checkpoint.h5";  ///< relative to output.directory (or absolute)
};

/// Uniaxial compression measurements (top-level `macro`, paper Section 5.2, Eq. 42, 55-58):
/// written to macro.csv every `every` steps. The specimen is a cylinder between two walls.
struct MacroSpec {
  std::string plate;  ///< name of the loading wall (its force gives Eq. 55)
  std::string base;   ///< name of the opposite wall
  int axis = 2;       ///< cylinder axis, 0 = x, 1 = y, 2 = z
  /// Cylinder of Eq. 55 and of the averaging volume, m; 0 and 0 ("auto"): diameter of the
  /// spheres' bounding cylinder about the axis, height the distance of the two walls at t = 0.
  double diameter = 0, height = 0;
  int every = 0;  ///< steps between rows; 0 -> the series cadence (output.series_every)
};

/// Where each key of a scenario was given: "file:line", or "--set key" for a key an override
/// put in place. Messages of checks made after parsing (sets, probe, overlaps, time step,
/// particle file) start with where(key), as the parser's own messages do.
struct KeyLocations {
  std::string file;                          ///< the scenario file (where keys not found are)
  std::map<std::string, std::string> lines;  ///< key path ("sets.top.ids") -> location
  KeyLocations() = default;
  KeyLocations(std::string scenario_file) : file(std::move(scenario_file)) {}  // NOLINT
  /// The location of `key`, else of its nearest parent key that has one, else `file`.
  std::string operator()(const std::string& key) const;
};

struct Scenario {
  std::string file;    ///< path the scenario was read from
  KeyLocations where;  ///< where each key was given (for messages after parsing)
  std::string title;
  SpecimenSpec specimen;
  MaterialSpec material;
  DampingSpec damping;
  std::vector<SetSpec> sets;
  std::vector<ConstraintSpec> constraints;
  std::vector<LoadSpec> loads;
  std::vector<InitialVelocitySpec> initial_velocities;
  std::vector<WallSpec> walls;
  TimeSpec time;
  NeighborSpec neighbor;
  OutputSpec output;
  MonitorSpec monitor;
  ReferenceSpec reference;
  PartitionSpec partition;
  InstabilitySpec instability;
  CheckpointSpec checkpoint;
  std::optional<MacroSpec> macro;  ///< uniaxial compression measurements, if set
  /// lagged (Eq. 37), converged (Eq. 32 with PETSc SNES) or auto (one of them, chosen at t = 0)
  Scheme scheme = Scheme::lagged;
  /// Lagged scheme: relaxation of the strain update, eps = (1 - w) eps_old + w eps_new, (0, 1];
  /// 1 is the paper's scheme.
  double lagged_relaxation = 1.0;
  /// Converged scheme: the contact operator (the default), the assembled Jacobian or
  /// matrix-free Newton-Krylov.
  ConvergedJacobian converged_jacobian = ConvergedJacobian::contact_operator;
  /// Converged scheme: each step's solve stops at ||F|| <= tolerance ||F(eps_prev)|| (F the
  /// residual of Eq. 32, eps_prev the previous step's strains); -ddem_snes_rtol overrides it.
  double converged_tolerance = 1e-10;
  std::string resolved_yaml;  ///< the fully resolved scenario as YAML, written beside the output
};

/// Reads, applies `overrides` ("path.to.key=value", YAML value syntax), validates and resolves.
/// Throws InputError naming file, line, key and the expectation on any bad input.
/// The JSON Schema (draft 2020-12) of the scenario format, generated from the validator's key
/// tables (the same names, types, ranges and required keys), as indented JSON text.
std::string scenario_json_schema();

Scenario parse_scenario(const std::string& path, const std::vector<std::string>& overrides = {});

/// Same, from YAML text (`name` stands for the file in messages).
Scenario parse_scenario_text(const std::string& yaml, const std::string& name,
                             const std::vector<std::string>& overrides = {});

}  // namespace ddem
