// A rank's block of a specimen (collective; kept out of specimen.cpp, which the MPI-free fuzz
// build of the readers compiles).
#include "ddem/parallel/collective.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/specimen/specimen_io.hpp"

namespace ddem {

SpecimenSlice build_specimen_slice(MPI_Comm comm, const SpecimenSpec& spec) {
  const int rank = rank_of(comm), size = size_of(comm);
  check_particle_limit(spec);  // before anything is allocated
  if (spec.lattice) {          // generated where it is needed: O(N / P) per rank
    const std::int64_t n = lattice_size(*spec.lattice);
    return generate_lattice_slice(*spec.lattice, n * rank / size, n * (rank + 1) / size,
                                  [&](Vec3& lo, Vec3& hi) {
                                    double box[6] = {-lo.x, -lo.y, -lo.z, hi.x, hi.y, hi.z};
                                    global_max_in_place(comm, box, 6);
                                    lo = {-box[0], -box[1], -box[2]};
                                    hi = {box[3], box[4], box[5]};
                                  });
  }
  const SpecimenParticles all = build_specimen(spec);
  if (!spec.packing) check_particle_extent(all, spec.file);  // a particle file, as a run takes it
  SpecimenSlice slice;
  slice.n_global = static_cast<std::int64_t>(all.size());
  const std::int64_t begin = slice.n_global * rank / size, end = slice.n_global * (rank + 1) / size;
  for (std::int64_t id = begin; id < end; ++id) {
    slice.id.push_back(id);
    slice.x.push_back(all.x[static_cast<std::size_t>(id)]);
    slice.radius.push_back(all.radius[static_cast<std::size_t>(id)]);
  }
  return slice;
}

}  // namespace ddem
