// Time offsets from audio (spacetime-tetrahedra Section 4.3) on synthetic tracks: a clap (a sum
// of damped sinusoids evaluated at continuous time, so a sub-sample delay is exact) heard by
// every camera at its own clock's time, with room noise and a 50 Hz hum. The offsets come back
// to a small fraction of a sample; the sound's travel time is taken out when the clap's place
// is known, bounded when it is not; the stated uncertainty matches the error; a track without a
// clap, or too short for one, is refused by the camera's name.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "soi/host/spacetime/sync.hpp"
#include "spacetime_synthetic.hpp"

namespace soi::spacetime {
namespace {

constexpr int kRate = 48000;
constexpr double kSound = 343;
constexpr double kClapGlobal = 0.5;  // on the reference camera's clock

// A hand clap: damped partials between 500 Hz and 7 kHz with a 0.4 ms attack.
struct Clap {
  struct Partial {
    double amplitude, frequency, decay, phase;
  };
  std::vector<Partial> partials;
  explicit Clap(std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> f(500, 7000), d(0.004, 0.03), p(0, 2 * M_PI),
        a(0.3, 1.0);
    for (int k = 0; k < 40; ++k) partials.push_back({a(rng), f(rng), d(rng), p(rng)});
  }
  double operator()(double tau) const {
    if (tau < 0 || tau > 0.25) return 0;
    double s = 0;
    for (const Partial& q : partials)
      s +=
          q.amplitude * std::exp(-tau / q.decay) * std::sin(2 * M_PI * q.frequency * tau + q.phase);
    return 0.05 * s * (1 - std::exp(-tau / 0.0004));
  }
};

// A camera's microphone: the clap at `clap_local_s` of its own clock (none when < 0), noise of
// rms `noise` and a mains hum.
media::AudioTrack Track(const Clap& clap, double clap_local_s, double seconds, double noise,
                        std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  const double hum_phase = 0.7 * seed;
  media::AudioTrack t;
  t.rate = kRate;
  t.samples.resize(static_cast<std::size_t>(std::lround(seconds * kRate)));
  for (std::size_t k = 0; k < t.samples.size(); ++k) {
    const double time = static_cast<double>(k) / kRate;
    const double c = clap_local_s >= 0 ? clap(time - clap_local_s) : 0.0;
    t.samples[k] = static_cast<float>(c + noise * n01(rng) +
                                      0.5 * std::sin(2 * M_PI * 50 * time + hum_phase) * 0.02);
  }
  return t;
}

// The tracks of a rig whose cameras' clocks are `offsets` ahead of the reference's (Eq. 4.1:
// t_global = t_camera + offset), the clap made at `source` (travel time) or heard at once.
std::vector<media::AudioTrack> Tracks(const Rig& rig, const std::vector<double>& offsets,
                                      const geom::Vec3d* source, double noise,
                                      std::uint32_t seed = 1) {
  const Clap clap(seed * 31 + 5);
  std::vector<media::AudioTrack> out;
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    const double travel = source ? (rig.cameras[i].position - *source).norm() / kSound : 0.0;
    out.push_back(Track(clap, kClapGlobal + travel - offsets[i], 1.2, noise,
                        seed * 1000 + static_cast<std::uint32_t>(i)));
  }
  return out;
}

const std::vector<double> kOffsets = {0, 0.0123457, -0.0371234, 0.1009876, -0.0654321};

double MaxDistanceFromReference(const Rig& rig) {
  double d = 0;
  for (const RigCameraEntry& c : rig.cameras)
    d = std::max(d, (c.position - rig.cameras[0].position).norm());
  return d;
}

TEST(SpacetimeSync, RecoversSubSampleOffsets) {
  const Rig rig = testing::ArcRig(5);
  const std::vector<media::AudioTrack> tracks = Tracks(rig, kOffsets, nullptr, 0.005);
  Result<SyncResult> r = EstimateTimeOffsets(tracks, rig);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->offsets.size(), 5u);
  EXPECT_EQ(r->offsets[0].offset_s, 0.0);
  EXPECT_EQ(r->offsets[0].sigma_s, 0.0);
  for (std::size_t i = 0; i < 5; ++i) {
    const TimeOffset& o = r->offsets[i];
    EXPECT_EQ(o.camera, rig.cameras[i].name);
    EXPECT_NEAR(o.offset_s, kOffsets[i], 0.05e-3) << o.camera;
    // Sub-sample: within a tenth of a sample (the offsets are not whole samples).
    EXPECT_NEAR(o.offset_s, kOffsets[i], 0.1 / kRate) << o.camera;
    EXPECT_FALSE(o.ambiguous) << o.camera;
    EXPECT_GT(o.peak_ncc, 0.9) << o.camera;
    EXPECT_LT(o.second_peak_ratio, 0.8) << o.camera;
    EXPECT_EQ(o.travel_correction_s, 0.0) << o.camera;
    if (i > 0) {
      EXPECT_GT(o.sigma_s, 0.0) << o.camera;
    }
  }
  // The clap's stretch starts 20 ms before its loudest 5 ms.
  EXPECT_GT(r->clap_reference_s, kClapGlobal - 0.03);
  EXPECT_LT(r->clap_reference_s, kClapGlobal);
  // No sound_source: not corrected, and the bound is what the geometry allows.
  EXPECT_FALSE(r->travel_time_corrected);
  EXPECT_NEAR(r->travel_time_bound_s, MaxDistanceFromReference(rig) / kSound, 1e-12);
  EXPECT_NE(r->ToString().find("NOT corrected"), std::string::npos) << r->ToString();
  EXPECT_NE(r->ToString().find("cam_03"), std::string::npos);
}

TEST(SpacetimeSync, TakesOutTheTravelTimeWhenTheClapsPlaceIsKnown) {
  Rig rig = testing::ArcRig(4, 20, 6);
  // The clap made near cam_00: the others hear it up to several milliseconds later.
  const geom::Vec3d source = rig.cameras[0].position + geom::Vec3d(0.3, 0.8, 0.2);
  rig.sound_source = source;
  const std::vector<double> offsets(kOffsets.begin(), kOffsets.begin() + 4);
  Result<SyncResult> r = EstimateTimeOffsets(Tracks(rig, offsets, &source, 0.005), rig);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->travel_time_corrected);
  const double d0 = (rig.cameras[0].position - source).norm();
  double largest = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    const TimeOffset& o = r->offsets[i];
    const double travel = ((rig.cameras[i].position - source).norm() - d0) / kSound;
    largest = std::max(largest, std::abs(travel));
    EXPECT_NEAR(o.travel_correction_s, travel, 1e-12) << o.camera;
    EXPECT_NEAR(o.offset_s, offsets[i], 0.05e-3) << o.camera;
  }
  EXPECT_GT(largest, 3e-3);  // the correction matters here: many samples

  // The same audio without the clap's place: each offset is off by its travel-time difference,
  // within the stated bound.
  rig.sound_source.reset();
  Result<SyncResult> u = EstimateTimeOffsets(Tracks(rig, offsets, &source, 0.005), rig);
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_FALSE(u->travel_time_corrected);
  for (std::size_t i = 1; i < 4; ++i) {
    const TimeOffset& o = u->offsets[i];
    const double travel = ((rig.cameras[i].position - source).norm() - d0) / kSound;
    EXPECT_EQ(o.travel_correction_s, 0.0);
    EXPECT_NEAR(o.offset_s, offsets[i] - travel, 0.05e-3) << o.camera;
    EXPECT_LE(std::abs(o.offset_s - offsets[i]), u->travel_time_bound_s + 0.05e-3) << o.camera;
  }
}

// The stated sigma (the Cramer-Rao bound when no sound_source is given) against the actual
// error, over noise levels and noise draws: the normalised errors z = error / sigma.
struct ZStats {
  double rms = 0, max_abs = 0;
};
ZStats NormalisedErrors(const std::vector<double>& noise_levels, std::uint32_t seeds) {
  const Rig rig = testing::ArcRig(5);
  double sum_z2 = 0;
  int n = 0;
  ZStats z;
  for (const double noise : noise_levels) {
    for (std::uint32_t seed = 1; seed <= seeds; ++seed) {
      Result<SyncResult> r = EstimateTimeOffsets(Tracks(rig, kOffsets, nullptr, noise, seed), rig);
      EXPECT_TRUE(r.ok()) << r.status().ToString();
      if (!r.ok()) continue;
      for (std::size_t i = 1; i < 5; ++i) {
        const TimeOffset& o = r->offsets[i];
        EXPECT_GT(o.sigma_s, 0.0);
        EXPECT_LT(o.sigma_s, 1e-3) << "noise " << noise;  // a clean clap: well under a ms
        const double e = (o.offset_s - kOffsets[i]) / o.sigma_s;
        z.max_abs = std::max(z.max_abs, std::abs(e));
        sum_z2 += e * e;
        ++n;
      }
    }
  }
  z.rms = n > 0 ? std::sqrt(sum_z2 / n) : 0;
  return z;
}

// Room noise of 0.5 % to 1 % of full scale: the error is within a few stated sigmas. (The rms
// normalised error is near 1.8 here, not 1: see the next test.)
TEST(SpacetimeSync, StatedSigmaCoversTheError) {
  const ZStats z = NormalisedErrors({0.005, 0.01}, 4);
  EXPECT_LT(z.max_abs, 4.0);
  EXPECT_LT(z.rms, 2.5);
  EXPECT_GT(z.rms, 0.25);  // nor a sigma inflated out of meaning
}

// The parabola through the correlation's three top samples is biased, by up to 0.009 of a sample
// (0.19 us at 48 kHz) depending on the delay's fraction of a sample, whatever the noise: with a
// clean clap (noise 0.1 % of full scale) the Cramer-Rao bound alone is about 0.02 us, so the
// stated sigma carries that floor too and must still hold.
TEST(SpacetimeSync, StatedSigmaHoldsForACleanClap) {
  const ZStats z = NormalisedErrors({0.001, 0.002, 0.005, 0.01}, 4);
  EXPECT_LT(z.max_abs, 3.5);
  EXPECT_LT(z.rms, 1.5);
}

TEST(SpacetimeSync, NoClapIsNotFoundNamingTheReference) {
  const Rig rig = testing::ArcRig(3);
  const Clap clap(1);
  std::vector<media::AudioTrack> tracks;
  for (std::uint32_t i = 0; i < 3; ++i) tracks.push_back(Track(clap, -1, 1.0, 0.02, i + 1));
  Result<SyncResult> r = EstimateTimeOffsets(tracks, rig);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("cam_00"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("no clap"), std::string::npos) << r.status().message();
}

TEST(SpacetimeSync, ACameraThatMissedTheClapIsFlagged) {
  const Rig rig = testing::ArcRig(3);
  std::vector<media::AudioTrack> tracks = Tracks(rig, {0, 0.01, -0.02}, nullptr, 0.01);
  tracks[2] = Track(Clap(99), -1, 1.2, 0.01, 77);  // it started after the clap
  Result<SyncResult> r = EstimateTimeOffsets(tracks, rig);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->offsets[1].ambiguous);
  EXPECT_TRUE(r->offsets[2].ambiguous) << r->ToString();
  EXPECT_NE(r->ToString().find("AMBIGUOUS"), std::string::npos);
}

TEST(SpacetimeSync, RefusesShortOrMismatchedTracksByCamera) {
  const Rig rig = testing::ArcRig(3);
  std::vector<media::AudioTrack> tracks = Tracks(rig, {0, 0.01, -0.02}, nullptr, 0.01);
  {
    std::vector<media::AudioTrack> t = tracks;
    t[2].samples.resize(kRate / 10);  // 0.1 s
    Result<SyncResult> r = EstimateTimeOffsets(t, rig);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find("cam_02"), std::string::npos) << r.status().message();
  }
  {
    std::vector<media::AudioTrack> t = tracks;
    t[0].samples.resize(kRate / 20);  // the reference itself
    Result<SyncResult> r = EstimateTimeOffsets(t, rig);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("cam_00"), std::string::npos) << r.status().message();
  }
  {
    std::vector<media::AudioTrack> t = tracks;
    t[1].rate = 44100;
    Result<SyncResult> r = EstimateTimeOffsets(t, rig);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find("cam_01"), std::string::npos) << r.status().message();
  }
  {
    std::vector<media::AudioTrack> t(tracks.begin(), tracks.begin() + 2);
    Result<SyncResult> r = EstimateTimeOffsets(t, rig);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  }
}

}  // namespace
}  // namespace soi::spacetime
