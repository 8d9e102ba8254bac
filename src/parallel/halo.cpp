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

constexpr int kStaticDoubles = 1 + 3 + 3;  // gid (bit-copied), radius/mass/inertia, x0
constexpr int kMotionDoubles = 9;          // x, v, w
constexpr int kStrainDoubles = 6;

void put(double*& out, const Vec3& v) {
  *out++ = v.x;
  *out++ = v.y;
  *out++ = v.z;
}
Vec3 take(const double*& in) {
  Vec3 v{in[0], in[1], in[2]};
  in += 3;
  return v;
}
void put(double*& out, const Sym3& s) {
  *out++ = s.xx;
  *out++ = s.yy;
  *out++ = s.zz;
  *out++ = s.xy;
  *out++ = s.yz;
  *out++ = s.xz;
}
Sym3 take_sym(const double*& in) {
  Sym3 s{in[0], in[1], in[2], in[3], in[4], in[5]};
  in += 6;
  return s;
}

}  // namespace

Halo::Halo(MPI_Comm comm) : comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

template <class Pack, class Unpack>
void Halo::exchange(ParticleStore& p, int per, Pack pack, Unpack unpack, int tag) {
  std::size_t n_send = 0;
  for (const auto& peer : peers_) n_send += peer.send.size();
  send_buf_.resize(n_send * per);
  recv_buf_.resize(p.n_ghost() * per);
  std::vector<MPI_Request> req;
  req.reserve(2 * peers_.size());
  double* recv_base = recv_buf_.data();
  for (const auto& peer : peers_) {
    if (peer.recv_count == 0) continue;
    req.emplace_back();
    MPI_Irecv(recv_base + (peer.recv_begin - p.n_owned) * per,
              static_cast<int>(peer.recv_count * per), MPI_DOUBLE, peer.rank, tag, comm_,
              &req.back());
  }
  double* out = send_buf_.data();
  for (const auto& peer : peers_) {
    double* begin = out;
    for (auto i : peer.send) pack(out, i);
    if (peer.send.empty()) continue;
    req.emplace_back();
    MPI_Isend(begin, static_cast<int>(out - begin), MPI_DOUBLE, peer.rank, tag, comm_, &req.back());
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
  const double* in = recv_buf_.data();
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

  constexpr int per = kStaticDoubles + kMotionDoubles + kStrainDoubles;
  exchange(
      p, per,
      [&](double*& out, std::uint32_t i) {
        std::memcpy(out++, &p.gid[i], sizeof(double));
        *out++ = p.radius[i];
        *out++ = p.mass[i];
        *out++ = p.inertia[i];
        put(out, p.x0[i]);
        put(out, p.x[i]);
        put(out, p.v[i]);
        put(out, p.w[i]);
        put(out, p.deformation[i]);
      },
      [&](const double*& in, std::size_t g) {
        std::memcpy(&p.gid[g], in++, sizeof(double));
        p.radius[g] = *in++;
        p.mass[g] = *in++;
        p.inertia[g] = *in++;
        p.x0[g] = take(in);
        p.x[g] = take(in);
        p.v[g] = take(in);
        p.w[g] = take(in);
        p.deformation[g] = take_sym(in);
      },
      101);
}

void Halo::refresh_motion(ParticleStore& p) {
  if (peers_.empty()) return;
  exchange(
      p, kMotionDoubles,
      [&](double*& out, std::uint32_t i) {
        put(out, p.x[i]);
        put(out, p.v[i]);
        put(out, p.w[i]);
      },
      [&](const double*& in, std::size_t g) {
        p.x[g] = take(in);
        p.v[g] = take(in);
        p.w[g] = take(in);
      },
      102);
}

void Halo::refresh_values(ParticleStore& p, std::vector<double>& values) {
  if (peers_.empty()) return;
  exchange(
      p, 1, [&](double*& out, std::uint32_t i) { *out++ = values[i]; },
      [&](const double*& in, std::size_t g) { values[g] = *in++; }, 105);
}

void Halo::refresh_strain(ParticleStore& p) {
  if (peers_.empty()) return;
  exchange(
      p, kStrainDoubles, [&](double*& out, std::uint32_t i) { put(out, p.deformation[i]); },
      [&](const double*& in, std::size_t g) { p.deformation[g] = take_sym(in); }, 103);
}

}  // namespace ddem
