// Conversions between HAL wheel quantities and the drive's registers at their extremes:
// saturation at the rpm limits and the int16 range, non-finite commands, huge encoder counts,
// and int32 encoder wrap in both directions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "soi/cart/drive/conversions.hpp"

namespace soi::cart::drive {
namespace {

constexpr double kHuge = std::numeric_limits<double>::max();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(CommandRpm, EveryRpmSurvivesTheRoundTrip) {
  for (int rpm = -3000; rpm <= 3000; ++rpm) {
    const double rad_s = RpmToRadPerSec(rpm);
    ASSERT_EQ(CommandRpm(rad_s, kHuge, 3000, false), rpm);
    ASSERT_EQ(CommandRpm(rad_s, kHuge, 3000, true), -rpm);
  }
}

TEST(CommandRpm, SaturatesAtTheDriveLimitAndTheInt16Range) {
  for (double v : {1e6, 1e300, kHuge}) {
    EXPECT_EQ(CommandRpm(v, kHuge, 3000, false), 3000) << v;
    EXPECT_EQ(CommandRpm(-v, kHuge, 3000, false), -3000) << v;
    EXPECT_EQ(CommandRpm(v, kHuge, 3000, true), -3000) << v;
    EXPECT_EQ(CommandRpm(v, kHuge, 40000, false), 32767) << v;  // never past int16
    EXPECT_EQ(CommandRpm(-v, kHuge, 40000, false), -32767) << v;
    EXPECT_EQ(CommandRpm(-v, kHuge, 40000, true), 32767) << v;
  }
  // The config's max wheel speed clamps first: 10 rad/s = 95.49 rpm.
  EXPECT_EQ(CommandRpm(100.0, 10.0, 3000, false), 95);
  EXPECT_EQ(CommandRpm(-100.0, 10.0, 3000, true), 95);
  EXPECT_EQ(CommandRpm(100.0, -10.0, 3000, false), 95);  // a negative limit reads as its size
  EXPECT_EQ(CommandRpm(1.0, kNaN, 3000, false), 0);      // no limit known: stop
}

TEST(CommandRpm, NonFiniteCommandsStop) {
  for (double v : {kNaN, kInf, -kInf}) {
    EXPECT_EQ(CommandRpm(v, kHuge, 3000, false), 0) << v;
    EXPECT_EQ(CommandRpm(v, kHuge, 3000, true), 0) << v;
  }
}

TEST(CommandRpm, RoundsToNearest) {
  EXPECT_EQ(CommandRpm(RpmToRadPerSec(10.49), kHuge, 3000, false), 10);
  EXPECT_EQ(CommandRpm(RpmToRadPerSec(10.51), kHuge, 3000, false), 11);
  EXPECT_EQ(CommandRpm(RpmToRadPerSec(-10.51), kHuge, 3000, false), -11);
  EXPECT_EQ(CommandRpm(1e-300, kHuge, 3000, true), 0);
}

TEST(DeciRpm, Int16ExtremesConvertExactly) {
  EXPECT_DOUBLE_EQ(DeciRpmToRadPerSec(32767, false), RpmToRadPerSec(3276.7));
  EXPECT_DOUBLE_EQ(DeciRpmToRadPerSec(-32768, false), RpmToRadPerSec(-3276.8));
  EXPECT_DOUBLE_EQ(DeciRpmToRadPerSec(-32768, true), RpmToRadPerSec(3276.8));
  EXPECT_EQ(DeciRpmToRadPerSec(0, true), 0.0);
  // 600 (60.0 rpm) is one revolution a second.
  EXPECT_NEAR(DeciRpmToRadPerSec(600, false), 2 * kPi, 1e-12);
}

TEST(CountsToRadians, HugeCountsKeepRelativeAccuracy) {
  for (int cpr : {1, 4096, 1 << 30}) {
    for (std::int64_t counts :
         {std::int64_t{1} << 40, std::int64_t{1} << 62, std::numeric_limits<std::int64_t>::max(),
          std::numeric_limits<std::int64_t>::min()}) {
      const double expected = 2 * kPi * (static_cast<long double>(counts) / cpr);
      const double got = CountsToRadians(counts, cpr, false);
      EXPECT_NEAR(got / expected, 1.0, 1e-15) << counts << " / " << cpr;
      EXPECT_EQ(CountsToRadians(counts, cpr, true), -got);
    }
  }
  // The fraction of a revolution survives next to a large whole count.
  const std::int64_t big = std::int64_t{4096} * 1'000'000;  // a million revolutions
  EXPECT_NEAR(CountsToRadians(big + 1024, 4096, false) - CountsToRadians(big, 4096, false), kPi / 2,
              1e-7);
  EXPECT_EQ(CountsToRadians(12345, 0, false), 0.0);  // no resolution known: no motion
}

TEST(Int32FromWords, HighWordFirst) {
  EXPECT_EQ(Int32FromWords(0x0000, 0x0001), 1);
  EXPECT_EQ(Int32FromWords(0xFFFF, 0xFFFF), -1);
  EXPECT_EQ(Int32FromWords(0x7FFF, 0xFFFF), std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(Int32FromWords(0x8000, 0x0000), std::numeric_limits<std::int32_t>::min());
  EXPECT_EQ(Int32FromWords(0x0001, 0x0000), 65536);
}

TEST(EncoderUnwrapper, FirstSampleIsTheOrigin) {
  EncoderUnwrapper u;
  EXPECT_FALSE(u.started());
  EXPECT_EQ(u.Update(123456), 0);
  EXPECT_EQ(u.Update(123460), 4);
  u.Reset(-5);
  EXPECT_EQ(u.Update(-10), -5);
}

TEST(EncoderUnwrapper, ForwardAndBackwardAcrossTheWrap) {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  EncoderUnwrapper fwd;
  fwd.Reset(kMax - 10);
  std::uint32_t raw = static_cast<std::uint32_t>(kMax - 10);
  for (int i = 1; i <= 1000; ++i) {
    raw += 7'000'000;  // crosses +2^31 and wraps to negative raw values
    ASSERT_EQ(fwd.Update(static_cast<std::int32_t>(raw)), std::int64_t{i} * 7'000'000);
  }
  EncoderUnwrapper back;
  back.Reset(std::numeric_limits<std::int32_t>::min() + 3);
  raw = static_cast<std::uint32_t>(std::numeric_limits<std::int32_t>::min() + 3);
  for (int i = 1; i <= 1000; ++i) {
    raw -= 9'000'000;
    ASSERT_EQ(back.Update(static_cast<std::int32_t>(raw)), -std::int64_t{i} * 9'000'000);
  }
  EXPECT_LT(back.accumulated(), -(std::int64_t{1} << 32) * 2);  // several wraps
}

TEST(EncoderUnwrapper, LargestStepsEitherWay) {
  EncoderUnwrapper u;
  u.Reset(0);
  EXPECT_EQ(u.Update(std::numeric_limits<std::int32_t>::max()), (std::int64_t{1} << 31) - 1);
  u.Reset(0);
  EXPECT_EQ(u.Update(-std::numeric_limits<std::int32_t>::max()), -((std::int64_t{1} << 31) - 1));
}

TEST(EncoderUnwrapper, RandomWalkMatchesTheWideSum) {
  std::mt19937_64 rng(20240611);
  std::uniform_int_distribution<std::int64_t> step(-(std::int64_t{1} << 31) + 1,
                                                   (std::int64_t{1} << 31) - 1);
  EncoderUnwrapper u;
  std::int64_t truth = 987654321;  // the drive's counter, wide
  u.Reset(static_cast<std::int32_t>(static_cast<std::uint32_t>(truth)));
  const std::int64_t origin = truth;
  for (int i = 0; i < 100000; ++i) {
    truth += step(rng);
    const auto raw = static_cast<std::int32_t>(static_cast<std::uint32_t>(truth));
    ASSERT_EQ(u.Update(raw), truth - origin) << "step " << i;
  }
}

}  // namespace
}  // namespace soi::cart::drive
