#include "ddem/parallel/halo.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "ddem/parallel/messages.hpp"

namespace ddem {

namespace {

struct Box {
  double lo[3], hi[3];
};

// Distance^2 from x to the box (0 inside).
double distance2(const Box& b, const Vec3& x) {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double e = std::max({b.lo[k] - x[k], 0.0, x[k] - b.hi[k]});
    d2 += e * e;
  }
  return d2;
}

// Distance^2 between two boxes (0 if they overlap).
double box_distance2(const Box& a, const Box& b) {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double e = std::max({a.lo[k] - b.hi[k], 0.0, b.lo[k] - a.hi[k]});
    d2 += e * e;
  }
  return d2;
}

// A cell of edge `range` (integer coordinates floor(x / range), clamped so that far-away or
// non-finite positions cannot overflow).
struct CellKey {
  std::int64_t c[3];
  friend bool operator<(const CellKey& l, const CellKey& r) {
    return std::lexicographical_compare(l.c, l.c + 3, r.c, r.c + 3);
  }
  friend bool operator==(const CellKey& l, const CellKey& r) {
    return l.c[0] == r.c[0] && l.c[1] == r.c[1] && l.c[2] == r.c[2];
  }
};

CellKey cell_key(const Vec3& x, double range) {
  CellKey key{};
  for (int k = 0; k < 3; ++k) {
    const double c = std::floor(x[k] / range);
    key.c[k] =
        c > -4e18 && c < 4e18 ? static_cast<std::int64_t>(c) : (c > 0 ? 4000000000000000000 : 0);
  }
  return key;
}

std::vector<CellKey> occupied_cells(const ParticleStore& p, double range) {
  std::vector<CellKey> cells(p.n_owned);
  for (std::size_t i = 0; i < p.n_owned; ++i) cells[i] = cell_key(p.x[i], range);
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  return cells;
}

// True when one of the 27 cells around `key` is in `cells` (sorted).
bool near_any(const CellKey& key, const std::vector<CellKey>& cells) {
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const CellKey k{{key.c[0] + dx, key.c[1] + dy, key.c[2] + dz}};
        if (std::binary_search(cells.begin(), cells.end(), k)) return true;
      }
  return false;
}

// Sends `mine` to every candidate peer and returns what each sent (point to point, sizes first).
std::vector<std::vector<CellKey>> exchange_cells(const std::vector<CellKey>& mine,
                                                 const std::vector<int>& peers, MPI_Comm comm) {
  const std::size_t n = peers.size();
  std::vector<unsigned long long> sizes(n);
  const unsigned long long my_size = mine.size();
  std::vector<MPI_Request> req;
  for (std::size_t q = 0; q < n; ++q) {
    req.emplace_back();
    MPI_Irecv(&sizes[q], 1, MPI_UNSIGNED_LONG_LONG, peers[q], 106, comm, &req.back());
    req.emplace_back();
    MPI_Isend(&my_size, 1, MPI_UNSIGNED_LONG_LONG, peers[q], 106, comm, &req.back());
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
  req.clear();
  std::vector<std::vector<CellKey>> theirs(n);
  for (std::size_t q = 0; q < n; ++q) {
    theirs[q].resize(static_cast<std::size_t>(sizes[q]));
    post_recv_bytes(comm, theirs[q].data(), theirs[q].size() * sizeof(CellKey), peers[q], 107, req);
    post_send_bytes(comm, mine.data(), mine.size() * sizeof(CellKey), peers[q], 107, req);
  }
  wait_all(req);
  return theirs;
}

}  // namespace

Halo::Halo(MPI_Comm comm) : comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

template <class Pack, class Unpack>
void Halo::exchange(ParticleStore& p, std::size_t per, Pack pack, Unpack unpack, int tag) {
  std::size_t n_send = 0;
  for (const auto& peer : peers_) n_send += peer.send.size();
  send_buf_.resize(n_send * per);
  recv_buf_.resize(p.n_ghost() * per);
  std::vector<MPI_Request> req;
  req.reserve(2 * peers_.size());
  unsigned char* recv_base = recv_buf_.data();
  for (const auto& peer : peers_) {
    post_recv_bytes(comm_, recv_base + (peer.recv_begin - p.n_owned) * per, peer.recv_count * per,
                    peer.rank, tag, req);
  }
  unsigned char* out = send_buf_.data();
  for (const auto& peer : peers_) {
    unsigned char* begin = out;
    for (auto i : peer.send) pack(out, i);
    post_send_bytes(comm_, begin, static_cast<std::size_t>(out - begin), peer.rank, tag, req);
  }
  wait_all(req);
  const unsigned char* in = recv_buf_.data();
  for (std::size_t g = p.n_owned; g < p.size(); ++g) unpack(in, g);
}

void Halo::build(ParticleStore& p, double range) {
  p.truncate_to_owned();
  peers_.clear();
  if (size_ == 1) return;

  // Bounding boxes of every rank's owned particles (empty rank: inverted box, matches nothing).
  Box mine;
  for (int k = 0; k < 3; ++k) {
    mine.lo[k] = std::numeric_limits<double>::max();
    mine.hi[k] = std::numeric_limits<double>::lowest();
  }
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (int k = 0; k < 3; ++k) {
      mine.lo[k] = std::min(mine.lo[k], p.x[i][k]);
      mine.hi[k] = std::max(mine.hi[k], p.x[i][k]);
    }
  std::vector<Box> boxes(size_);
  MPI_Allgather(&mine, 6, MPI_DOUBLE, boxes.data(), 6, MPI_DOUBLE, comm_);

  // Candidate peers: ranks whose box comes within `range` of mine (a symmetric relation, so
  // both sides of a pair agree). Their occupied cells (edge `range`) refine the box test: a
  // particle within range of one of theirs lies in one of the 27 cells around it.
  std::vector<int> candidates;
  for (int r = 0; r < size_; ++r)
    if (r != rank_ && boxes[r].lo[0] <= boxes[r].hi[0] && mine.lo[0] <= mine.hi[0] &&
        box_distance2(mine, boxes[r]) < range * range)
      candidates.push_back(r);
  const std::vector<CellKey> my_cells = occupied_cells(p, range);
  const std::vector<std::vector<CellKey>> their_cells = exchange_cells(my_cells, candidates, comm_);

  std::vector<int> send_counts(size_, 0), recv_counts(size_, 0);
  std::vector<std::vector<std::uint32_t>> lists(size_);
  const double range2 = range * range;
  for (std::size_t q = 0; q < candidates.size(); ++q) {
    const int r = candidates[q];
    const std::vector<CellKey>& cells = their_cells[q];
    for (std::size_t i = 0; i < p.n_owned; ++i)
      if (distance2(boxes[r], p.x[i]) < range2 && near_any(cell_key(p.x[i], range), cells))
        lists[r].push_back(static_cast<std::uint32_t>(i));
    send_counts[r] = static_cast<int>(lists[r].size());
  }
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, comm_);

  std::size_t n_ghost = 0;
  for (int r = 0; r < size_; ++r) {
    if (send_counts[r] == 0 && recv_counts[r] == 0) continue;
    Peer peer;
    peer.rank = r;
    peer.send = std::move(lists[r]);
    peer.recv_begin = p.n_owned + n_ghost;
    peer.recv_count = static_cast<std::size_t>(recv_counts[r]);
    n_ghost += peer.recv_count;
    peers_.push_back(std::move(peer));
  }
  p.resize(p.n_owned + n_ghost);

  exchange_fields<sync_ghost>(p, 101);
}

template <SyncMask Mask>
void Halo::exchange_fields(ParticleStore& p, int tag) {
  exchange(
      p, packed_bytes(Mask),
      [&](unsigned char*& out, std::uint32_t i) { pack_particle<Mask>(p, i, out); },
      [&](const unsigned char*& in, std::size_t g) { unpack_particle<Mask>(p, g, in); }, tag);
}

void Halo::refresh_motion(ParticleStore& p) {
  if (!peers_.empty()) exchange_fields<static_cast<SyncMask>(GhostSync::motion)>(p, 102);
}

void Halo::refresh_values(ParticleStore& p, std::vector<double>& values) {
  refresh_blocks(p, values, 1);
}

void Halo::refresh_blocks(ParticleStore& p, std::vector<double>& values, std::size_t width) {
  if (peers_.empty()) return;
  const std::size_t bytes = width * sizeof(double);
  exchange(
      p, bytes,
      [&](unsigned char*& out, std::uint32_t i) {
        std::memcpy(out, &values[width * i], bytes);
        out += bytes;
      },
      [&](const unsigned char*& in, std::size_t g) {
        std::memcpy(&values[width * g], in, bytes);
        in += bytes;
      },
      105);
}

void Halo::refresh_strain(ParticleStore& p) {
  if (!peers_.empty()) exchange_fields<static_cast<SyncMask>(GhostSync::strain)>(p, 103);
}

void Halo::refresh_motion_and_strain(ParticleStore& p) {
  if (!peers_.empty()) exchange_fields<GhostSync::motion | GhostSync::strain>(p, 108);
}

}  // namespace ddem
