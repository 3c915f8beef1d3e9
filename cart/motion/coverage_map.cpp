#include "soi/cart/motion/coverage_map.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "soi/common/image/png.hpp"

namespace soi::cart::motion {
namespace {

// Base64 by hand: the console needs only this one encoder and no Debian library we link has it.
std::string Base64(const std::vector<std::uint8_t>& bytes) {
  static constexpr char kTable[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::uint32_t b0 = bytes[i], b1 = i + 1 < bytes.size() ? bytes[i + 1] : 0,
                        b2 = i + 2 < bytes.size() ? bytes[i + 2] : 0;
    const std::uint32_t v = (b0 << 16) | (b1 << 8) | b2;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kTable[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kTable[v & 63] : '=';
  }
  return out;
}

// Dark blue -> green -> yellow -> red: an ordered ramp readable without a legend.
cv::Vec3b Heat(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double stops[4][3] = {{20, 40, 120}, {40, 170, 80}, {240, 220, 40}, {220, 40, 30}};
  const double x = t * 3;
  const int k = std::min(2, static_cast<int>(x));
  const double f = x - k;
  cv::Vec3b c;
  for (int i = 0; i < 3; ++i)
    c[i] = static_cast<std::uint8_t>(stops[k][i] + f * (stops[k + 1][i] - stops[k][i]));
  return c;
}

}  // namespace

Status CoverageMapOptions::Validate() const {
  if (!(cell_size_m >= 0.001 && cell_size_m <= 10)) {
    return InvalidArgument(fmt::format(
        "coverage map options: cell_size_m = {} but must be in [0.001, 10] metres", cell_size_m));
  }
  return Status::Ok();
}

Result<CoverageMap> CoverageMap::Create(const Eigen::AlignedBox2d& bounds,
                                        const coverage::WalkableRegion& walkable,
                                        const CoverageMapOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate());
  if (bounds.isEmpty() || !bounds.min().allFinite() || !bounds.max().allFinite()) {
    return InvalidArgument("coverage map: the bounds are empty or not finite");
  }
  const double w = std::ceil(bounds.sizes().x() / options.cell_size_m);
  const double h = std::ceil(bounds.sizes().y() / options.cell_size_m);
  if (w * h > 16e6) {
    return InvalidArgument(
        fmt::format("coverage map: {} x {} cells of {} m is over the 16 million cell limit", w, h,
                    options.cell_size_m));
  }
  CoverageMap m;
  m.origin_ = bounds.min();
  m.cell_ = options.cell_size_m;
  m.width_ = std::max(1, static_cast<int>(w));
  m.height_ = std::max(1, static_cast<int>(h));
  m.counts_.assign(static_cast<std::size_t>(m.width_) * m.height_, 0);
  m.walkable_.assign(m.counts_.size(), 0);
  for (int iy = 0; iy < m.height_; ++iy) {
    for (int ix = 0; ix < m.width_; ++ix) {
      const Vec2d c = m.origin_ + m.cell_ * Vec2d(ix + 0.5, iy + 0.5);
      m.walkable_[m.Index(ix, iy)] = walkable.Contains(c) ? 1 : 0;
    }
  }
  return m;
}

bool CoverageMap::AddFrame(double x, double y) {
  ++frames_;
  const double fx = std::floor((x - origin_.x()) / cell_),
               fy = std::floor((y - origin_.y()) / cell_);
  if (!(fx >= 0 && fy >= 0 && fx < width_ && fy < height_)) {
    ++outside_;
    return false;
  }
  std::uint32_t& c = counts_[Index(static_cast<int>(fx), static_cast<int>(fy))];
  if (c < UINT32_MAX) ++c;
  return true;
}

void CoverageMap::Clear() {
  std::fill(counts_.begin(), counts_.end(), 0);
  frames_ = outside_ = 0;
}

CoverageStats CoverageMap::Stats() const {
  CoverageStats s;
  s.frames = frames_;
  s.frames_outside = outside_;
  double sum = 0;
  std::uint32_t lo = UINT32_MAX, hi = 0;
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    if (!walkable_[i]) continue;
    ++s.walkable_cells;
    if (counts_[i] > 0) ++s.covered_cells;
    sum += counts_[i];
    lo = std::min(lo, counts_[i]);
    hi = std::max(hi, counts_[i]);
  }
  const double cell_area = cell_ * cell_;
  if (s.walkable_cells > 0) {
    s.covered_fraction = static_cast<double>(s.covered_cells) / s.walkable_cells;
    s.mean_density = sum / (s.walkable_cells * cell_area);
    s.min_density = lo / cell_area;
    s.max_density = hi / cell_area;
  }
  return s;
}

Result<image::Image> CoverageMap::Render(const CoverageOverlay& overlay, int ppc) const {
  if (ppc < 1 || ppc > 64) {
    return InvalidArgument(
        fmt::format("coverage map: pixels_per_cell = {} must be in [1, 64]", ppc));
  }
  if (static_cast<double>(width_) * ppc * height_ * ppc > 1e8) {
    return InvalidArgument(
        "coverage map: the image would be over 100 million pixels; use fewer pixels per cell");
  }
  image::Image img(width_ * ppc, height_ * ppc, image::PixelFormat::kRgb8);
  cv::Mat mat = img.AsMat();
  std::uint32_t hi = 1;
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    if (walkable_[i]) hi = std::max(hi, counts_[i]);
  }
  for (int iy = 0; iy < height_; ++iy) {
    for (int ix = 0; ix < width_; ++ix) {
      const std::uint32_t c = counts_[Index(ix, iy)];
      cv::Vec3b col;
      if (!walkable_[Index(ix, iy)]) {
        col =
            c > 0 ? cv::Vec3b(90, 60, 90) : cv::Vec3b(30, 30, 30);  // frames off the region: purple
      } else if (c == 0) {
        col = cv::Vec3b(0, 0, 0);
      } else {
        col = Heat(std::sqrt(static_cast<double>(c) / hi));
      }
      const int py = (height_ - 1 - iy) * ppc;  // y up
      cv::rectangle(mat, cv::Rect(ix * ppc, py, ppc, ppc), cv::Scalar(col[0], col[1], col[2]),
                    cv::FILLED);
    }
  }
  auto px = [&](const Vec2d& p) {
    return cv::Point(
        static_cast<int>(std::lround((p.x() - origin_.x()) / cell_ * ppc)),
        static_cast<int>(std::lround(height_ * ppc - (p.y() - origin_.y()) / cell_ * ppc)));
  };
  for (const coverage::ZigzagRow& r : overlay.rows)
    cv::line(mat, px(r.start), px(r.end), cv::Scalar(80, 140, 255), 1);
  for (const Polygon2& ob : overlay.obstacles) {
    std::vector<cv::Point> pts;
    for (const Vec2d& p : ob) pts.push_back(px(p));
    cv::polylines(mat, pts, true, cv::Scalar(160, 160, 160), std::max(1, ppc / 2));
  }
  for (const scene::Segment& w : overlay.walls) {
    cv::line(mat, px(w.a), px(w.b), cv::Scalar(255, 255, 255), std::max(1, ppc / 2));
  }
  return img;
}

Status CoverageMap::WritePng(const std::filesystem::path& path, const CoverageOverlay& overlay,
                             int ppc) const {
  SOI_ASSIGN_OR_RETURN(image::Image img, Render(overlay, ppc));
  return image::WritePng(path, img);
}

CompactCoverage CoverageMap::Compact() const {
  CompactCoverage c;
  c.width = width_;
  c.height = height_;
  c.cell_size_m = cell_;
  c.origin_x = origin_.x();
  c.origin_y = origin_.y();
  c.cells.resize(counts_.size());
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    if (walkable_[i]) c.max_count = std::max(c.max_count, counts_[i]);
    c.cells[i] =
        walkable_[i] ? static_cast<std::uint8_t>(std::min<std::uint32_t>(counts_[i], 254)) : 255;
  }
  return c;
}

std::string CompactCoverage::ToJson() const {
  const nlohmann::json j = {{"format_version", 1},      {"kind", "soi.coverage"},
                            {"width", width},           {"height", height},
                            {"cell_size", cell_size_m}, {"origin", {origin_x, origin_y}},
                            {"max_count", max_count},   {"cells", Base64(cells)}};
  return j.dump();
}

}  // namespace soi::cart::motion
