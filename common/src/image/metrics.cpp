#include "soi/common/image/metrics.hpp"

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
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
    std::array<double, 3> row_sum{};
    std::int64_t row_pixels = 0;
    for (int x = 0; x < a.width; ++x) {
      if (pm != nullptr && pm[x] == 0) continue;
      ++row_pixels;
      for (int c = 0; c < channels; ++c) {
        const double d = static_cast<double>(pa[x * channels + c]) - pb[x * channels + c];
        row_sum[c] += d * d;
      }
    }
    for (int c = 0; c < channels; ++c) (*sums)[c] += row_sum[c];
    *pixels += row_pixels;
  }
}

// One plane of float samples (luma or a single channel), shifted by -offset.
cv::Mat PlaneOf(ConstImageView v, SsimChannels mode, int channel, double offset) {
  const cv::Mat src = v.AsMat();
  cv::Mat f;
  const double scale = 1.0;
  if (Channels(v.format) == 1) {
    src.convertTo(f, CV_32F, scale, -offset);
    return f;
  }
  if (mode == SsimChannels::kLuma) {
    cv::Mat rgb;
    src.convertTo(rgb, CV_32FC3);
    // Rec. 601 luma without the rounding rgb2gray applies.
    cv::transform(rgb, f, cv::Matx13f(0.299F, 0.587F, 0.114F));
    f -= offset;
    return f;
  }
  cv::Mat ch;
  cv::extractChannel(src, ch, channel);
  ch.convertTo(f, CV_32F, scale, -offset);
  return f;
}

// Mean SSIM of two planes over the centres where `valid` (CV_8U, or empty) is set.
double MeanSsim(const cv::Mat& x, const cv::Mat& y, const cv::Mat& valid, const SsimOptions& o,
                double peak, double offset, std::int64_t* windows) {
  const cv::Size k(o.window, o.window);
  cv::Mat mu_x, mu_y, xx, yy, xy;
  // OpenCV's separable Gaussian with these arguments is the paper's normalised 2-D window.
  cv::GaussianBlur(x, mu_x, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
  cv::GaussianBlur(y, mu_y, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
  cv::GaussianBlur(x.mul(x), xx, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
  cv::GaussianBlur(y.mul(y), yy, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
  cv::GaussianBlur(x.mul(y), xy, k, o.sigma, o.sigma, cv::BORDER_REFLECT);
  const double c1 = (o.k1 * peak) * (o.k1 * peak);
  const double c2 = (o.k2 * peak) * (o.k2 * peak);
  const int r = o.window / 2;
  double sum = 0.0;
  std::int64_t count = 0;
  // Only centres whose window lies inside the image, so the border rule never matters.
  for (int row = r; row < x.rows - r; ++row) {
    const float* mx = mu_x.ptr<float>(row);
    const float* my = mu_y.ptr<float>(row);
    const float* sxx = xx.ptr<float>(row);
    const float* syy = yy.ptr<float>(row);
    const float* sxy = xy.ptr<float>(row);
    const std::uint8_t* m = valid.empty() ? nullptr : valid.ptr<std::uint8_t>(row);
    double row_sum = 0.0;
    for (int col = r; col < x.cols - r; ++col) {
      if (m != nullptr && m[col] == 0) continue;
      // Variances from the shifted samples; the means are shifted back for the luminance term.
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
  for (int c = 0; c < result.channels; ++c) {
    const cv::Mat x = PlaneOf(a, options.channels, c, offset);
    const cv::Mat y = PlaneOf(b, options.channels, c, offset);
    result.channel_ssim[c] = MeanSsim(x, y, valid, options, peak, offset, &result.windows);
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
