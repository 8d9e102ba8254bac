#include "ddem/parallel/halo.hpp"

#include <algorithm>
#include <cstring>
#include <limits>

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
    if (peer.recv_count == 0) continue;
    req.emplace_back();
    MPI_Irecv(recv_base + (peer.recv_begin - p.n_owned) * per,
              static_cast<int>(peer.recv_count * per), MPI_BYTE, peer.rank, tag, comm_,
              &req.back());
  }
  unsigned char* out = send_buf_.data();
  for (const auto& peer : peers_) {
    unsigned char* begin = out;
    for (auto i : peer.send) pack(out, i);
    if (peer.send.empty()) continue;
    req.emplace_back();
    MPI_Isend(begin, static_cast<int>(out - begin), MPI_BYTE, peer.rank, tag, comm_, &req.back());
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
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

  std::vector<int> send_counts(size_, 0), recv_counts(size_, 0);
  std::vector<std::vector<std::uint32_t>> lists(size_);
  const double range2 = range * range;
  for (int r = 0; r < size_; ++r) {
    if (r == rank_ || boxes[r].lo[0] > boxes[r].hi[0]) continue;
    for (std::size_t i = 0; i < p.n_owned; ++i)
      if (distance2(boxes[r], p.x[i]) < range2) lists[r].push_back(static_cast<std::uint32_t>(i));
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
  if (peers_.empty()) return;
  exchange(
      p, sizeof(double),
      [&](unsigned char*& out, std::uint32_t i) {
        std::memcpy(out, &values[i], sizeof(double));
        out += sizeof(double);
      },
      [&](const unsigned char*& in, std::size_t g) {
        std::memcpy(&values[g], in, sizeof(double));
        in += sizeof(double);
      },
      105);
}

void Halo::refresh_strain(ParticleStore& p) {
  if (!peers_.empty()) exchange_fields<static_cast<SyncMask>(GhostSync::strain)>(p, 103);
}

}  // namespace ddem
