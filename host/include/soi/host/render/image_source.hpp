// Where the renderer's captured images come from: the nodes of a sea of images (their ids,
// capture-plane positions and poses, the capture camera) and their decoded pixels when in
// memory. The compression tree and the prefetcher implement it for the container file; this
// header has an in-memory source and one over a capture dataset.
#pragma once

#include <cstddef>
#include <filesystem>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/navspace/types.hpp"

namespace soi::render {

// One captured image: its node id, its pose (T_world_camera, the centre of projection at the
// translation) and where it lies on the capture plane.
struct SourceNode {
  nav::SampleId id = nav::kNoSample;
  geom::SE3d T_world_camera;
  geom::Vec2d plane_position = geom::Vec2d::Zero();
};

// The renderer's view of the captured images. nodes() and camera() are fixed for the source's
// lifetime and may be read from any thread; Get may be called from one thread at a time (the
// renderer calls it on the thread that calls Render) unless an implementation says more.
class ImageSource {
 public:
  virtual ~ImageSource() = default;
  // The capture camera every image was taken with (image size = the images' size).
  virtual const camera::CameraModel& camera() const = 0;
  virtual const std::vector<SourceNode>& nodes() const = 0;
  // The decoded image (kRgb8, camera()'s size) of node `id`, or null when it is not in memory
  // (not yet fetched, or unknown). The image stays valid as long as the pointer is held.
  virtual std::shared_ptr<const image::Image> Get(nav::SampleId id) = 0;
};

// Images held in memory (a test, a benchmark, a viewer that decoded everything). Not
// synchronised: fill it, then hand it to a renderer.
class MemorySource final : public ImageSource {
 public:
  explicit MemorySource(std::unique_ptr<camera::CameraModel> camera);
  // Adds a node with its image (kRgb8 of the camera's size; null = known but not in memory).
  // InvalidArgument for a used id, a non-finite pose or an image of another size or format.
  Status Add(nav::SampleId id, const geom::SE3d& T_world_camera,
             std::shared_ptr<const image::Image> image);

  const camera::CameraModel& camera() const override { return *camera_; }
  const std::vector<SourceNode>& nodes() const override { return nodes_; }
  std::shared_ptr<const image::Image> Get(nav::SampleId id) override;

 private:
  std::unique_ptr<camera::CameraModel> camera_;
  std::vector<SourceNode> nodes_;
  std::unordered_map<nav::SampleId, std::shared_ptr<const image::Image>> images_;
};

// Where a dataset source takes its poses from.
struct DatasetPoses {
  enum class Kind { kLive, kBundle, kGiven };
  Kind kind = Kind::kLive;
  std::filesystem::path bundle_json;  // kBundle
  // kGiven: by frame index (e.g. interpolated from a simulator truth log by the caller).
  std::map<std::size_t, geom::SE3d> given;
};

// A capture dataset: node id = frame index in the dataset. Frames are decoded on demand and the
// last `cache_frames` decoded ones kept. Get is serialised by a mutex (thread-safe); the rest
// is immutable after Open.
class DatasetSource final : public ImageSource {
 public:
  // Errors name the dataset, the pose file and entry, or the camera field.
  static Result<std::unique_ptr<DatasetSource>> Open(const std::filesystem::path& dir,
                                                     const DatasetPoses& poses,
                                                     std::size_t cache_frames = 16);

  const camera::CameraModel& camera() const override { return *camera_; }
  const std::vector<SourceNode>& nodes() const override { return nodes_; }
  // Null for an unknown id or a frame that fails to decode (the error is kept: last_error()).
  std::shared_ptr<const image::Image> Get(nav::SampleId id) override;
  Status last_error() const;
  const dataset::DatasetReader& reader() const { return *reader_; }

 private:
  DatasetSource() = default;
  std::unique_ptr<dataset::DatasetReader> reader_;
  std::unique_ptr<camera::CameraModel> camera_;
  std::vector<SourceNode> nodes_;
  std::size_t cache_frames_ = 16;
  mutable std::mutex mu_;
  std::list<std::pair<nav::SampleId, std::shared_ptr<const image::Image>>> lru_;
  Status last_error_;
};

}  // namespace soi::render
