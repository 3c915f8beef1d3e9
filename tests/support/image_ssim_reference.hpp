// A direct, slow SSIM written straight from Wang et al. 2004 (eq. 13-16 with the 11x11 Gaussian
// window, sigma 1.5, weights normalised to sum 1): for each window centre, the weighted means,
// variances (two-pass, about the mean) and covariance, in double. It shares no code with
// ComputeSsim, which blurs whole planes; the tests hold one against the other.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace soi::image::testing {

// x, y: w*h samples (row-major); valid: empty or w*h flags. Returns the mean SSIM over centres
// whose whole window is inside the image and, when `valid` is given, entirely valid.
inline double ReferenceSsim(const std::vector<double>& x, const std::vector<double>& y, int w,
                            int h, double peak, const std::vector<std::uint8_t>& valid = {},
                            long* windows = nullptr) {
  const int r = 5;
  const double sigma = 1.5;
  double weight[11][11];
  double total = 0.0;
  for (int i = -r; i <= r; ++i) {
    for (int j = -r; j <= r; ++j) {
      weight[i + r][j + r] = std::exp(-(i * i + j * j) / (2.0 * sigma * sigma));
      total += weight[i + r][j + r];
    }
  }
  for (auto& row : weight) {
    for (double& v : row) v /= total;
  }
  const double c1 = (0.01 * peak) * (0.01 * peak);
  const double c2 = (0.03 * peak) * (0.03 * peak);
  double sum = 0.0;
  long count = 0;
  for (int cy = r; cy < h - r; ++cy) {
    for (int cx = r; cx < w - r; ++cx) {
      bool ok = true;
      for (int i = -r; i <= r && ok && !valid.empty(); ++i) {
        for (int j = -r; j <= r; ++j) {
          if (valid[(cy + i) * w + cx + j] == 0) {
            ok = false;
            break;
          }
        }
      }
      if (!ok) continue;
      double mx = 0.0, my = 0.0;
      for (int i = -r; i <= r; ++i) {
        for (int j = -r; j <= r; ++j) {
          const double wt = weight[i + r][j + r];
          mx += wt * x[(cy + i) * w + cx + j];
          my += wt * y[(cy + i) * w + cx + j];
        }
      }
      double vx = 0.0, vy = 0.0, cxy = 0.0;
      for (int i = -r; i <= r; ++i) {
        for (int j = -r; j <= r; ++j) {
          const double wt = weight[i + r][j + r];
          const double dx = x[(cy + i) * w + cx + j] - mx;
          const double dy = y[(cy + i) * w + cx + j] - my;
          vx += wt * dx * dx;
          vy += wt * dy * dy;
          cxy += wt * dx * dy;
        }
      }
      sum += ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
      ++count;
    }
  }
  if (windows != nullptr) *windows = count;
  return count > 0 ? sum / count : 0.0;
}

}  // namespace soi::image::testing
