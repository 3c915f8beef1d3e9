// Unit conversions between the HAL's wheel quantities (rad/s, radians) and a hub-servo drive's
// register values (signed rpm, 0.1 rpm, int32 encoder counts), and the encoder unwrapping that
// turns a wrapping int32 counter into a wrap-free count. Pure functions, no I/O.
//
// Thread-safety: the functions are pure; an EncoderUnwrapper is a plain value (one thread).
#pragma once

#include <cstdint>

namespace soi::cart::drive {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kRadPerSecPerRpm = 2.0 * kPi / 60.0;

// rad/s -> rpm and back (exact scale, no rounding).
constexpr double RadPerSecToRpm(double rad_s) {
  return rad_s / kRadPerSecPerRpm;
}
constexpr double RpmToRadPerSec(double rpm) {
  return rpm * kRadPerSecPerRpm;
}

// A wheel speed command as the drive's signed-rpm register value: clamped to
// +-max_wheel_rad_s, rounded to the nearest rpm, saturated at +-limit_rpm (the drive's range,
// at most the int16 range). `mirrored` negates it (a motor mounted the other way round). A
// non-finite command gives 0: a NaN from upstream must stop the wheel, never pass through.
std::int16_t CommandRpm(double rad_s, double max_wheel_rad_s, int limit_rpm, bool mirrored);

// The drive's actual-speed register (0.1 rpm, signed) as wheel rad/s, forward positive.
double DeciRpmToRadPerSec(std::int16_t deci_rpm, bool mirrored);

// Encoder counts -> wheel radians, forward positive.
double CountsToRadians(std::int64_t counts, int counts_per_revolution, bool mirrored);

// Two 16-bit registers, high word first, as the int32 they hold.
constexpr std::int32_t Int32FromWords(std::uint16_t high, std::uint16_t low) {
  return static_cast<std::int32_t>((std::uint32_t{high} << 16) | low);
}

// Follows a wrapping int32 counter and reports the distance travelled since the first sample
// (the origin), wrap-free. Between two samples the counter must move less than 2^31 counts (at
// 3000 rpm and 4096 counts/rev that is 2.9 hours; the drive is read many times a second).
class EncoderUnwrapper {
 public:
  // Sets the origin: the next Update starts counting from `raw`.
  void Reset(std::int32_t raw);
  // Feeds one sample; returns the accumulated count since the origin. The first call after
  // construction sets the origin and returns 0.
  std::int64_t Update(std::int32_t raw);
  std::int64_t accumulated() const { return accumulated_; }
  bool started() const { return started_; }

 private:
  bool started_ = false;
  std::int32_t last_ = 0;
  std::int64_t accumulated_ = 0;
};

}  // namespace soi::cart::drive
