#include "ddem/parallel/exchange.hpp"

#include <algorithm>
#include <limits>

namespace ddem {

std::string first_error(MPI_Comm comm, const std::string& error) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  int mine = error.empty() ? size : rank, first = size;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == size) return {};
  unsigned long length = error.size();
  MPI_Bcast(&length, 1, MPI_UNSIGNED_LONG, first, comm);
  std::string out = rank == first ? error : std::string(length, '\0');
  MPI_Bcast(out.data(), static_cast<int>(length), MPI_CHAR, first, comm);
  return out;
}

std::string first_error(MPI_Comm comm, const std::string& error, std::int64_t key) {
  std::int64_t mine = error.empty() ? std::numeric_limits<std::int64_t>::max() : key, least = 0;
  MPI_Allreduce(&mine, &least, 1, MPI_INT64_T, MPI_MIN, comm);
  return first_error(comm, !error.empty() && mine == least ? error : std::string());
}

TravellingHistories route_to_owners(MPI_Comm comm, const ParticleStore& p, const IdBlocks& blocks,
                                    const TravellingHistories& held) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  // The directory: each block's rank learns the owner of each of its ids.
  struct Owner {
    std::int64_t gid;
    int rank;
  };
  std::vector<Owner> mine(p.n_owned);
  std::vector<int> dest(p.n_owned);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    mine[i] = {p.gid[i], rank};
    dest[i] = blocks.rank_of(p.gid[i]);
  }
  const std::int64_t begin = blocks.begin(rank), end = blocks.end(rank);
  std::vector<int> owner(static_cast<std::size_t>(end - begin), -1);
  for (const Owner& o : exchange(comm, mine, dest))
    owner[static_cast<std::size_t>(o.gid - begin)] = o.rank;
  const auto owner_of = [&](std::int64_t gid) {
    return gid >= begin && gid < end ? owner[static_cast<std::size_t>(gid - begin)] : -1;
  };

  // Each held record to the owners of its ends in this block (once per owner).
  std::vector<ContactRecord> contacts;
  std::vector<int> contact_dest;
  for (const ContactRecord& c : held.contacts) {
    const int ra = owner_of(c.gid_a), rb = owner_of(c.gid_b);
    for (int r : {ra, rb == ra ? -1 : rb})
      if (r >= 0) contacts.push_back(c), contact_dest.push_back(r);
  }
  std::vector<WallSpringRecord> springs;
  std::vector<int> spring_dest;
  for (const WallSpringRecord& s : held.wall_springs)
    if (const int r = owner_of(s.gid); r >= 0) springs.push_back(s), spring_dest.push_back(r);

  TravellingHistories out;
  out.contacts = exchange(comm, contacts, contact_dest);
  out.wall_springs = exchange(comm, springs, spring_dest);
  const auto key_less = [](const ContactRecord& l, const ContactRecord& r) {
    return l.gid_a != r.gid_a ? l.gid_a < r.gid_a : l.gid_b < r.gid_b;
  };
  std::sort(out.contacts.begin(), out.contacts.end(), key_less);
  out.contacts.erase(std::unique(out.contacts.begin(), out.contacts.end(),
                                 [](const ContactRecord& l, const ContactRecord& r) {
                                   return l.gid_a == r.gid_a && l.gid_b == r.gid_b;
                                 }),
                     out.contacts.end());
  return out;
}

}  // namespace ddem
