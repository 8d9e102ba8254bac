#include "ddem/parallel/migration.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <numeric>

#include "ddem/parallel/messages.hpp"

namespace ddem {

namespace {

// Byte stream of trivially copyable values (MPI_BYTE messages).
struct Writer {
  std::vector<unsigned char>& buf;
  template <class T>
  void put(const T& value) {
    const std::size_t at = buf.size();
    buf.resize(at + sizeof(T));
    std::memcpy(buf.data() + at, &value, sizeof(T));
  }
};
struct Reader {
  const unsigned char* at;
  template <class T>
  T take() {
    T value;
    std::memcpy(&value, at, sizeof(T));
    at += sizeof(T);
    return value;
  }
};

// One destination's message: counts, the particles (packed fields), then the histories field
// by field (no struct padding goes on the wire).
std::vector<unsigned char> pack_message(const ParticleStore& p,
                                        const std::vector<std::uint32_t>& leaving,
                                        const TravellingHistories& h) {
  std::vector<unsigned char> buf;
  // Exactly what is written below: no doubling of the buffer as it grows.
  buf.reserve(3 * sizeof(std::uint64_t) + leaving.size() * packed_bytes(sync_all) +
              h.contacts.size() *
                  (2 * sizeof(std::int64_t) + sizeof(BondState) + sizeof(double) + sizeof(Vec3)) +
              h.wall_springs.size() * (sizeof(std::int32_t) + sizeof(std::int64_t) + sizeof(Vec3)));
  Writer w{buf};
  w.put<std::uint64_t>(leaving.size());
  w.put<std::uint64_t>(h.contacts.size());
  w.put<std::uint64_t>(h.wall_springs.size());
  const std::size_t at = buf.size();
  buf.resize(at + leaving.size() * packed_bytes(sync_all));
  unsigned char* out = buf.data() + at;
  for (auto i : leaving) pack_particle<sync_all>(p, i, out);
  for (const ContactRecord& c : h.contacts) {
    w.put(c.gid_a), w.put(c.gid_b), w.put(c.state), w.put(c.d0), w.put(c.f_te);
  }
  for (const WallSpringRecord& s : h.wall_springs) w.put(s.wall), w.put(s.gid), w.put(s.spring);
  return buf;
}

void unpack_message(const std::vector<unsigned char>& buf, ParticleStore& p,
                    TravellingHistories& arrived) {
  Reader r{buf.data()};
  const auto np = r.take<std::uint64_t>(), nc = r.take<std::uint64_t>(),
             ns = r.take<std::uint64_t>();
  const std::size_t first = p.size();
  p.resize(first + np);
  for (std::uint64_t q = 0; q < np; ++q) unpack_particle<sync_all>(p, first + q, r.at);
  for (std::uint64_t q = 0; q < nc; ++q) {
    ContactRecord c;
    c.gid_a = r.take<std::int64_t>();
    c.gid_b = r.take<std::int64_t>();
    c.state = r.take<BondState>();
    c.d0 = r.take<double>();
    c.f_te = r.take<Vec3>();
    arrived.contacts.push_back(c);
  }
  for (std::uint64_t q = 0; q < ns; ++q) {
    WallSpringRecord s;
    s.wall = r.take<std::int32_t>();
    s.gid = r.take<std::int64_t>();
    s.spring = r.take<Vec3>();
    arrived.wall_springs.push_back(s);
  }
}

// Point-to-point exchange of one message per peer (sizes first; runs only at repartitioning).
}  // namespace

TravellingHistories migrate_particles(MPI_Comm comm, ParticleStore& p,
                                      const std::vector<int>& destination,
                                      const CollectHistories& collect) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  std::vector<std::vector<std::uint32_t>> leaving(size);
  std::vector<std::uint8_t> stays(p.n_owned, 1);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const int to = destination[i];
    if (to == rank) continue;
    stays[i] = 0;
    leaving[to].push_back(static_cast<std::uint32_t>(i));
  }
  std::vector<std::vector<unsigned char>> out(size);
  for (int r = 0; r < size; ++r) {
    if (leaving[r].empty()) continue;
    TravellingHistories h;
    if (collect)
      for (auto i : leaving[r]) collect(i, h);
    out[r] = pack_message(p, leaving[r], h);
  }
  // The leaving particles are packed: drop them before the messages arrive, so that a set-up
  // migration (where most particles move) peaks at the store plus the messages, not at the old
  // store, the messages and the new store at once.
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    if (stays[i]) keep.push_back(i);
  p.truncate_to_owned();
  p.select(keep);
  std::vector<std::vector<unsigned char>> in = exchange_bytes(comm, out);
  out = {};
  // Room for every arrival at once (each message starts with its particle count).
  std::size_t arriving = 0;
  for (const auto& m : in)
    if (m.size() >= sizeof(std::uint64_t)) {
      std::uint64_t n = 0;
      std::memcpy(&n, m.data(), sizeof n);
      arriving += static_cast<std::size_t>(n);
    }
  p.reserve(p.size() + arriving);
  TravellingHistories arrived;
  for (int r = 0; r < size; ++r) {
    if (!in[r].empty()) unpack_message(in[r], p, arrived);
    in[r] = {};  // each message freed once unpacked
  }
  p.n_owned = p.size();
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t l, std::size_t r) { return p.gid[l] < p.gid[r]; });
  p.select(order);
  return arrived;
}

}  // namespace ddem
