// Private to the camera backends: one mmap'ed buffer (a V4L2 driver buffer or a libcamera
// dmabuf plane), unmapped when it goes. Thread-compatible.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <utility>

namespace soi::cart::cameras {

class Mapping {
 public:
  Mapping(void* addr, std::size_t length) : addr_(addr), length_(length) {}
  ~Mapping() {
    if (addr_ != MAP_FAILED && addr_ != nullptr) ::munmap(addr_, length_);
  }
  Mapping(Mapping&& o) noexcept
      : addr_(std::exchange(o.addr_, nullptr)), length_(std::exchange(o.length_, 0)) {}
  Mapping& operator=(Mapping&&) = delete;
  Mapping(const Mapping&) = delete;
  Mapping& operator=(const Mapping&) = delete;
  const std::uint8_t* data() const { return static_cast<const std::uint8_t*>(addr_); }
  std::size_t length() const { return length_; }

 private:
  void* addr_;
  std::size_t length_;
};

}  // namespace soi::cart::cameras
