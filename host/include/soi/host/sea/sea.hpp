// Compression of a capture run into a sea-of-images container, and decoding of its images
// (vis2002 section 5). Compress builds the tree (tree.hpp), encodes each reference image and each
// residual against the decoded reference it is predicted from (so the decoder sees what the
// encoder saw), and writes the container (container.hpp). SeaDecoder turns blob bytes back into
// images: a reference decodes alone, a residual needs its reference's decoded image.
//
// Compress is a blocking call using options.threads workers; the progress reporter is called from
// them (it is thread-safe). SeaDecoder is immutable after Create; its const members may run from
// many threads at once.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/sea/codec.hpp"
#include "soi/host/sea/container.hpp"
#include "soi/host/sea/predictor.hpp"
#include "soi/host/sea/tree.hpp"

namespace soi::sea {

// The predictor of `kind` for a camera and (for the proxy warp) a proxy. Unavailable when the
// kind needs a proxy and there is none, or is not built in.
Result<std::unique_ptr<Predictor>> MakePredictor(PredictorKind kind,
                                                 const std::optional<scene::Proxy>& proxy);
// Whether this build has the proxy-warp predictor.
bool ProxyWarpAvailable();

struct CompressInput {
  camera::CameraSpec camera;
  std::vector<geom::SE3d> poses;             // T_world_camera per captured image
  std::vector<std::uint64_t> frame_numbers;  // per captured image
  // Captured image i as RGB8 of the camera's size (called once per image from the workers).
  std::function<Result<image::Image>(std::size_t)> load;
  std::optional<scene::Proxy> proxy;
  nlohmann::json source = nlohmann::json::object();  // what the images came from (metadata)
};

struct CompressOptions {
  TreeOptions tree;  // tree.energy is filled in for kResidualEnergy
  CodecOptions codec;
  PredictorKind predictor = PredictorKind::kDifferencing;
  bool optimize = false;  // per-residual proxy offsets (only with a predictor that has them)
  OffsetSearchOptions search;
  int energy_size = 128;  // thumbnail side for the residual-energy collapse priority
  int threads = 2;
  // Work units (`soi batch compress`, docs/batch.md). The tree is planned the same way in every
  // unit and the blobs go into the file group by group (a reference, then its residuals) in a
  // fixed order, so a container assembled from parts is byte-identical to one run's.
  //   part_out set: encode only groups [group_begin, group_end) (end 0: to the last) into that
  //                 part file instead of a container (Compress's `out` is not written);
  //   from_parts:   encode nothing; the container from parts that cover every group once.
  std::filesystem::path part_out;
  std::size_t group_begin = 0, group_end = 0;
  std::vector<std::filesystem::path> from_parts;
  // Empty when valid, else what is wrong.
  Status Validate() const;
};

// The number of reference groups the tree of `input` has (a work unit encodes a range of them).
Result<std::size_t> CountReferenceGroups(const CompressInput& input,
                                         const CompressOptions& options);

struct CompressSummary {
  std::size_t images = 0, nodes = 0, references = 0, residuals = 0, placeholders = 0;
  int depth = 0;
  std::uint64_t file_bytes = 0, reference_bytes = 0, residual_bytes = 0;
  std::uint64_t raw_bytes = 0;  // images x width x height x 3
  std::vector<double> psnr;     // per captured image, decoded against captured, valid pixels
  double mean_psnr = 0, min_psnr = 0;
  double mean_energy_before = 0, mean_energy_after = 0;  // residual energy, optimisation
  double seconds_tree = 0, seconds_total = 0;
  std::string predictor, codec;
  std::vector<std::string> notes;  // what was skipped and why
  double ratio() const { return file_bytes ? static_cast<double>(raw_bytes) / file_bytes : 0; }
};

Result<CompressSummary> Compress(const CompressInput& input, const CompressOptions& options,
                                 const std::filesystem::path& out,
                                 ProgressReporter* progress = nullptr);

// Pixels the camera sees (nonzero), for PSNR over the mirror's image only.
image::Image ValidMask(const camera::CameraModel& camera);

class SeaDecoder {
 public:
  // The camera from the container's metadata and the predictor of its header (with the proxy
  // stored in the metadata).
  static Result<std::unique_ptr<SeaDecoder>> Create(const SeaDirectory& directory);

  using BlobFetch = std::function<Result<std::vector<std::uint8_t>>(std::int32_t blob)>;
  // A stored node's image from its blob bytes (checked against the index).
  Result<image::Image> DecodeReference(std::int32_t node, std::span<const std::uint8_t> blob) const;
  Result<image::Image> DecodeResidual(std::int32_t node, const image::Image& reference,
                                      std::span<const std::uint8_t> blob) const;
  // Any node: a placeholder resolves to the node storing its image; a residual fetches its
  // reference's blob too.
  Result<image::Image> DecodeNode(std::int32_t node, const BlobFetch& fetch) const;
  // The blobs DecodeNode reads for `node` (1 for a reference, 2 for a residual).
  std::vector<std::int32_t> BlobsFor(std::int32_t node) const;

  const camera::CameraModel& camera() const { return *camera_; }
  const SeaDirectory& directory() const { return *dir_; }

 private:
  SeaDecoder() = default;
  const SeaDirectory* dir_ = nullptr;
  std::unique_ptr<camera::CameraModel> camera_;
  std::unique_ptr<Predictor> predictor_;
};

}  // namespace soi::sea
