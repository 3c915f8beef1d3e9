// Deterministic test images for the image component's tests and benchmark: textured like a
// photograph of an indoor scene (smooth shading, sharp edges of rectangles and discs, fine
// periodic detail and sensor noise), so JPEG sees realistic work instead of flat areas.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "soi/common/image/image.hpp"

namespace soi::image::testing {

inline Image TexturedImage(int width, int height, PixelFormat format, std::uint32_t seed) {
  Image image(width, height, format);
  const int channels = Channels(format);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 2.0);

  struct Shape {
    double cx, cy, rx, ry;
    double color[3];
    bool disc;
  };
  // Object density like a room seen at this resolution: a few objects per 64x64 block.
  const int count = std::clamp(width * height / 1500, 3, 24);
  std::vector<Shape> shapes(static_cast<std::size_t>(count));
  for (Shape& s : shapes) {
    s.cx = uni(rng) * width;
    s.cy = uni(rng) * height;
    s.rx = std::max(6.0, (0.03 + 0.15 * uni(rng)) * width);
    s.ry = std::max(6.0, (0.03 + 0.15 * uni(rng)) * height);
    // Indoor colours are mostly muted: a brightness plus a moderate tint.
    const double level = 40.0 + 170.0 * uni(rng);
    for (double& c : s.color) c = level + 50.0 * (uni(rng) - 0.5);
    s.disc = uni(rng) < 0.5;
  }
  const double fx = 0.05 + 0.2 * uni(rng);
  const double fy = 0.05 + 0.2 * uni(rng);
  for (int y = 0; y < height; ++y) {
    std::uint8_t* row = image.row(y);
    float* frow = image.row_as<float>(y);
    for (int x = 0; x < width; ++x) {
      const double u = static_cast<double>(x) / width;
      const double v = static_cast<double>(y) / height;
      double rgb[3] = {60.0 + 120.0 * u, 80.0 + 100.0 * v, 140.0 - 60.0 * u * v};
      for (const Shape& s : shapes) {
        const double dx = (x - s.cx) / s.rx;
        const double dy = (y - s.cy) / s.ry;
        const bool inside = s.disc ? dx * dx + dy * dy < 1.0 : std::abs(dx) < 1 && std::abs(dy) < 1;
        if (inside) {
          // Shaded, not flat: light falls off across each object.
          for (int c = 0; c < 3; ++c) rgb[c] = s.color[c] * (0.85 + 0.15 * dx);
        }
      }
      // Fine texture (fabric, wood grain) and sensor noise.
      const double grain = 8.0 * std::sin(fx * x + 3.0 * std::sin(fy * y)) *
                           (0.5 + 0.5 * std::cos(0.11 * x - 0.07 * y));
      for (int c = 0; c < 3; ++c) rgb[c] += grain + noise(rng);
      if (channels == 1) {
        const double g = std::clamp(0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2], 0.0, 255.0);
        if (format == PixelFormat::kGray8) {
          row[x] = static_cast<std::uint8_t>(std::lround(g));
        } else {
          frow[x] = static_cast<float>(g / 255.0);
        }
      } else {
        for (int c = 0; c < 3; ++c) {
          const double val = std::clamp(rgb[c], 0.0, 255.0);
          if (format == PixelFormat::kRgb8) {
            row[3 * x + c] = static_cast<std::uint8_t>(std::lround(val));
          } else {
            frow[3 * x + c] = static_cast<float>(val / 255.0);
          }
        }
      }
    }
  }
  return image;
}

}  // namespace soi::image::testing
