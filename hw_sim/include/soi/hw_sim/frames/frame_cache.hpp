// Frames rendered ahead for a scripted run (docs/simulator.md "Render-ahead"): `count` frames of
// `frame_bytes` each, in anonymous memory within a budget, or in a file-backed shared mapping in
// a directory for runs larger than RAM (the file is unlinked as soon as it is mapped, so nothing
// is left behind however the process ends).
//
// Thread-safety: the frames are written once before serving and only read afterwards; the class
// itself does no locking.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>

#include "soi/common/core/status.hpp"

namespace soi::sim {

class FrameCache {
 public:
  // kInvalidArgument when more memory than `memory_budget` is asked for;
  // with `dir` the budget does not apply.
  static Result<FrameCache> Create(std::size_t count, std::size_t frame_bytes,
                                   std::size_t memory_budget,
                                   const std::optional<std::filesystem::path>& dir);
  FrameCache() = default;
  ~FrameCache();
  FrameCache(FrameCache&& other) noexcept;
  FrameCache& operator=(FrameCache&& other) noexcept;
  FrameCache(const FrameCache&) = delete;
  FrameCache& operator=(const FrameCache&) = delete;

  std::size_t count() const { return count_; }
  std::size_t frame_bytes() const { return frame_bytes_; }
  bool file_backed() const { return file_backed_; }
  std::span<std::uint8_t> frame(std::size_t i) { return {data_ + i * frame_bytes_, frame_bytes_}; }
  std::span<const std::uint8_t> frame(std::size_t i) const {
    return {data_ + i * frame_bytes_, frame_bytes_};
  }

 private:
  void Unmap();
  std::uint8_t* data_ = nullptr;
  std::size_t count_ = 0, frame_bytes_ = 0, mapped_ = 0;
  bool file_backed_ = false;
};

}  // namespace soi::sim
