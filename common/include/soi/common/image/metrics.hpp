// Image quality metrics: PSNR and SSIM (Wang, Bovik, Sheikh, Simoncelli, "Image quality
// assessment: from error visibility to structural similarity", IEEE TIP 13(4), 2004).
//
// Both compare two images of the same size and format (kGray8, kRgb8, kGray32F, kRgb32F) and take
// an optional mask (kGray8, same size, nonzero = valid pixel): omnidirectional frames have an
// invalid region outside the mirror circle that must not count.
//
// Thread-safety: plain functions on caller-owned data; safe to call concurrently.
#pragma once

#include <array>
#include <cstdint>

#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::image {

struct PsnrOptions {
  // Peak signal value; 0 means 255 for 8-bit images and 1.0 for float images.
  double peak = 0.0;
  // Empty: every pixel counts. Otherwise only pixels where the mask is nonzero.
  ConstImageView mask{};
};

struct PsnrResult {
  // 10 log10(peak^2 / MSE), with the MSE over every channel of every counted pixel. Identical
  // images (MSE = 0) give +infinity (std::numeric_limits<double>::infinity()), not a cap.
  double psnr = 0.0;
  double mse = 0.0;
  // Per channel (R, G, B; or [0] for gray); unused entries are 0.
  std::array<double, 3> channel_psnr{};
  std::array<double, 3> channel_mse{};
  int channels = 0;
  std::int64_t pixels = 0;  // pixels counted
};

// kInvalidArgument on a size or format mismatch (naming both), on a bad mask, or when the mask
// selects no pixel.
Result<PsnrResult> ComputePsnr(ConstImageView a, ConstImageView b, const PsnrOptions& options = {});

enum class SsimChannels {
  kLuma,        // RGB is reduced to Y = 0.299 R + 0.587 G + 0.114 B (unrounded) first
  kPerChannel,  // SSIM of each channel, mean over channels
};

struct SsimOptions {
  SsimChannels channels = SsimChannels::kLuma;
  // Dynamic range L; 0 means 255 for 8-bit images and 1.0 for float images.
  double peak = 0.0;
  // Empty: every window counts. Otherwise a window counts only when all of its pixels are valid
  // (the mask eroded by the window), so the invalid region never leaks into the mean.
  ConstImageView mask{};
  // The paper's constants; change them only to reproduce other work.
  int window = 11;  // odd, Gaussian window size
  double sigma = 1.5;
  double k1 = 0.01;
  double k2 = 0.03;

  Status Validate() const;
};

struct SsimResult {
  // Mean SSIM over every window lying fully inside the image (and the mask): the "valid"
  // region of the paper's reference implementation, (W - 10) x (H - 10) windows by default.
  // For kLuma this is the luma SSIM; for kPerChannel the mean of channel_ssim.
  double ssim = 0.0;
  std::array<double, 3> channel_ssim{};  // per channel for kPerChannel, [0] = luma for kLuma
  int channels = 0;                      // entries of channel_ssim in use
  std::int64_t windows = 0;              // windows averaged (per channel)
};

// kInvalidArgument on a size or format mismatch, an image smaller than the window, a bad mask,
// or a mask that leaves no window fully valid.
Result<SsimResult> ComputeSsim(ConstImageView a, ConstImageView b, const SsimOptions& options = {});

}  // namespace soi::image
