#include "soi/host/render/image_source.hpp"

#include <string>

#include "soi/common/image/jpeg.hpp"
#include "soi/common/run/run.hpp"

namespace soi::render {

namespace {

bool FinitePose(const geom::SE3d& T) {
  return T.translation().allFinite() && T.rotation().coeffs().allFinite();
}

}  // namespace

MemorySource::MemorySource(std::unique_ptr<camera::CameraModel> camera)
    : camera_(std::move(camera)) {
  if (camera_ == nullptr) throw std::invalid_argument("MemorySource: camera is null");
}

Status MemorySource::Add(nav::SampleId id, const geom::SE3d& T_world_camera,
                         std::shared_ptr<const image::Image> image) {
  const std::string what = "image source: node " + std::to_string(id);
  if (images_.count(id) != 0) return InvalidArgument(what + " is already there");
  if (!FinitePose(T_world_camera)) return InvalidArgument(what + ": the pose is not finite");
  if (image != nullptr &&
      (image->format() != image::PixelFormat::kRgb8 || image->width() != camera_->width() ||
       image->height() != camera_->height())) {
    return InvalidArgument(what + ": the image is " + std::to_string(image->width()) + "x" +
                           std::to_string(image->height()) + " " +
                           image::PixelFormatName(image->format()) + " (expected " +
                           std::to_string(camera_->width()) + "x" +
                           std::to_string(camera_->height()) + " rgb8)");
  }
  const geom::Vec3d& t = T_world_camera.translation();
  nodes_.push_back({id, T_world_camera, {t.x(), t.y()}});
  images_[id] = std::move(image);
  return Status::Ok();
}

std::shared_ptr<const image::Image> MemorySource::Get(nav::SampleId id) {
  auto it = images_.find(id);
  return it == images_.end() ? nullptr : it->second;
}

Result<std::unique_ptr<DatasetSource>> DatasetSource::Open(const std::filesystem::path& dir,
                                                           const DatasetPoses& poses,
                                                           std::size_t cache_frames) {
  run::PoseSource source;
  if (poses.kind == DatasetPoses::Kind::kBundle) source.bundle_json = poses.bundle_json;
  SOI_ASSIGN_OR_RETURN(run::Run opened, run::OpenRun(dir, source));
  std::unique_ptr<DatasetSource> s(new DatasetSource());
  s->reader_ = std::move(opened.reader);
  s->cache_frames_ = std::max<std::size_t>(cache_frames, 1);
  s->camera_ = std::move(opened.camera);
  std::vector<run::FramePose> fp;
  if (poses.kind == DatasetPoses::Kind::kGiven) {
    for (const auto& [index, T] : poses.given) {
      if (index >= s->reader_->frame_count()) {
        return InvalidArgument(dir.string() + ": pose given for frame index " +
                               std::to_string(index) + " (the dataset has " +
                               std::to_string(s->reader_->frame_count()) + " frames)");
      }
      fp.push_back({index, s->reader_->record(index).frame_number, T});
    }
  } else {
    fp = std::move(opened.poses);
  }
  for (const run::FramePose& p : fp) {
    if (!FinitePose(p.T_world_camera)) {
      return InvalidArgument(dir.string() + ": frame " + std::to_string(p.frame_number) +
                             " has a non-finite pose");
    }
    const geom::Vec3d t = p.T_world_camera.translation();
    s->nodes_.push_back({static_cast<nav::SampleId>(p.index), p.T_world_camera, {t.x(), t.y()}});
  }
  if (s->nodes_.empty()) return InvalidArgument(dir.string() + ": no frame has a pose");
  return s;
}

std::shared_ptr<const image::Image> DatasetSource::Get(nav::SampleId id) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = lru_.begin(); it != lru_.end(); ++it) {
    if (it->first == id) {
      lru_.splice(lru_.begin(), lru_, it);
      return lru_.front().second;
    }
  }
  if (id >= reader_->frame_count()) return nullptr;
  auto bytes = reader_->ReadFrame(static_cast<std::size_t>(id));
  if (!bytes.ok()) {
    last_error_ = bytes.status();
    return nullptr;
  }
  image::JpegDecodeOptions opt;
  opt.output = image::JpegDecodeOptions::Output::kRgb8;
  auto img = image::DecodeJpeg(bytes.value(), opt);
  if (!img.ok()) {
    last_error_ =
        img.status().WithContext(reader_->dir().string() + ": frame index " + std::to_string(id));
    return nullptr;
  }
  auto shared = std::make_shared<const image::Image>(std::move(img.value()));
  lru_.emplace_front(id, shared);
  while (lru_.size() > cache_frames_) lru_.pop_back();
  return shared;
}

Status DatasetSource::last_error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return last_error_;
}

}  // namespace soi::render
