#include "soi/host/spacetime/correspondence.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace soi::spacetime {
namespace {

constexpr float kFixed = 16.0f;  // 1/16 pixel

int PresetOf(const std::string& p) {
  if (p == "ultrafast") return cv::DISOpticalFlow::PRESET_ULTRAFAST;
  if (p == "fast") return cv::DISOpticalFlow::PRESET_FAST;
  return cv::DISOpticalFlow::PRESET_MEDIUM;
}

cv::Mat Gray(const cv::Mat& m, int w, int h) {
  cv::Mat g;
  if (m.channels() == 3) {
    cv::cvtColor(m, g, cv::COLOR_RGB2GRAY);
  } else {
    g = m;
  }
  if (g.cols != w || g.rows != h) cv::resize(g, g, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  return g;
}

// Pixels of `fwd` whose correspondence, carried back by `bwd`, returns within the tolerance.
cv::Mat Consistent(const cv::Mat& fwd, const cv::Mat& bwd, double tol) {
  cv::Mat map(fwd.size(), CV_32FC2);
  for (int y = 0; y < fwd.rows; ++y)
    for (int x = 0; x < fwd.cols; ++x) {
      const cv::Vec2f f = fwd.at<cv::Vec2f>(y, x);
      map.at<cv::Vec2f>(y, x) = cv::Vec2f(x + f[0], y + f[1]);
    }
  cv::Mat back;
  cv::remap(bwd, back, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(1e6, 1e6));
  cv::Mat ok(fwd.size(), CV_8U);
  for (int y = 0; y < fwd.rows; ++y)
    for (int x = 0; x < fwd.cols; ++x) {
      const cv::Vec2f f = fwd.at<cv::Vec2f>(y, x), b = back.at<cv::Vec2f>(y, x);
      const float ex = f[0] + b[0], ey = f[1] + b[1];
      const float lim = static_cast<float>(tol) + 0.05f * std::hypot(f[0], f[1]);
      const cv::Vec2f t = map.at<cv::Vec2f>(y, x);
      const bool inside = t[0] >= 0 && t[1] >= 0 && t[0] <= fwd.cols - 1 && t[1] <= fwd.rows - 1;
      ok.at<std::uint8_t>(y, x) = inside && ex * ex + ey * ey <= lim * lim ? 255 : 0;
    }
  return ok;
}

Field Pack(const cv::Mat& flow, cv::Mat reliable) {
  Field f;
  flow.convertTo(f.flow, CV_16SC2, kFixed);
  f.reliable = std::move(reliable);
  for (int y = 0; y < flow.rows; ++y)
    for (int x = 0; x < flow.cols; ++x)
      if (f.reliable.at<std::uint8_t>(y, x)) {
        const cv::Vec2f v = flow.at<cv::Vec2f>(y, x);
        f.max_motion = std::max(f.max_motion, std::hypot(v[0], v[1]));
      }
  return f;
}

}  // namespace

Status FlowOptions::Validate() const {
  if (preset != "ultrafast" && preset != "fast" && preset != "medium")
    return InvalidArgument("flow preset '" + preset + "': expected ultrafast, fast or medium");
  if (!(scale >= 0 && scale <= 1))
    return InvalidArgument("flow scale must lie in (0, 1] (0: at most 480 pixels wide)");
  if (!(fb_tolerance > 0)) return InvalidArgument("fb_tolerance must be positive");
  return Status::Ok();
}

Result<CorrespondenceFields> CorrespondenceFields::Compute(
    const NavigationSpace& space, const FrameSource& frames, double spacing_deg,
    const FlowOptions& o, const std::function<void(int, int)>& on_edge) {
  SOI_RETURN_IF_ERROR(o.Validate());
  CorrespondenceFields cf;
  const cv::Mat& first = frames(0);
  const double scale = o.scale > 0 ? o.scale : std::min(1.0, 480.0 / first.cols);
  cf.width_ = std::max(8, static_cast<int>(std::lround(first.cols * scale)));
  cf.height_ = std::max(8, static_cast<int>(std::lround(first.rows * scale)));
  std::unordered_map<nav::SampleId, cv::Mat> gray;
  auto gray_of = [&](nav::SampleId id) -> const cv::Mat& {
    auto it = gray.find(id);
    if (it == gray.end()) it = gray.emplace(id, Gray(frames(id), cf.width_, cf.height_)).first;
    return it->second;
  };
  cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(PresetOf(o.preset));
  // With a store, each field goes to the file as it is made (its offset kept) and memory holds
  // only the current edge's.
  std::FILE* out = nullptr;
  std::vector<std::pair<std::uint64_t, std::size_t>> offsets;
  std::vector<float> max_motion;
  const std::size_t flow_bytes = static_cast<std::size_t>(cf.width_) * cf.height_ * 4,
                    field_bytes = flow_bytes + static_cast<std::size_t>(cf.width_) * cf.height_;
  if (!o.store.empty()) {
    out = std::fopen(o.store.c_str(), "wb");
    if (!out) return ErrnoStatus("correspondence fields: cannot create " + o.store.string(), errno);
  }
  auto keep = [&](nav::SampleId i, nav::SampleId j, Field f) -> Status {
    if (!out) {
      cf.fields_.emplace(Key(i, j), std::move(f));
      return Status::Ok();
    }
    offsets.emplace_back(Key(i, j), offsets.size() * field_bytes);
    max_motion.push_back(f.max_motion);
    if (std::fwrite(f.flow.data, 1, flow_bytes, out) != flow_bytes ||
        std::fwrite(f.reliable.data, 1, field_bytes - flow_bytes, out) != field_bytes - flow_bytes)
      return ErrnoStatus("correspondence fields: writing " + o.store.string(), errno);
    return Status::Ok();
  };
  const std::vector<nav::Edge> edges = space.edges();
  const auto t0 = std::chrono::steady_clock::now();
  int done = 0;
  for (const nav::Edge& e : edges) {
    cv::Mat fwd, bwd;
    dis->calc(gray_of(e.a), gray_of(e.b), fwd);
    dis->calc(gray_of(e.b), gray_of(e.a), bwd);
    cv::Mat ok_f = Consistent(fwd, bwd, o.fb_tolerance),
            ok_b = Consistent(bwd, fwd, o.fb_tolerance);
    EdgeReport r;
    r.edge = e;
    r.reliable_frac = 0.5 * (cv::countNonZero(ok_f) + cv::countNonZero(ok_b)) /
                      (static_cast<double>(cf.width_) * cf.height_);
    Field fa = Pack(fwd, std::move(ok_f)), fb = Pack(bwd, std::move(ok_b));
    r.motion_frac = std::max(fa.max_motion, fb.max_motion) / std::max(cf.width_, cf.height_);
    const geom::Vec2d ca = space.camera_coords(space.frame(e.a).camera),
                      cb = space.camera_coords(space.frame(e.b).camera);
    r.angle_deg = (ca - cb).norm() * spacing_deg;
    r.beyond_limits = r.angle_deg > o.max_angle_deg || r.motion_frac > o.max_motion_frac;
    cf.reports_.push_back(r);
    Status st = keep(e.a, e.b, std::move(fa));
    if (st.ok()) st = keep(e.b, e.a, std::move(fb));
    if (!st.ok()) {
      std::fclose(out);
      return st;
    }
    // Grey frames are cheap to make again: the cache stays bounded however long the video.
    if (gray.size() > 1024) gray.clear();
    if (on_edge) on_edge(++done, static_cast<int>(edges.size()));
  }
  if (out) {
    if (std::fclose(out) != 0)
      return ErrnoStatus("correspondence fields: closing " + o.store.string(), errno);
    SOI_RETURN_IF_ERROR(cf.Map(o.store, offsets, max_motion, flow_bytes));
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  cf.seconds_per_edge_ = edges.empty() ? 0 : secs / static_cast<double>(edges.size());
  return cf;
}

Status CorrespondenceFields::Map(const std::filesystem::path& file,
                                 const std::vector<std::pair<std::uint64_t, std::size_t>>& offsets,
                                 const std::vector<float>& max_motion, std::size_t flow_bytes) {
  store_ = file;
  if (offsets.empty()) return Status::Ok();
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return ErrnoStatus("correspondence fields: opening " + file.string(), errno);
  const std::size_t field_bytes = flow_bytes + static_cast<std::size_t>(width_) * height_;
  const std::size_t size = offsets.size() * field_bytes;
  void* p = ::mmap(nullptr, size, PROT_READ, MAP_SHARED, fd, 0);
  const int err = errno;
  ::close(fd);
  if (p == MAP_FAILED) return ErrnoStatus("correspondence fields: mapping " + file.string(), err);
  mapping_ = std::shared_ptr<void>(p, [size](void* q) { ::munmap(q, size); });
  auto* base = static_cast<std::uint8_t*>(p);
  for (std::size_t k = 0; k < offsets.size(); ++k) {
    Field f;
    // Read-only pages: the headers are never written through.
    f.flow = cv::Mat(height_, width_, CV_16SC2, base + offsets[k].second);
    f.reliable = cv::Mat(height_, width_, CV_8U, base + offsets[k].second + flow_bytes);
    f.max_motion = max_motion[k];
    fields_.emplace(offsets[k].first, std::move(f));
  }
  return Status::Ok();
}

const Field* CorrespondenceFields::Get(nav::SampleId i, nav::SampleId j) const {
  const auto it = fields_.find(Key(i, j));
  return it == fields_.end() ? nullptr : &it->second;
}

std::size_t CorrespondenceFields::bytes() const {
  return fields_.size() * static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 5;
}

std::string CorrespondenceFields::Summary() const {
  std::size_t beyond = 0;
  double worst_motion = 0, worst_angle = 0, reliable = 0;
  for (const EdgeReport& r : reports_) {
    beyond += r.beyond_limits;
    worst_motion = std::max(worst_motion, r.motion_frac);
    worst_angle = std::max(worst_angle, r.angle_deg);
    reliable += r.reliable_frac;
  }
  return fmt::format(
      "correspondence fields: {} edges at {} x {} ({:.1f} ms an edge, both directions; {:.0f} "
      "MB{}), {:.1f} % of pixels pass the forward-backward check; longest correspondence {:.1f} % "
      "of the image, widest edge {:.1f} deg; {} edges beyond the seed's limits (15 deg, 10 %)",
      reports_.size(), width_, height_, 1e3 * seconds_per_edge_, bytes() / 1e6,
      store_.empty() ? " in memory" : " in " + store_.filename().string(),
      100 * reliable / std::max<std::size_t>(1, reports_.size()), 100 * worst_motion, worst_angle,
      beyond);
}

}  // namespace soi::spacetime
