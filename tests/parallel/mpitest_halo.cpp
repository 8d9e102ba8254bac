// The halo's refresh verbs (include/ddem/parallel/halo.hpp): each brings exactly its classes of
// fields to the ghosts, from their owners. A 12 x 3 x 3 lattice split over the ranks along x;
// the owners change their fields, then one verb runs, and every ghost is compared with what its
// owner holds (a function of its id), field class by field class.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "ddem/parallel/halo.hpp"
#include "mpi_support.hpp"

namespace ddem {
namespace {

using test::rank_of;
using test::size_of;

// What an owner holds in round r for particle `id`: distinct per field and per round.
Vec3 velocity_of(std::int64_t id, int r) { return {1.0 * id + r, 2.0 * id, 3.0 * r}; }
Vec3 spin_of(std::int64_t id, int r) { return {-1.0 * id, 0.5 * r, 7.0}; }
Vec3 position_of(std::int64_t id, int r) {
  return {double(id / 9) + 1e-3 * r, double(id / 3 % 3), double(id % 3)};
}
Sym3 strain_of(std::int64_t id, int r) { return {1e-3 * id, 2e-3 * r, 0, 1e-4 * id, 0, 5e-5 * r}; }

struct Lattice {
  ParticleStore p;
  Halo halo;
  explicit Lattice(MPI_Comm comm) : halo(comm) {
    const int rank = rank_of(comm), size = size_of(comm);
    const std::int64_t n = 12 * 9;
    for (std::int64_t id = n * rank / size; id < n * (rank + 1) / size; ++id)
      p.push_back(id, position_of(id, 0), 0.5, 1000.0);
    p.n_owned = p.size();
    change_owned(0);
    halo.build(p, 1.5);
  }
  // The owners' fields of round r.
  void change_owned(int r) {
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      p.x[i] = position_of(p.gid[i], r);
      p.v[i] = velocity_of(p.gid[i], r);
      p.w[i] = spin_of(p.gid[i], r);
      p.strain[i] = strain_of(p.gid[i], r);
    }
  }
  // Whether every ghost's motion (x, v, w) and strain are those of rounds `motion` and `strain`.
  bool ghosts_at(int motion, int strain) const {
    for (std::size_t g = p.n_owned; g < p.size(); ++g) {
      const std::int64_t id = p.gid[g];
      if (!(p.x[g] == position_of(id, motion)) || !(p.v[g] == velocity_of(id, motion)) ||
          !(p.w[g] == spin_of(id, motion)) || !(p.strain[g] == strain_of(id, strain)))
        return false;
    }
    return true;
  }
};

// On every rank, the answer of all (a failed check on one rank fails the test on all).
bool everywhere(MPI_Comm comm, bool mine) {
  int all = mine ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &all, 1, MPI_INT, MPI_MIN, comm);
  return all == 1;
}

TEST(Halo, EachRefreshBringsItsFieldsAndOnlyThose) {
  MPI_Comm comm = MPI_COMM_WORLD;
  Lattice l(comm);
  const std::int64_t ghosts = static_cast<std::int64_t>(l.p.n_ghost());
  std::int64_t total = ghosts;
  MPI_Allreduce(MPI_IN_PLACE, &total, 1, MPI_INT64_T, MPI_SUM, comm);
  if (size_of(comm) > 1) {
    ASSERT_GT(total, 0) << "the split lattice should have ghosts";
  }
  EXPECT_TRUE(everywhere(comm, l.ghosts_at(0, 0))) << "after the build";

  l.change_owned(1);
  l.halo.refresh_motion(l.p);
  EXPECT_TRUE(everywhere(comm, l.ghosts_at(1, 0))) << "refresh_motion: motion only";
  l.halo.refresh_strain(l.p);
  EXPECT_TRUE(everywhere(comm, l.ghosts_at(1, 1))) << "refresh_strain: the strains";

  l.change_owned(2);
  l.halo.refresh_motion_and_strain(l.p);
  EXPECT_TRUE(everywhere(comm, l.ghosts_at(2, 2))) << "refresh_motion_and_strain: both";

  l.change_owned(3);
  l.halo.refresh_strain(l.p);
  EXPECT_TRUE(everywhere(comm, l.ghosts_at(2, 3))) << "refresh_strain: strains only";
}

}  // namespace
}  // namespace ddem
