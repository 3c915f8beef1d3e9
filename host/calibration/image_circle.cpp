#include "soi/host/calibration/image_circle.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "soi/common/core/stats.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/image/jpeg.hpp"

namespace soi::calib {

namespace {

// Otsu's threshold of a 256-bin histogram: the split maximizing the between-class variance.
int OtsuThreshold(const std::vector<std::uint8_t>& v) {
  std::array<double, 256> hist{};
  for (std::uint8_t x : v) hist[x] += 1;
  const double n = static_cast<double>(v.size());
  double sum_all = 0;
  for (int i = 0; i < 256; ++i) sum_all += i * hist[static_cast<std::size_t>(i)];
  double w0 = 0, sum0 = 0, best = -1;
  int t_best = 0;
  for (int t = 0; t < 255; ++t) {
    w0 += hist[static_cast<std::size_t>(t)];
    sum0 += t * hist[static_cast<std::size_t>(t)];
    const double w1 = n - w0;
    if (w0 <= 0 || w1 <= 0) continue;
    const double m0 = sum0 / w0, m1 = (sum_all - sum0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      t_best = t;
    }
  }
  return t_best;
}

struct Circle {
  double cx = 0, cy = 0, r = 0;
};

// Kasa's algebraic fit (x^2 + y^2 + D x + E y + F = 0, linear least squares), then Gauss-Newton
// on the geometric distances, which the algebraic fit biases on a partial arc. Written here:
// OpenCV's circle fits are minimum-enclosing or ellipse fits, neither a least-squares circle.
bool FitCircle(const std::vector<Eigen::Vector2d>& p, Circle* c) {
  if (p.size() < 3) return false;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Eigen::Vector2d& q : p) {
    const Eigen::Vector3d row(q.x(), q.y(), 1.0);
    a += row * row.transpose();
    b -= row * q.squaredNorm();
  }
  const Eigen::Vector3d def = a.ldlt().solve(b);
  c->cx = -def[0] / 2;
  c->cy = -def[1] / 2;
  const double r2 = c->cx * c->cx + c->cy * c->cy - def[2];
  if (!(r2 > 0) || !std::isfinite(r2)) return false;
  c->r = std::sqrt(r2);
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const Eigen::Vector2d& q : p) {
      const Eigen::Vector2d d(q.x() - c->cx, q.y() - c->cy);
      const double n = d.norm();
      if (n < 1e-9) continue;
      const Eigen::Vector3d j(-d.x() / n, -d.y() / n, -1.0);
      jtj += j * j.transpose();
      jtr += j * (n - c->r);
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) return false;
    c->cx += step[0];
    c->cy += step[1];
    c->r += step[2];
    if (step.norm() < 1e-6) break;
  }
  return c->r > 0 && std::isfinite(c->cx) && std::isfinite(c->cy);
}

}  // namespace

Status ImageCircleOptions::Validate() const {
  if (rays < 16) return InvalidArgument("image circle: rays must be >= 16");
  if (!(trim_sigmas > 0)) return InvalidArgument("image circle: trim_sigmas must be positive");
  if (min_rim_points < 3) return InvalidArgument("image circle: min_rim_points must be >= 3");
  if (!(max_dark_ratio > 0 && max_dark_ratio < 1))
    return InvalidArgument("image circle: max_dark_ratio must be in (0, 1)");
  if (!(max_rms_px > 0)) return InvalidArgument("image circle: max_rms_px must be positive");
  if (!(min_dark_fraction >= 0 && min_dark_fraction < 1))
    return InvalidArgument("image circle: min_dark_fraction must be in [0, 1)");
  return Status::Ok();
}

ImageCircleFinder::ImageCircleFinder(int width, int height)
    : width_(std::max(width, 0)),
      height_(std::max(height, 0)),
      max_(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), 0) {}

Status ImageCircleFinder::Add(image::ConstImageView frame) {
  if (frame.width != width_ || frame.height != height_) {
    return InvalidArgument(fmt::format("image circle: frame of {}x{}, expected {}x{}", frame.width,
                                       frame.height, width_, height_));
  }
  const bool rgb = frame.format == image::PixelFormat::kRgb8;
  if (!rgb && frame.format != image::PixelFormat::kGray8) {
    return InvalidArgument(std::string("image circle: frame format ") +
                           image::PixelFormatName(frame.format) + ", expected gray8 or rgb8");
  }
  for (int y = 0; y < height_; ++y) {
    const std::uint8_t* row = frame.row(y);
    std::uint8_t* m = max_.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width_);
    for (int x = 0; x < width_; ++x) {
      // BT.601 luma in integers; the rim is a contrast edge, any luma will do.
      const int v =
          rgb ? (77 * row[3 * x] + 150 * row[3 * x + 1] + 29 * row[3 * x + 2]) >> 8 : row[x];
      m[x] = std::max<std::uint8_t>(m[x], static_cast<std::uint8_t>(v));
    }
  }
  ++frames_;
  return Status::Ok();
}

ImageCircle ImageCircleFinder::Fit(const ImageCircleOptions& o) const {
  ImageCircle out;
  out.frames = frames_;
  if (frames_ == 0 || max_.empty()) {
    out.why_not = "no frames";
    return out;
  }
  const int t = OtsuThreshold(max_);
  out.threshold = t;
  double sx = 0, sy = 0, n_in = 0;
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) {
      if (max_[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
               static_cast<std::size_t>(x)] > t) {
        sx += x;
        sy += y;
        n_in += 1;
      }
    }
  }
  const double total = static_cast<double>(max_.size());
  // The surround must be dark against the scene, not the darker half of a lit image.
  double sum_dark = 0, sum_lit = 0;
  for (std::uint8_t v : max_) (v > t ? sum_lit : sum_dark) += v;
  const double mean_dark = sum_dark / std::max(total - n_in, 1.0);
  const double mean_lit = sum_lit / std::max(n_in, 1.0);
  if (1.0 - n_in / total < o.min_dark_fraction || mean_dark > o.max_dark_ratio * mean_lit) {
    out.why_not = fmt::format(
        "{:.1f} % of the image is darker than {} over {} frames (mean {:.0f} against {:.0f} lit): "
        "the mirror fills the sensor, no rim to measure",
        100.0 * (1.0 - n_in / total), t, frames_, mean_dark, mean_lit);
    return out;
  }
  const Eigen::Vector2d centroid(sx / n_in, sy / n_in);
  auto value = [&](double x, double y) {  // bilinear, clamped to the image
    x = std::clamp(x, 0.0, width_ - 1.0);
    y = std::clamp(y, 0.0, height_ - 1.0);
    const int x0 = std::min(static_cast<int>(x), width_ - 2 < 0 ? 0 : width_ - 2);
    const int y0 = std::min(static_cast<int>(y), height_ - 2 < 0 ? 0 : height_ - 2);
    const int x1 = std::min(x0 + 1, width_ - 1), y1 = std::min(y0 + 1, height_ - 1);
    const double fx = x - x0, fy = y - y0;
    auto at = [&](int xx, int yy) {
      return static_cast<double>(
          max_[static_cast<std::size_t>(yy) * static_cast<std::size_t>(width_) +
               static_cast<std::size_t>(xx)]);
    };
    return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x1, y0)) +
           fy * ((1 - fx) * at(x0, y1) + fx * at(x1, y1));
  };
  std::vector<Eigen::Vector2d> rim;
  constexpr double kStep = 0.5;
  for (int a = 0; a < o.rays; ++a) {
    const double phi = 2 * M_PI * a / o.rays;
    const Eigen::Vector2d dir(std::cos(phi), std::sin(phi));
    double prev = value(centroid.x(), centroid.y());
    bool have = false, clipped = false;
    Eigen::Vector2d crossing = centroid;
    for (double s = kStep;; s += kStep) {
      const Eigen::Vector2d q = centroid + s * dir;
      if (q.x() < 0.5 || q.y() < 0.5 || q.x() > width_ - 1.5 || q.y() > height_ - 1.5) {
        clipped = prev > t;  // still inside at the border: the rim is off the sensor here
        break;
      }
      const double v = value(q.x(), q.y());
      if (prev > t && v <= t) {
        const double f = (prev - t) / std::max(prev - v, 1e-9);
        crossing = centroid + (s - kStep + f * kStep) * dir;
        have = true;
      }
      prev = v;
    }
    if (have && !clipped) rim.push_back(crossing);
  }
  out.rim_points_total = static_cast<int>(rim.size());
  if (static_cast<int>(rim.size()) < o.min_rim_points) {
    out.why_not = fmt::format(
        "{} of {} rays from the bright region's centroid ({:.1f}, {:.1f}) cross a rim inside the "
        "image ({} needed): the image circle lies mostly off the sensor",
        rim.size(), o.rays, centroid.x(), centroid.y(), o.min_rim_points);
    return out;
  }
  Circle c;
  std::vector<Eigen::Vector2d> kept = rim;
  for (int round = 0; round < 6; ++round) {
    if (!FitCircle(kept, &c)) {
      out.why_not = fmt::format("the circle fit to {} rim points did not converge", kept.size());
      return out;
    }
    std::vector<double> res;
    for (const Eigen::Vector2d& q : rim)
      res.push_back(std::abs((q - Eigen::Vector2d(c.cx, c.cy)).norm() - c.r));
    const double sigma = std::max(1.4826 * Percentile(res, 0.5), 0.05);
    std::vector<Eigen::Vector2d> next;
    for (std::size_t i = 0; i < rim.size(); ++i)
      if (res[i] <= o.trim_sigmas * sigma) next.push_back(rim[i]);
    const bool same = next.size() == kept.size();
    kept = std::move(next);
    if (same || static_cast<int>(kept.size()) < o.min_rim_points) break;
  }
  if (static_cast<int>(kept.size()) < o.min_rim_points || !FitCircle(kept, &c)) {
    out.why_not =
        fmt::format("{} of {} rim points fit one circle ({} needed): the rim is not a circle here",
                    kept.size(), rim.size(), o.min_rim_points);
    return out;
  }
  double ss = 0;
  for (const Eigen::Vector2d& q : kept) {
    const double r = (q - Eigen::Vector2d(c.cx, c.cy)).norm() - c.r;
    ss += r * r;
  }
  out.rms_px = std::sqrt(ss / static_cast<double>(kept.size()));
  if (out.rms_px > o.max_rms_px) {
    out.why_not = fmt::format(
        "{} rim points lie {:.2f} px RMS from their best circle (at most {:g} expected): the "
        "boundary of the lit region is not a circle",
        kept.size(), out.rms_px, o.max_rms_px);
    return out;
  }
  out.found = true;
  out.cx = c.cx;
  out.cy = c.cy;
  out.radius_px = c.r;
  out.rim_points = static_cast<int>(kept.size());
  return out;
}

Result<ImageCircle> MeasureImageCircle(const std::filesystem::path& dir, int max_frames,
                                       const ImageCircleOptions& options,
                                       const std::function<void(int, int)>& on_frame) {
  SOI_RETURN_IF_ERROR(options.Validate());
  if (max_frames < 1) return InvalidArgument("image circle: max_frames must be >= 1");
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<dataset::DatasetReader> reader,
                       dataset::DatasetReader::Open(dir));
  const std::size_t n = reader->frame_count();
  if (n == 0) return InvalidArgument(dir.string() + ": no frames to measure the image circle on");
  SOI_ASSIGN_OR_RETURN(image::JpegDecoder decoder, image::JpegDecoder::Create());
  image::JpegDecodeOptions jo;
  jo.output = image::JpegDecodeOptions::Output::kGray8;
  const int m = static_cast<int>(std::min<std::size_t>(n, static_cast<std::size_t>(max_frames)));
  std::optional<ImageCircleFinder> finder;
  image::Image frame;
  for (int i = 0; i < m; ++i) {
    const std::size_t k = m == 1 ? 0 : static_cast<std::size_t>(i) * (n - 1) / (m - 1);
    SOI_ASSIGN_OR_RETURN(const std::vector<std::uint8_t> bytes, reader->ReadFrame(k));
    if (Status s = decoder.Decode(bytes, &frame, jo); !s.ok())
      return s.WithContext(dir.string() + ": frame index " + std::to_string(k));
    if (!finder) finder.emplace(frame.width(), frame.height());
    if (Status s = finder->Add(frame.view()); !s.ok())
      return s.WithContext(dir.string() + ": frame index " + std::to_string(k));
    if (on_frame) on_frame(i + 1, m);
  }
  return finder->Fit(options);
}

Result<FieldLimit> LimitFieldToImageCircle(camera::CameraSpec* spec, const ImageCircle& circle,
                                           int image_width, int image_height, double margin_px) {
  {  // the parameters a spec leaves at their defaults, written out
    SOI_ASSIGN_OR_RETURN(std::unique_ptr<camera::CameraModel> m, camera::CreateCameraModel(*spec));
    *spec = m->Spec();
  }
  const auto it = spec->parameters.find("max_field_angle_deg");
  if (it == spec->parameters.end())
    return InvalidArgument(spec->model + ": no max_field_angle_deg to limit");
  if (!circle.found) return InvalidArgument("image circle not found: " + circle.why_not);
  if (spec->width != image_width || spec->height != image_height) {
    return InvalidArgument(fmt::format("{}: camera of {}x{}, image circle measured on {}x{}",
                                       spec->model, spec->width, spec->height, image_width,
                                       image_height));
  }
  const double limit_r = circle.radius_px - margin_px;
  if (!(limit_r > 1)) return InvalidArgument("image circle: radius within the margin");
  // Points on a ring just outside the allowed circle (1 px wide, a quarter degree apart).
  std::vector<Eigen::Vector2d> ring;
  for (double dr : {0.0, 0.5, 1.0}) {
    for (int a = 0; a < 1440; ++a) {
      const double phi = 2 * M_PI * a / 1440;
      ring.emplace_back(circle.cx + (limit_r + dr) * std::cos(phi),
                        circle.cy + (limit_r + dr) * std::sin(phi));
    }
  }
  auto crosses = [&](double deg, double* overshoot) -> Result<bool> {
    camera::CameraSpec s = *spec;
    s.parameters["max_field_angle_deg"] = deg;
    SOI_ASSIGN_OR_RETURN(std::unique_ptr<camera::CameraModel> m, camera::CreateCameraModel(s));
    bool any = false;
    camera::Ray ray;
    for (const Eigen::Vector2d& q : ring) {
      if (m->InImage(q) && m->Unproject(q, &ray)) {
        any = true;
        if (!overshoot) break;
      }
    }
    if (overshoot && any) {
      // How far past the allowed circle the field reaches: march outward along rays.
      double worst = 0;
      for (int a = 0; a < 360; ++a) {
        const double phi = 2 * M_PI * a / 360;
        for (double r = limit_r; r < limit_r + 200; r += 0.5) {
          const Eigen::Vector2d q(circle.cx + r * std::cos(phi), circle.cy + r * std::sin(phi));
          if (!m->InImage(q) || !m->Unproject(q, &ray)) break;
          worst = std::max(worst, r - limit_r);
        }
      }
      *overshoot = worst;
    }
    return any;
  };
  {  // star-shaped about the circle's centre needs the centre inside the field
    SOI_ASSIGN_OR_RETURN(std::unique_ptr<camera::CameraModel> m, camera::CreateCameraModel(*spec));
    if (!m->IsValid({circle.cx, circle.cy})) {
      return FailedPrecondition(fmt::format(
          "{}: the image circle's centre ({:.1f}, {:.1f}) is outside the camera's field: camera "
          "and circle do not belong together",
          spec->model, circle.cx, circle.cy));
    }
  }
  FieldLimit out;
  out.was_deg = it->second;
  out.max_field_angle_deg = it->second;
  SOI_ASSIGN_OR_RETURN(const bool crossed, crosses(it->second, &out.overshoot_px));
  if (!crossed) return out;
  double lo = 5.0, hi = it->second;
  SOI_ASSIGN_OR_RETURN(const bool lo_crosses, crosses(lo, nullptr));
  if (lo_crosses) {
    return FailedPrecondition(fmt::format(
        "{}: even a {:g} degree field reaches outside the image circle (centre {:.1f}, {:.1f}, "
        "radius {:.1f} px): camera and circle do not belong together",
        spec->model, lo, circle.cx, circle.cy, circle.radius_px));
  }
  while (hi - lo > 0.05) {
    const double mid = 0.5 * (lo + hi);
    SOI_ASSIGN_OR_RETURN(const bool c, crosses(mid, nullptr));
    (c ? hi : lo) = mid;
  }
  it->second = lo;
  out.max_field_angle_deg = lo;
  out.reduced = true;
  return out;
}

}  // namespace soi::calib
