#include "soi/cart/drive/conversions.hpp"

#include <algorithm>
#include <cmath>

namespace soi::cart::drive {

std::int16_t CommandRpm(double rad_s, double max_wheel_rad_s, int limit_rpm, bool mirrored) {
  if (!std::isfinite(rad_s)) return 0;
  const double max = std::isfinite(max_wheel_rad_s) ? std::abs(max_wheel_rad_s) : 0.0;
  const double limit = std::clamp(limit_rpm, 0, 32767);
  double rpm = RadPerSecToRpm(std::clamp(rad_s, -max, max));
  rpm = std::clamp(std::round(rpm), -limit, limit);
  const auto v = static_cast<std::int16_t>(rpm);
  return mirrored ? static_cast<std::int16_t>(-v) : v;  // |v| <= 32767, so -v fits
}

double DeciRpmToRadPerSec(std::int16_t deci_rpm, bool mirrored) {
  const double rad_s = RpmToRadPerSec(static_cast<double>(deci_rpm) * 0.1);
  return mirrored ? -rad_s : rad_s;
}

double CountsToRadians(std::int64_t counts, int counts_per_revolution, bool mirrored) {
  if (counts_per_revolution <= 0) return 0.0;
  // Whole revolutions and the remainder separately, so huge counts keep their fine part.
  const std::int64_t revs = counts / counts_per_revolution;
  const std::int64_t rest = counts % counts_per_revolution;
  const double rad =
      2.0 * kPi * (static_cast<double>(revs) + static_cast<double>(rest) / counts_per_revolution);
  return mirrored ? -rad : rad;
}

void EncoderUnwrapper::Reset(std::int32_t raw) {
  started_ = true;
  last_ = raw;
  accumulated_ = 0;
}

std::int64_t EncoderUnwrapper::Update(std::int32_t raw) {
  if (!started_) {
    Reset(raw);
    return 0;
  }
  // Modular difference: the shortest way from last_ to raw on the int32 circle.
  const auto delta = static_cast<std::int32_t>(static_cast<std::uint32_t>(raw) -
                                               static_cast<std::uint32_t>(last_));
  last_ = raw;
  accumulated_ += delta;
  return accumulated_;
}

}  // namespace soi::cart::drive
