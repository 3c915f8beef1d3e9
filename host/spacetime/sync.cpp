#include "soi/host/spacetime/sync.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace soi::spacetime {
namespace {

// Second-order high-pass (RBJ biquad, Q = 1/sqrt 2), forward and backward so that it delays
// nothing: a phase shift would move the correlation peak.
std::vector<float> HighPass(const std::vector<float>& x, double cutoff, int rate) {
  const double w = 2 * M_PI * cutoff / rate, cw = std::cos(w), alpha = std::sin(w) / std::sqrt(2.0);
  const double a0 = 1 + alpha;
  const double b0 = (1 + cw) / 2 / a0, b1 = -(1 + cw) / a0, b2 = b0;
  const double a1 = -2 * cw / a0, a2 = (1 - alpha) / a0;
  std::vector<float> y(x.size());
  auto pass = [&](const std::vector<float>& in, std::vector<float>& out, bool backward) {
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    const std::size_t n = in.size();
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = backward ? n - 1 - k : k;
      const double v = in[i];
      const double o = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1, x1 = v, y2 = y1, y1 = o;
      out[i] = static_cast<float>(o);
    }
  };
  std::vector<float> tmp(x.size());
  pass(x, tmp, false);
  pass(tmp, y, true);
  return y;
}

// Energy of consecutive windows of `w` samples.
std::vector<double> WindowEnergy(const std::vector<float>& x, std::size_t w) {
  std::vector<double> e(x.size() / w, 0.0);
  for (std::size_t i = 0; i < e.size(); ++i)
    for (std::size_t k = 0; k < w; ++k) e[i] += static_cast<double>(x[i * w + k]) * x[i * w + k];
  return e;
}

// Noise variance per sample: the median window's energy (most of a track is room noise).
double NoiseVariance(const std::vector<double>& energy, std::size_t w) {
  std::vector<double> e = energy;
  std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
  return e[e.size() / 2] / static_cast<double>(w);
}

// The rms bandwidth (Hz) of a stretch of signal, its noise floor subtracted.
double RmsBandwidth(const std::vector<float>& seg, int rate, double noise_var) {
  const int n = cv::getOptimalDFTSize(static_cast<int>(seg.size()));
  cv::Mat in = cv::Mat::zeros(1, n, CV_32F);
  std::copy(seg.begin(), seg.end(), in.ptr<float>());
  cv::Mat spec;
  cv::dft(in, spec, cv::DFT_COMPLEX_OUTPUT);
  double num = 0, den = 0;
  const double floor = noise_var * static_cast<double>(seg.size());
  for (int k = 1; k < n / 2; ++k) {
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    const double p = std::max(0.0, static_cast<double>(c[0]) * c[0] + c[1] * c[1] - floor);
    const double f = static_cast<double>(k) * rate / n;
    num += f * f * p;
    den += p;
  }
  return den > 0 ? std::sqrt(num / den) : 0;
}

}  // namespace

std::string SyncResult::ToString() const {
  std::string s =
      fmt::format("time offsets from the clap (reference clap at {:.4f} s):\n", clap_reference_s);
  for (const TimeOffset& o : offsets) {
    s += fmt::format("  {:8s} {:+.6f} s  +- {:.3f} ms  (ncc {:.3f}, second peak {:.2f}{}{})\n",
                     o.camera, o.offset_s, 1e3 * o.sigma_s, o.peak_ncc, o.second_peak_ratio,
                     o.travel_correction_s != 0
                         ? fmt::format(", travel {:+.3f} ms", 1e3 * o.travel_correction_s)
                         : "",
                     o.ambiguous ? ", AMBIGUOUS" : "");
  }
  if (!travel_time_corrected) {
    s += fmt::format(
        "  travel time NOT corrected (rig.json has no sound_source): errors up to {:.2f} ms\n",
        1e3 * travel_time_bound_s);
  }
  return s;
}

Result<SyncResult> EstimateTimeOffsets(const std::vector<media::AudioTrack>& tracks, const Rig& rig,
                                       const SyncOptions& o) {
  if (tracks.empty() || tracks.size() != rig.cameras.size())
    return InvalidArgument(fmt::format("time offsets: {} audio tracks for {} cameras",
                                       tracks.size(), rig.cameras.size()));
  const int rate = tracks[0].rate;
  const auto win = static_cast<std::size_t>(std::max(1, rate / 200));  // 5 ms
  std::vector<std::vector<float>> hp(tracks.size());
  std::vector<double> noise(tracks.size());
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const std::string& name = rig.cameras[i].name;
    if (tracks[i].rate != rate)
      return InvalidArgument(
          fmt::format("time offsets: {}'s audio is at {} Hz, the reference's "
                      "at {} Hz",
                      name, tracks[i].rate, rate));
    if (tracks[i].samples.size() < 40 * win)
      return InvalidArgument(
          fmt::format("time offsets: {}'s audio track is {:.3f} s long; the "
                      "clap needs at least 0.2 s",
                      name, tracks[i].duration()));
    hp[i] = HighPass(tracks[i].samples, o.highpass_hz, rate);
    noise[i] = std::max(1e-20, NoiseVariance(WindowEnergy(hp[i], win), win));
  }
  // The clap in the reference: its loudest window; the stretch from 20 ms before it to 180 ms
  // after is what the others are matched against.
  const std::vector<double> e0 = WindowEnergy(hp[0], win);
  const std::size_t peak =
      static_cast<std::size_t>(std::max_element(e0.begin(), e0.end()) - e0.begin());
  if (e0[peak] < 10 * noise[0] * static_cast<double>(win)) {
    return NotFound(fmt::format(
        "time offsets: no clap in {}'s audio (its loudest 5 ms are {:.1f} dB above the noise; a "
        "clap stands > 10 dB out). Record a clap or marker sound, or give the offsets",
        rig.cameras[0].name, 10 * std::log10(e0[peak] / (noise[0] * static_cast<double>(win)))));
  }
  const std::size_t seg_begin = peak * win > static_cast<std::size_t>(rate / 50)
                                    ? peak * win - static_cast<std::size_t>(rate / 50)
                                    : 0;
  const std::size_t seg_len =
      std::min(static_cast<std::size_t>(rate / 5), hp[0].size() - seg_begin);
  const std::vector<float> seg(hp[0].begin() + static_cast<std::ptrdiff_t>(seg_begin),
                               hp[0].begin() + static_cast<std::ptrdiff_t>(seg_begin + seg_len));
  double seg_energy = 0;
  for (float v : seg) seg_energy += static_cast<double>(v) * v;
  const double bandwidth = RmsBandwidth(seg, rate, noise[0]);
  SyncResult r;
  r.clap_reference_s = static_cast<double>(seg_begin) / rate;
  // Travel time: from where the clap was made, when the crew noted it.
  auto travel = [&](std::size_t i) {
    return rig.sound_source
               ? (rig.cameras[i].position - *rig.sound_source).norm() / o.speed_of_sound
               : 0.0;
  };
  r.travel_time_corrected = rig.sound_source.has_value();
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    r.travel_time_bound_s =
        std::max(r.travel_time_bound_s,
                 (rig.cameras[i].position - rig.cameras[0].position).norm() / o.speed_of_sound);
  }
  const cv::Mat templ(1, static_cast<int>(seg.size()), CV_32F, const_cast<float*>(seg.data()));
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    TimeOffset t;
    t.camera = rig.cameras[i].name;
    if (hp[i].size() < seg.size()) {
      return InvalidArgument(
          fmt::format("time offsets: {}'s audio ({:.3f} s) is shorter than the "
                      "clap's stretch",
                      t.camera, tracks[i].duration()));
    }
    const cv::Mat sig(1, static_cast<int>(hp[i].size()), CV_32F, hp[i].data());
    cv::Mat ncc;
    cv::matchTemplate(sig, templ, ncc, cv::TM_CCORR_NORMED);
    const float* c = ncc.ptr<float>();
    const int n = ncc.cols;
    const int p = static_cast<int>(std::max_element(c, c + n) - c);
    double frac = 0;
    if (p > 0 && p + 1 < n) {
      const double den = c[p - 1] - 2.0 * c[p] + c[p + 1];
      if (den < 0) frac = std::clamp(0.5 * (c[p - 1] - c[p + 1]) / den, -0.5, 0.5);
    }
    t.peak_ncc = c[p];
    const int guard = static_cast<int>(0.003 * rate);
    float second = 0;
    for (int k = 0; k < n; ++k)
      if (std::abs(k - p) > guard) second = std::max(second, c[k]);
    t.second_peak_ratio = t.peak_ncc > 0 ? second / t.peak_ncc : 1;
    t.ambiguous = t.second_peak_ratio > o.ambiguity_limit || t.peak_ncc < 0.2;
    const double lag = (p + frac - static_cast<double>(seg_begin)) / rate;
    t.travel_correction_s = travel(i) - travel(0);
    t.offset_s = t.travel_correction_s - lag;
    // Cramer-Rao: both tracks are noisy, so the effective SNR combines theirs.
    const double snr0 = std::max(1e-9, seg_energy / noise[0] - static_cast<double>(seg.size()));
    double energy_i = 0;
    for (std::size_t k = 0; k < seg.size() && static_cast<std::size_t>(p) + k < hp[i].size(); ++k)
      energy_i += static_cast<double>(hp[i][static_cast<std::size_t>(p) + k]) *
                  hp[i][static_cast<std::size_t>(p) + k];
    const double snri = std::max(1e-9, energy_i / noise[i] - static_cast<double>(seg.size()));
    const double snr = 1 / (1 / snr0 + 1 / snri + 1 / (snr0 * snri));
    t.sigma_s = bandwidth > 0 ? 1 / (2 * M_PI * bandwidth * std::sqrt(snr)) : 1.0 / rate;
    // The three-point parabola's own bias: up to about 0.01 of a sample, depending on where
    // between samples the true peak falls (measured; none at 0 and 1/2).
    t.sigma_s = std::hypot(t.sigma_s, 0.01 / rate);
    // The travel-time correction is only as good as the measured distances: both cameras'.
    if (rig.sound_source) {
      const double s_travel = std::sqrt(2.0) * rig.position_sigma_m / o.speed_of_sound;
      t.sigma_s = std::hypot(t.sigma_s, s_travel);
    }
    if (i == 0) {
      t.offset_s = 0;
      t.sigma_s = 0;
    }
    r.offsets.push_back(t);
  }
  return r;
}

}  // namespace soi::spacetime
