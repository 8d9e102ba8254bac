/* Test helper for tests/cli/test_full_disk.py (LD_PRELOAD): a disk that is full for some files.
 *
 * Every open for writing of a path ending in $DDEM_FULL_DISK_MATCH, after the first
 * $DDEM_FULL_DISK_SKIP such opens of this process (default 0), gets /dev/full in place of the
 * file: the file is created as usual, but every write to it fails with ENOSPC, as on a full
 * disk. Reads return zeros. Other paths, and every path when the variable is unset, are
 * untouched. Covers open/openat/creat (HDF5, MPI-IO) and fopen (stdio).
 *
 * With $DDEM_FILE_SIZE_LIMIT (bytes) set, the first matching open instead sets the process's
 * file size limit (RLIMIT_FSIZE, as `ulimit -f` does) and ignores SIGXFSZ: from then on a write
 * past the limit, to any file, fails with EFBIG. Set this late (after MPI_Init), it spares
 * the shared-memory files of MPI, which a limit from the start would break. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <signal.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

static int g_opens = 0; /* matching opens for writing so far, this process */

static int full_disk_for(const char* path, int writing) {
  const char* match = getenv("DDEM_FULL_DISK_MATCH");
  if (!writing || path == NULL || match == NULL || *match == '\0') return 0;
  const size_t n = strlen(path), m = strlen(match);
  if (n < m || strcmp(path + n - m, match) != 0) return 0;
  const char* limit = getenv("DDEM_FILE_SIZE_LIMIT");
  if (limit != NULL && *limit != '\0') {
    if (g_opens++ == 0) {
      const struct rlimit r = {(rlim_t)atoll(limit), (rlim_t)atoll(limit)};
      signal(SIGXFSZ, SIG_IGN);
      setrlimit(RLIMIT_FSIZE, &r);
    }
    return 0;
  }
  const char* skip = getenv("DDEM_FULL_DISK_SKIP");
  return ++g_opens > (skip ? atoi(skip) : 0);
}

/* Puts /dev/full under `fd` (keeping its number and close-on-exec flag). */
static int become_full(int fd) {
  if (fd < 0) return fd;
  int (*real_open)(const char*, int, ...) = (int (*)(const char*, int, ...))dlsym(RTLD_NEXT, "open");
  const int full = real_open("/dev/full", O_RDWR | O_CLOEXEC);
  if (full < 0) return fd;
  const int flags = fcntl(fd, F_GETFD);
  dup3(full, fd, (flags >= 0 && (flags & FD_CLOEXEC)) ? O_CLOEXEC : 0);
  close(full);
  return fd;
}

static int writes(int flags) { return (flags & O_ACCMODE) != O_RDONLY || (flags & O_CREAT); }

static mode_t mode_of(int flags, va_list ap) {
  return (flags & O_CREAT) || (flags & O_TMPFILE) == O_TMPFILE ? (mode_t)va_arg(ap, int) : 0;
}

#define OPEN_SHIM(name)                                                                  \
  int name(const char* path, int flags, ...) {                                          \
    va_list ap;                                                                         \
    va_start(ap, flags);                                                                \
    const mode_t mode = mode_of(flags, ap);                                             \
    va_end(ap);                                                                         \
    int (*real)(const char*, int, ...) = (int (*)(const char*, int, ...))dlsym(RTLD_NEXT, #name); \
    const int fd = real(path, flags, mode);                                             \
    return full_disk_for(path, writes(flags)) ? become_full(fd) : fd;                   \
  }
OPEN_SHIM(open)
OPEN_SHIM(open64)

#define OPENAT_SHIM(name)                                                                \
  int name(int dir, const char* path, int flags, ...) {                                 \
    va_list ap;                                                                         \
    va_start(ap, flags);                                                                \
    const mode_t mode = mode_of(flags, ap);                                             \
    va_end(ap);                                                                         \
    int (*real)(int, const char*, int, ...) =                                           \
        (int (*)(int, const char*, int, ...))dlsym(RTLD_NEXT, #name);                    \
    const int fd = real(dir, path, flags, mode);                                        \
    return full_disk_for(path, writes(flags)) ? become_full(fd) : fd;                   \
  }
OPENAT_SHIM(openat)
OPENAT_SHIM(openat64)

#define CREAT_SHIM(name)                                                                 \
  int name(const char* path, mode_t mode) {                                             \
    int (*real)(const char*, mode_t) = (int (*)(const char*, mode_t))dlsym(RTLD_NEXT, #name); \
    const int fd = real(path, mode);                                                    \
    return full_disk_for(path, 1) ? become_full(fd) : fd;                               \
  }
CREAT_SHIM(creat)
CREAT_SHIM(creat64)

#define FOPEN_SHIM(name)                                                                 \
  FILE* name(const char* path, const char* mode) {                                      \
    FILE* (*real)(const char*, const char*) =                                           \
        (FILE * (*)(const char*, const char*)) dlsym(RTLD_NEXT, #name);                  \
    FILE* f = real(path, mode);                                                         \
    if (f != NULL && full_disk_for(path, strpbrk(mode, "wa+") != NULL)) become_full(fileno(f)); \
    return f;                                                                           \
  }
FOPEN_SHIM(fopen)
FOPEN_SHIM(fopen64)
