// The libc entry points the V4L2 shim interposes (LD_PRELOAD). Calls on the shim's device path
// or descriptor go to shim_device.cpp; all others go to the next definition (dlsym RTLD_NEXT).
// The prototypes match glibc's (noexcept where glibc declares __THROW).
#include <dlfcn.h>
#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdarg>

#include "shim_device.hpp"

namespace shim = soi::sim::v4l2_shim;

namespace {

template <typename F>
F Next(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

using OpenFn = int (*)(const char*, int, ...);
using OpenatFn = int (*)(int, const char*, int, ...);

// The mode argument exists only with O_CREAT or O_TMPFILE.
#define SOI_SHIM_MODE(flags, mode)               \
  if ((flags) & (O_CREAT | O_TMPFILE)) {         \
    va_list ap;                                  \
    va_start(ap, flags);                         \
    mode = static_cast<mode_t>(va_arg(ap, int)); \
    va_end(ap);                                  \
  }

bool AtPathIsShim(int dirfd, const char* path) {
  return shim::IsShimPath(path) && (path[0] == '/' || dirfd == AT_FDCWD);
}

}  // namespace

extern "C" {

int open(const char* path, int flags, ...) {
  mode_t mode = 0;
  SOI_SHIM_MODE(flags, mode);
  if (shim::IsShimPath(path)) return shim::ShimOpen(flags);
  static const auto real = Next<OpenFn>("open");
  return real(path, flags, mode);
}

int open64(const char* path, int flags, ...) {
  mode_t mode = 0;
  SOI_SHIM_MODE(flags, mode);
  if (shim::IsShimPath(path)) return shim::ShimOpen(flags);
  static const auto real = Next<OpenFn>("open64");
  return real(path, flags, mode);
}

int openat(int dirfd, const char* path, int flags, ...) {
  mode_t mode = 0;
  SOI_SHIM_MODE(flags, mode);
  if (AtPathIsShim(dirfd, path)) return shim::ShimOpen(flags);
  static const auto real = Next<OpenatFn>("openat");
  return real(dirfd, path, flags, mode);
}

int openat64(int dirfd, const char* path, int flags, ...) {
  mode_t mode = 0;
  SOI_SHIM_MODE(flags, mode);
  if (AtPathIsShim(dirfd, path)) return shim::ShimOpen(flags);
  static const auto real = Next<OpenatFn>("openat64");
  return real(dirfd, path, flags, mode);
}

// The _FORTIFY_SOURCE entry points.
int __open_2(const char* path, int flags) {
  if (shim::IsShimPath(path)) return shim::ShimOpen(flags);
  static const auto real = Next<int (*)(const char*, int)>("__open_2");
  return real(path, flags);
}

int __open64_2(const char* path, int flags) {
  if (shim::IsShimPath(path)) return shim::ShimOpen(flags);
  static const auto real = Next<int (*)(const char*, int)>("__open64_2");
  return real(path, flags);
}

int close(int fd) {
  if (shim::IsShimFd(fd)) return shim::ShimClose(fd);
  static const auto real = Next<int (*)(int)>("close");
  return real(fd);
}

int ioctl(int fd, unsigned long request, ...) noexcept {
  va_list ap;
  va_start(ap, request);
  void* arg = va_arg(ap, void*);
  va_end(ap);
  if (shim::IsShimFd(fd)) return shim::ShimIoctl(fd, request, arg);
  static const auto real = Next<int (*)(int, unsigned long, ...)>("ioctl");
  return real(fd, request, arg);
}

void* mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) noexcept {
  if (shim::IsShimFd(fd)) return shim::ShimMmap(addr, length, prot, flags, fd, offset);
  static const auto real = Next<void* (*)(void*, size_t, int, int, int, off_t)>("mmap");
  return real(addr, length, prot, flags, fd, offset);
}

void* mmap64(void* addr, size_t length, int prot, int flags, int fd, off64_t offset) noexcept {
  if (shim::IsShimFd(fd)) return shim::ShimMmap(addr, length, prot, flags, fd, offset);
  static const auto real = Next<void* (*)(void*, size_t, int, int, int, off64_t)>("mmap64");
  return real(addr, length, prot, flags, fd, offset);
}

ssize_t read(int fd, void* buf, size_t count) {
  if (shim::IsShimFd(fd)) return shim::ShimRead(fd, buf, count);
  static const auto real = Next<ssize_t (*)(int, void*, size_t)>("read");
  return real(fd, buf, count);
}

}  // extern "C"
