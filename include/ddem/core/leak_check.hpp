#pragma once
// Leak checking in AddressSanitizer builds (DDEM_SANITIZE=ON).
#if defined(__SANITIZE_ADDRESS__)
#define DDEM_LEAK_CHECK 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DDEM_LEAK_CHECK 1
#endif
#endif
#ifdef DDEM_LEAK_CHECK
#include <sanitizer/lsan_interface.h>
#endif

namespace ddem {

/// Runs LeakSanitizer's check now; call it just before PetscFinalize/MPI_Finalize. Open MPI and
/// PETSc still hold their own allocations then, so they are reachable and not reported, and the
/// check costs milliseconds. At exit, after MPI_Finalize, thousands of their blocks are
/// unreachable and each would have to be matched against the suppressions (seconds per
/// process). LeakSanitizer skips its at-exit check after this one. No-op in other builds.
inline void check_leaks_before_finalize() {
#ifdef DDEM_LEAK_CHECK
  __lsan_do_leak_check();
#endif
}

}  // namespace ddem
