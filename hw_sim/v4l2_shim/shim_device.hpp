// The emulated UVC camera behind the V4L2 shim (docs/simulator.md "V4L2 shim"): one device node
// path answered with soi-sim's camera frame stream. interpose.cpp routes the application's
// open/close/ioctl/mmap/read calls on that node here; everything else goes to libc.
//
// The application's descriptor is a real eventfd (EFD_SEMAPHORE) whose count is the number of
// filled buffers waiting for VIDIOC_DQBUF, so poll/select/epoll work on it unchanged. Buffers
// live in one memfd; VIDIOC_QUERYBUF hands out offsets into it and the application's mmap of
// the node becomes an mmap of the memfd, so its munmap needs no help.
//
// Thread-safety: every entry point takes the device's mutex; a frame thread (running between
// STREAMON and STREAMOFF) owns the simulator connection and fills queued buffers.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>

namespace soi::sim::v4l2_shim {

// The device path the shim answers (SOI_V4L2_SHIM_DEVICE, default /dev/video-soi-sim).
bool IsShimPath(const char* path);
// Opens the emulated device; returns the descriptor or -1 with errno set.
int ShimOpen(int flags);
bool IsShimFd(int fd);
// Each returns the call's result, with errno set on failure (the errno a real driver gives).
int ShimClose(int fd);
int ShimIoctl(int fd, unsigned long request, void* arg);
void* ShimMmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset);
ssize_t ShimRead(int fd, void* buf, std::size_t count);

}  // namespace soi::sim::v4l2_shim
