#pragma once
// Ghost layer (infrastructure, no physics). Verbs:
//   build           collective; replaces the ghosts by every particle owned elsewhere that lies
//                   within `range` of this rank's owned particles (a bounding-box test refined
//                   by the occupied cells of edge `range` of each nearby rank), with the
//                   fields of sync_ghost (particles.hpp). Pre: owned particles valid. Post:
//                   ghosts [static][motion][strain] valid, in order of source rank then source
//                   order.
//   refresh_motion  neighbor ranks only; post: ghost x, v, w equal their owners'.
//   refresh_strain  neighbor ranks only; post: ghost strains equal their owners'.
//   refresh_motion_and_strain  both in one message per neighbor rank.
//   refresh_values  neighbor ranks only; post: ghost entries of a per-particle array equal
//                   their owners' (refresh_blocks: several values per particle).
// On one rank there are no ghosts and every verb returns at once.
#include <mpi.h>

#include <vector>

#include "ddem/core/particles.hpp"

namespace ddem {

class Halo {
 public:
  explicit Halo(MPI_Comm comm);

  void build(ParticleStore& p, double range);
  void refresh_motion(ParticleStore& p);
  void refresh_strain(ParticleStore& p);
  void refresh_motion_and_strain(ParticleStore& p);
  /// Neighbor ranks only; `values` has one entry per local particle: post: ghost entries equal
  /// their owners'. For per-particle quantities the physics needs on ghosts only now and then.
  void refresh_values(ParticleStore& p, std::vector<double>& values);
  /// As refresh_values for `width` consecutive values per local particle.
  void refresh_blocks(ParticleStore& p, std::vector<double>& values, std::size_t width);

  /// Ranks this rank exchanges ghosts with.
  std::size_t neighbor_count() const { return peers_.size(); }

 private:
  struct Peer {
    int rank = 0;
    std::vector<std::uint32_t> send;  // local owned indices sent to this peer
    std::size_t recv_begin = 0;       // first ghost slot received from this peer
    std::size_t recv_count = 0;
  };
  template <class Pack, class Unpack>
  void exchange(ParticleStore& p, std::size_t bytes_per_particle, Pack pack, Unpack unpack,
                int tag);
  /// Sends the fields of the classes in Mask (particle_fields) of every ghost from its owner.
  template <SyncMask Mask>
  void exchange_fields(ParticleStore& p, int tag);

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  std::vector<Peer> peers_;
  std::vector<unsigned char> send_buf_, recv_buf_;  // packed fields, raw bytes
};

}  // namespace ddem
