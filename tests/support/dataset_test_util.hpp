// Deterministic frames and records for dataset tests: everything follows from the frame number,
// so a test (or a parent process checking a killed child's output) can recompute what was written.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "soi/common/dataset/metadata.hpp"
#include "soi/common/dataset/record.hpp"

namespace soi::dataset::testing {

inline std::vector<uint8_t> MakeFrame(uint64_t frame_number, size_t min_size, size_t max_size) {
  std::mt19937_64 rng(frame_number * 0x9E3779B97F4A7C15ull + 1);
  const size_t size = min_size + static_cast<size_t>(rng() % (max_size - min_size + 1));
  std::vector<uint8_t> bytes(size);
  for (auto& b : bytes) b = static_cast<uint8_t>(rng());
  // Real frames are JPEG; the layer treats them as opaque, but starting like one helps humans.
  if (size >= 4) {
    bytes[0] = 0xFF;
    bytes[1] = 0xD8;
    bytes[size - 2] = 0xFF;
    bytes[size - 1] = 0xD9;
  }
  return bytes;
}

inline FrameRecord MakeRecord(uint64_t frame_number, size_t max_detections = 6) {
  std::mt19937_64 rng(frame_number ^ 0xD1B54A32D192ED03ull);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  FrameRecord r;
  r.frame_number = frame_number;
  r.capture_time_ns = 1'700'000'000'000'000'000 + static_cast<int64_t>(frame_number) * 33'333'333;
  r.exposure_us = static_cast<uint32_t>(rng() % 20000);
  r.gain = static_cast<float>(u(rng));
  r.flags = static_cast<uint32_t>(rng() & 0xF);
  r.encoder_left = static_cast<int64_t>(rng()) >> 20;
  r.encoder_right = -(static_cast<int64_t>(rng()) >> 20);
  r.odom_x = u(rng);
  r.odom_y = u(rng);
  r.odom_theta = u(rng);
  for (auto& v : r.position) v = u(rng);
  for (auto& v : r.orientation) v = u(rng);
  for (auto& v : r.covariance) v = u(rng);
  r.detections.resize(max_detections == 0 ? 0 : rng() % (max_detections + 1));
  for (auto& d : r.detections) {
    d.family_id = static_cast<uint16_t>(rng() % 4);
    d.tag_id = static_cast<uint32_t>(rng() % 587);
    for (auto& c : d.corners) c = static_cast<float>(u(rng) * 50 + 500);
    for (auto& c : d.centre) c = static_cast<float>(u(rng) * 50 + 500);
    d.decision_margin = static_cast<float>(u(rng) + 20);
  }
  return r;
}

// Checks everything but the location fields the writer fills in.
inline bool SameContent(const FrameRecord& a, const FrameRecord& b) {
  FrameRecord x = a, y = b;
  x.segment_id = y.segment_id = 0;
  x.segment_offset = y.segment_offset = 0;
  x.frame_length = y.frame_length = 0;
  x.frame_crc32c = y.frame_crc32c = 0;
  return x == y;
}

inline Metadata MakeMetadata() {
  Metadata m;
  m.software_version = "soi-test 0.1.0";
  m.camera_intrinsics = {{"model", "paraboloidal"}, {"h", 412.5}, {"cx", 512.0}, {"cy", 511.0}};
  m.floor_plan = {{"walls", {{0, 0, 10, 0}, {10, 0, 10, 8}}}};
  m.fiducials = nlohmann::json::array({{{"id", 3}, {"family", "tag36h11"}}});
  m.config = {{"durability", "every frame"}};
  return m;
}

// A memory file system when there is one (fdatasync costs nothing there), else the temp dir.
// Process-kill tests use it: page-cache contents survive a killed process, so a real disk adds
// only time.
inline std::filesystem::path FastScratchDir() {
  std::error_code ec;
  if (std::filesystem::is_directory("/dev/shm", ec) && ::access("/dev/shm", W_OK) == 0) {
    return "/dev/shm";
  }
  return std::filesystem::temp_directory_path();
}

// A fresh, empty directory under the system temp dir, removed on destruction.
class TempDir {
 public:
  // `base` empty: the system temp directory.
  explicit TempDir(const std::string& tag, const std::filesystem::path& base = {}) {
    path_ = (base.empty() ? std::filesystem::temp_directory_path() : base) /
            ("soi-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter()++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::filesystem::path path_;
};

}  // namespace soi::dataset::testing
