#include "soi/common/image/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <type_traits>
#include <vector>

namespace soi::image {

namespace {

bool IsFloat(PixelFormat f) {
  return f == PixelFormat::kGray32F || f == PixelFormat::kRgb32F;
}

std::string Describe(ConstImageView v) {
  return std::to_string(v.width) + "x" + std::to_string(v.height) + " " + PixelFormatName(v.format);
}

Status CheckPair(const char* what, ConstImageView a, ConstImageView b, ConstImageView mask) {
  SOI_RETURN_IF_ERROR(a.Validate((std::string(what) + " image a").c_str()));
  SOI_RETURN_IF_ERROR(b.Validate((std::string(what) + " image b").c_str()));
  if (a.width != b.width || a.height != b.height || a.format != b.format) {
    return InvalidArgument(std::string(what) + ": image a is " + Describe(a) + " but image b is " +
                           Describe(b) + " (expected the same size and format)");
  }
  if (!mask.empty()) {
    SOI_RETURN_IF_ERROR(mask.Validate((std::string(what) + " mask").c_str()));
    if (mask.format != PixelFormat::kGray8 || mask.width != a.width || mask.height != a.height) {
      return InvalidArgument(std::string(what) + ": mask is " + Describe(mask) + " (expected " +
                             std::to_string(a.width) + "x" + std::to_string(a.height) + " gray8)");
    }
  }
  return Status::Ok();
}

double PsnrOf(double peak, double mse) {
  if (mse <= 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(peak * peak / mse);
}

// Sums of squared differences per channel over the counted pixels.
template <typename T>
void SumSquaredDiff(ConstImageView a, ConstImageView b, ConstImageView mask, int channels,
                    std::array<double, 3>* sums, std::int64_t* pixels) {
  for (int y = 0; y < a.height; ++y) {
    const T* pa = a.row_as<T>(y);
    const T* pb = b.row_as<T>(y);
    const std::uint8_t* pm = mask.empty() ? nullptr : mask.row(y);
    // Exact integer sums for 8-bit samples (a row of 2^16 RGB pixels stays far below 2^63).
    using Acc = std::conditional_t<std::is_integral_v<T>, std::int64_t, double>;
    std::array<Acc, 3> row_sum{};
    std::int64_t row_pixels = 0;
    for (int x = 0; x < a.width; ++x) {
      if (pm != nullptr && pm[x] == 0) continue;
      ++row_pixels;
      for (int c = 0; c < channels; ++c) {
        const Acc d =
            static_cast<Acc>(pa[x * channels + c]) - static_cast<Acc>(pb[x * channels + c]);
        row_sum[c] += d * d;
      }
    }
    for (int c = 0; c < channels; ++c) (*sums)[c] += static_cast<double>(row_sum[c]);
    *pixels += row_pixels;
  }
}

// Writes one row of the plane SSIM works on (luma or one channel), as float shifted by -offset.
template <typename T>
void PlaneRow(const T* src, int width, int channels, SsimChannels mode, int channel, float offset,
              float* dst) {
  if (channels == 1) {
    for (int x = 0; x < width; ++x) dst[x] = static_cast<float>(src[x]) - offset;
  } else if (mode == SsimChannels::kLuma) {
    // Rec. 601 luma without the rounding rgb2gray applies.
    for (int x = 0; x < width; ++x) {
      const T* p = src + 3 * x;
      dst[x] = 0.299F * static_cast<float>(p[0]) + 0.587F * static_cast<float>(p[1]) +
               0.114F * static_cast<float>(p[2]) - offset;
    }
  } else {
    for (int x = 0; x < width; ++x) dst[x] = static_cast<float>(src[3 * x + channel]) - offset;
  }
}

void PlaneRowOf(ConstImageView v, int y, SsimChannels mode, int channel, float offset, float* dst) {
  if (IsFloat(v.format)) {
    PlaneRow(v.row_as<float>(y), v.width, Channels(v.format), mode, channel, offset, dst);
  } else {
    PlaneRow(v.row(y), v.width, Channels(v.format), mode, channel, offset, dst);
  }
}

// Mean SSIM of one plane of a and b over the centres where `valid` (CV_8U, or empty) is set.
// Works in horizontal strips so the seven float buffers stay small and in cache instead of
// seven full-frame planes allocated (and page-faulted in) per call.
double MeanSsim(ConstImageView a, ConstImageView b, SsimChannels mode, int channel,
                const cv::Mat& valid, const SsimOptions& o, double peak, double offset,
                std::int64_t* windows) {
  const int r = o.window / 2;
  const int width = a.width;
  const int strip = 64;  // window centres per strip
  const int rows_in = strip + 2 * r;
  cv::Mat x(rows_in, width, CV_32F), y(rows_in, width, CV_32F);
  cv::Mat xx(rows_in, width, CV_32F), yy(rows_in, width, CV_32F), xy(rows_in, width, CV_32F);
  cv::Mat mu_x, mu_y, s_xx, s_yy, s_xy;
  const cv::Size k(o.window, o.window);
  const double c1 = (o.k1 * peak) * (o.k1 * peak);
  const double c2 = (o.k2 * peak) * (o.k2 * peak);
  const float off = static_cast<float>(offset);
  double sum = 0.0;
  std::int64_t count = 0;
  for (int c0 = r; c0 < a.height - r; c0 += strip) {
    const int c1_row = std::min(c0 + strip, a.height - r);  // one past the last centre
    const int in0 = c0 - r;
    const int n_in = c1_row - c0 + 2 * r;
    const cv::Range rows(0, n_in);
    for (int i = 0; i < n_in; ++i) {
      PlaneRowOf(a, in0 + i, mode, channel, off, x.ptr<float>(i));
      PlaneRowOf(b, in0 + i, mode, channel, off, y.ptr<float>(i));
    }
    const cv::Mat xs = x.rowRange(rows), ys = y.rowRange(rows);
    cv::Mat xxs = xx.rowRange(rows), yys = yy.rowRange(rows), xys = xy.rowRange(rows);
    cv::multiply(xs, xs, xxs);
    cv::multiply(ys, ys, yys);
    cv::multiply(xs, ys, xys);
    // OpenCV's separable Gaussian with these arguments is the paper's normalised 2-D window.
    // Only centres whose window lies inside the strip are read, so the border rule never
    // matters.
    cv::GaussianBlur(xs, mu_x, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
    cv::GaussianBlur(ys, mu_y, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
    cv::GaussianBlur(xxs, s_xx, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
    cv::GaussianBlur(yys, s_yy, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
    cv::GaussianBlur(xys, s_xy, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
    for (int row = c0; row < c1_row; ++row) {
      const int i = row - in0;
      const float* mx = mu_x.ptr<float>(i);
      const float* my = mu_y.ptr<float>(i);
      const float* sxx = s_xx.ptr<float>(i);
      const float* syy = s_yy.ptr<float>(i);
      const float* sxy = s_xy.ptr<float>(i);
      const std::uint8_t* m = valid.empty() ? nullptr : valid.ptr<std::uint8_t>(row);
      double row_sum = 0.0;
      for (int col = r; col < width - r; ++col) {
        if (m != nullptr && m[col] == 0) continue;
        // Variances from the shifted samples; the means are shifted back for the luminance
        // term.
        const double ux = mx[col];
        const double uy = my[col];
        const double vx = sxx[col] - ux * ux;
        const double vy = syy[col] - uy * uy;
        const double cxy = sxy[col] - ux * uy;
        const double tx = ux + offset;
        const double ty = uy + offset;
        row_sum +=
            ((2.0 * tx * ty + c1) * (2.0 * cxy + c2)) / ((tx * tx + ty * ty + c1) * (vx + vy + c2));
        ++count;
      }
      sum += row_sum;
    }
  }
  *windows = count;
  return count > 0 ? sum / static_cast<double>(count) : 0.0;
}

}  // namespace

Result<PsnrResult> ComputePsnr(ConstImageView a, ConstImageView b, const PsnrOptions& options) {
  SOI_RETURN_IF_ERROR(CheckPair("PSNR", a, b, options.mask));
  const double peak = options.peak > 0.0 ? options.peak : (IsFloat(a.format) ? 1.0 : 255.0);
  PsnrResult result;
  result.channels = Channels(a.format);
  std::array<double, 3> sums{};
  if (IsFloat(a.format)) {
    SumSquaredDiff<float>(a, b, options.mask, result.channels, &sums, &result.pixels);
  } else {
    SumSquaredDiff<std::uint8_t>(a, b, options.mask, result.channels, &sums, &result.pixels);
  }
  if (result.pixels == 0) return InvalidArgument("PSNR: the mask selects no pixel");
  double total = 0.0;
  for (int c = 0; c < result.channels; ++c) {
    result.channel_mse[c] = sums[c] / static_cast<double>(result.pixels);
    result.channel_psnr[c] = PsnrOf(peak, result.channel_mse[c]);
    total += sums[c];
  }
  result.mse = total / (static_cast<double>(result.pixels) * result.channels);
  result.psnr = PsnrOf(peak, result.mse);
  return result;
}

Status SsimOptions::Validate() const {
  if (window < 3 || window % 2 == 0) {
    return InvalidArgument("SsimOptions.window is " + std::to_string(window) +
                           " (expected an odd size >= 3)");
  }
  if (!(sigma > 0.0)) return InvalidArgument("SsimOptions.sigma must be > 0");
  if (!(k1 > 0.0) || !(k2 > 0.0)) return InvalidArgument("SsimOptions.k1 and k2 must be > 0");
  if (peak < 0.0) return InvalidArgument("SsimOptions.peak must be >= 0 (0: by pixel format)");
  return Status::Ok();
}

Result<SsimResult> ComputeSsim(ConstImageView a, ConstImageView b, const SsimOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate());
  SOI_RETURN_IF_ERROR(CheckPair("SSIM", a, b, options.mask));
  if (a.width < options.window || a.height < options.window) {
    return InvalidArgument("SSIM: images are " + Describe(a) + ", smaller than the " +
                           std::to_string(options.window) + "x" + std::to_string(options.window) +
                           " window");
  }
  const double peak = options.peak > 0.0 ? options.peak : (IsFloat(a.format) ? 1.0 : 255.0);
  // Shifting by half the range keeps the squared samples small, so float32 variances
  // (E[x^2] - E[x]^2) lose little to cancellation.
  const double offset = peak / 2.0;
  cv::Mat valid;
  if (!options.mask.empty()) {
    cv::Mat binary;
    cv::compare(options.mask.AsMat(), 0, binary, cv::CMP_NE);
    cv::erode(binary, valid,
              cv::getStructuringElement(cv::MORPH_RECT, {options.window, options.window}));
  }
  SsimResult result;
  const bool per_channel = options.channels == SsimChannels::kPerChannel && Channels(a.format) == 3;
  result.channels = per_channel ? 3 : 1;
  double total = 0.0;
  const SsimChannels mode = per_channel ? SsimChannels::kPerChannel : SsimChannels::kLuma;
  for (int c = 0; c < result.channels; ++c) {
    result.channel_ssim[c] = MeanSsim(a, b, mode, c, valid, options, peak, offset, &result.windows);
    total += result.channel_ssim[c];
  }
  if (result.windows == 0) {
    return InvalidArgument("SSIM: the mask leaves no " + std::to_string(options.window) + "x" +
                           std::to_string(options.window) + " window fully valid");
  }
  result.ssim = total / result.channels;
  return result;
}

}  // namespace soi::image
