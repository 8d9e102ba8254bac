#pragma once
// Small collective helpers shared by the library's infrastructure (internal header).
#include <mpi.h>

#include <string>

namespace ddem {

/// Rank 0 decides, every rank learns the outcome: returns rank 0's `error` on every rank (an
/// empty string means success). Lets a failure seen by rank 0 alone (a file it writes, say) be
/// thrown on every rank, so that no rank is left waiting in a later collective call.
inline std::string broadcast_error(MPI_Comm comm, std::string error) {
  unsigned long length = error.size();
  MPI_Bcast(&length, 1, MPI_UNSIGNED_LONG, 0, comm);
  error.resize(length);
  if (length > 0) MPI_Bcast(error.data(), static_cast<int>(length), MPI_CHAR, 0, comm);
  return error;
}

}  // namespace ddem
