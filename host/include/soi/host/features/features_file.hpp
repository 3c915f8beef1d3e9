// The features file `soi features` writes and the renderer reads (docs/features.md): the global
// features of a run with their observations by image id (the dataset's frame index) and, where
// triangulated, their 3-D point in the world frame.
//
// Little-endian binary:
//   header   "SOIFEAT1" (8 bytes), u32 version (1), u32 feature count, u64 observation count,
//            u32 image count, u32 reserved (0)
//   images   image count x (i64 id, u64 frame number): the images the features were found in
//   features feature count x (f64 x, y, z (NaN: not triangulated), f32 residual_px, u32 tracks,
//            i64 source image id, u32 observation count n, then n x (i64 image id, f32 x, f32 y))
//   trailer  u32 CRC32C of every byte before it
// Observations of one feature are sorted by image id, one per image, every id among the images.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/features/globalize.hpp"

namespace soi::features {

struct FeaturesFile {
  struct Image {
    nav::SampleId id = nav::kNoSample;
    std::uint64_t frame_number = 0;
  };
  std::vector<Image> images;
  FeatureSet set;
};

// The file's bytes, and back. Decode errors name the byte offset and what was expected there
// ("features: byte 52: feature 3: observation 2 names image 17, not among the file's images").
std::vector<std::uint8_t> EncodeFeatures(const FeaturesFile& file);
Result<FeaturesFile> DecodeFeatures(std::span<const std::uint8_t> bytes);

// Written through a temporary file and renamed (a crash leaves the old file or none).
Status WriteFeatures(const std::filesystem::path& path, const FeaturesFile& file);
// kNotFound / kIoError for the file, kCorrupt (with the path) for its contents.
Result<FeaturesFile> ReadFeatures(const std::filesystem::path& path);

}  // namespace soi::features
