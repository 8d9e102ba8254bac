#pragma once
// Specimen statistics in the form of the paper's Table 2 (Rojek et al. 2021): radius
// distribution, contacts, coordination number and porosity of any particle list.
#include <mpi.h>

#include <cstdint>
#include <string>

#include "ddem/io/scenario.hpp"
#include "ddem/specimen/specimen.hpp"

namespace ddem {

struct SpecimenStatistics {
  std::int64_t particles = 0;
  double mean_radius = 0;    ///< m
  double min_radius = 0;     ///< m
  double max_radius = 0;     ///< m
  double radius_ratio = 0;   ///< max / min
  double std_dev = 0;        ///< population standard deviation of the radii (divide by N), m
  double cov = 0;            ///< coefficient of variation std_dev / mean
  double gap_tolerance = 0;  ///< the tolerance contacts were counted with
  /// Pairs with gap = |x_j - x_i| - rho_i - rho_j <= gap_tolerance (rho_i + rho_j) / 2, the rule
  /// the solver bonds with (BondSpec::gap_tolerance); overlapping pairs always count.
  std::int64_t contacts = 0;
  double coordination = 0;       ///< 2 contacts / particles
  std::int64_t overlapping = 0;  ///< pairs with gap < 0
  double max_overlap = 0;        ///< largest -gap / smaller radius of the pair
  double mean_overlap = 0;       ///< mean over overlapping pairs of -gap / smaller radius
  DomainSpec domain;             ///< the domain porosity refers to
  double domain_volume = 0;      ///< m^3
  double solid_volume = 0;       ///< sum 4/3 pi rho^3 (overlaps counted twice), m^3
  double porosity = 0;           ///< 1 - solid_volume / domain_volume
  double lens_volume = 0;        ///< sum over overlapping pairs of their common lens, m^3
  /// 1 - (solid_volume - lens_volume) / domain_volume: overlaps counted once (pairwise; triple
  /// overlaps and parts outside the domain are not corrected)
  double porosity_overlaps_once = 0;
  std::int64_t outside = 0;  ///< spheres not entirely inside the domain
};

/// Collective over comm: the statistics of a specimen spread over the ranks, `s` this rank's
/// share (any distribution, ids unique; at least one particle in all), with porosity relative
/// to `domain`. No rank holds more than its share plus the ghosts within 2 rho_max (1 + tol/2);
/// every sum is exact, so the values are the same, bit for bit, on any number of ranks and any
/// distribution of the particles.
SpecimenStatistics specimen_statistics(MPI_Comm comm, const SpecimenSlice& s,
                                       const DomainSpec& domain, double gap_tolerance);

/// The same for a whole particle list on one process (ids by position).
SpecimenStatistics specimen_statistics(const SpecimenParticles& s, const DomainSpec& domain,
                                       double gap_tolerance);

/// The smallest box containing every sphere: [min(x - rho), max(x + rho)] per axis.
DomainSpec bounding_box_of_spheres(const SpecimenParticles& s);
/// Collective: the same for a specimen spread over the ranks of comm.
DomainSpec bounding_box_of_spheres(MPI_Comm comm, const SpecimenSlice& s);

/// A cylinder around the spheres, axis z through the x-y centre of bounding_box_of_spheres:
/// diameter 2 max(sqrt(dx^2 + dy^2) + rho), bottom at min(z - rho), top at max(z + rho).
DomainSpec bounding_cylinder_of_spheres(const SpecimenParticles& s);
/// Collective: the same for a specimen spread over the ranks of comm.
DomainSpec bounding_cylinder_of_spheres(MPI_Comm comm, const SpecimenSlice& s);

/// A table like the paper's Table 2 (lengths in mm), one "name  value" line per row.
std::string format_statistics(const SpecimenStatistics& st);

}  // namespace ddem
