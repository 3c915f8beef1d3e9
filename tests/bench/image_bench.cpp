// Image component benchmarks on a 1024 x 1024 RGB frame with photo-like texture
// (support/image_test_patterns.hpp).
//
// JPEG: each iteration runs the wrapper (JpegEncoder / JpegDecoder, reused) and, interleaved in
// the same loop so both see the same machine state, bare TurboJPEG calls written here: with a
// reused handle and buffer (the fair baseline) and with a fresh handle per frame. The reported
// time is the wrapper's (manual timing); counters give each variant's mean milliseconds and
// the ratios wrapper / bare (1.0 = the wrapper costs nothing).
// Metrics: PSNR and SSIM (luma and per channel) of the frame against its q75 JPEG.
#include <benchmark/benchmark.h>
#include <turbojpeg.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "image_test_patterns.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/image/metrics.hpp"

namespace {

using soi::image::Image;
using soi::image::PixelFormat;
using Clock = std::chrono::steady_clock;

constexpr int kSize = 1024;

const Image& Frame() {
  static const Image frame =
      soi::image::testing::TexturedImage(kSize, kSize, PixelFormat::kRgb8, 2024);
  return frame;
}

void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "image_bench: %s failed\n", what);
    std::abort();
  }
}

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

void SetCounters(benchmark::State& state, double wrapper, double reused, double fresh,
                 double bytes) {
  const double n = static_cast<double>(state.iterations());
  state.counters["wrapper_ms"] = 1e3 * wrapper / n;
  state.counters["bare_reused_ms"] = 1e3 * reused / n;
  state.counters["bare_fresh_ms"] = 1e3 * fresh / n;
  state.counters["wrapper_vs_bare_reused_ratio"] = wrapper / reused;
  state.counters["wrapper_vs_bare_fresh_ratio"] = wrapper / fresh;
  state.counters["jpeg_bytes"] = bytes;
  state.SetItemsProcessed(state.iterations());
}

void BM_JpegEncode(benchmark::State& state) {
  const int quality = static_cast<int>(state.range(0));
  const Image& frame = Frame();
  auto encoder = soi::image::JpegEncoder::Create();
  Check(encoder.ok(), "JpegEncoder::Create");
  const soi::image::JpegEncodeOptions options{.quality = quality};

  tjhandle reused = tjInitCompress();
  unsigned long capacity = tjBufSize(kSize, kSize, TJSAMP_420);
  unsigned char* reused_buf = tjAlloc(static_cast<int>(capacity));
  Check(reused != nullptr && reused_buf != nullptr, "tjInitCompress");
  const int pitch = static_cast<int>(frame.stride());

  double t_wrapper = 0, t_reused = 0, t_fresh = 0, bytes = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    auto out = encoder->Encode(frame, options);
    auto t1 = Clock::now();
    Check(out.ok(), "wrapper encode");
    benchmark::DoNotOptimize(out->data());
    bytes = static_cast<double>(out->size());

    unsigned long size = capacity;
    auto t2 = Clock::now();
    Check(tjCompress2(reused, frame.data(), kSize, pitch, kSize, TJPF_RGB, &reused_buf, &size,
                      TJSAMP_420, quality, TJFLAG_NOREALLOC) == 0,
          "bare encode (reused)");
    auto t3 = Clock::now();
    benchmark::DoNotOptimize(reused_buf);

    auto t4 = Clock::now();
    tjhandle fresh = tjInitCompress();
    unsigned char* fresh_buf = nullptr;
    unsigned long fresh_size = 0;
    Check(tjCompress2(fresh, frame.data(), kSize, pitch, kSize, TJPF_RGB, &fresh_buf, &fresh_size,
                      TJSAMP_420, quality, 0) == 0,
          "bare encode (fresh)");
    benchmark::DoNotOptimize(fresh_buf);
    tjFree(fresh_buf);
    tjDestroy(fresh);
    auto t5 = Clock::now();

    t_wrapper += Seconds(t0, t1);
    t_reused += Seconds(t2, t3);
    t_fresh += Seconds(t4, t5);
    state.SetIterationTime(Seconds(t0, t1));
  }
  tjFree(reused_buf);
  tjDestroy(reused);
  SetCounters(state, t_wrapper, t_reused, t_fresh, bytes);
}

void BM_JpegDecode(benchmark::State& state) {
  const int quality = static_cast<int>(state.range(0));
  const Image& frame = Frame();
  auto jpeg = soi::image::EncodeJpeg(frame, {.quality = quality});
  Check(jpeg.ok(), "encode for decode");
  const std::vector<std::uint8_t>& bytes = jpeg.value();
  auto decoder = soi::image::JpegDecoder::Create();
  Check(decoder.ok(), "JpegDecoder::Create");
  Image out;

  tjhandle reused = tjInitDecompress();
  std::vector<unsigned char> pixels(static_cast<std::size_t>(kSize) * kSize * 3);
  Check(reused != nullptr, "tjInitDecompress");

  double t_wrapper = 0, t_reused = 0, t_fresh = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    Check(decoder->Decode(bytes, &out).ok(), "wrapper decode");
    auto t1 = Clock::now();
    benchmark::DoNotOptimize(out.data());

    // The bare baseline does what a careful caller must: read the header, then decode.
    int w = 0, h = 0, samp = 0, cs = 0;
    auto t2 = Clock::now();
    Check(tjDecompressHeader3(reused, bytes.data(), bytes.size(), &w, &h, &samp, &cs) == 0,
          "bare header");
    Check(tjDecompress2(reused, bytes.data(), bytes.size(), pixels.data(), w, w * 3, h, TJPF_RGB,
                        0) == 0,
          "bare decode (reused)");
    auto t3 = Clock::now();
    benchmark::DoNotOptimize(pixels.data());

    auto t4 = Clock::now();
    tjhandle fresh = tjInitDecompress();
    Check(tjDecompressHeader3(fresh, bytes.data(), bytes.size(), &w, &h, &samp, &cs) == 0,
          "bare header (fresh)");
    std::vector<unsigned char> fresh_pixels(static_cast<std::size_t>(w) * h * 3);
    Check(tjDecompress2(fresh, bytes.data(), bytes.size(), fresh_pixels.data(), w, w * 3, h,
                        TJPF_RGB, 0) == 0,
          "bare decode (fresh)");
    benchmark::DoNotOptimize(fresh_pixels.data());
    tjDestroy(fresh);
    auto t5 = Clock::now();

    t_wrapper += Seconds(t0, t1);
    t_reused += Seconds(t2, t3);
    t_fresh += Seconds(t4, t5);
    state.SetIterationTime(Seconds(t0, t1));
  }
  tjDestroy(reused);
  SetCounters(state, t_wrapper, t_reused, t_fresh, static_cast<double>(bytes.size()));
}

// The frame and its q75 JPEG, the pair a codec evaluation compares.
const Image& Decoded75() {
  static const Image decoded = [] {
    auto jpeg = soi::image::EncodeJpeg(Frame(), {.quality = 75});
    Check(jpeg.ok(), "encode q75");
    auto img = soi::image::DecodeJpeg(*jpeg);
    Check(img.ok(), "decode q75");
    return std::move(img).value();
  }();
  return decoded;
}

void BM_Psnr(benchmark::State& state) {
  const Image& a = Frame();
  const Image& b = Decoded75();
  double psnr = 0;
  for (auto _ : state) {
    auto p = soi::image::ComputePsnr(a, b);
    Check(p.ok(), "psnr");
    // Used after the loop; DoNotOptimize on a double misbehaves with GCC in benchmark 1.7.
    psnr = p->psnr;
  }
  state.counters["psnr_db"] = psnr;
  state.SetItemsProcessed(state.iterations());
}

void BM_Ssim(benchmark::State& state) {
  const auto mode =
      state.range(0) == 0 ? soi::image::SsimChannels::kLuma : soi::image::SsimChannels::kPerChannel;
  const Image& a = Frame();
  const Image& b = Decoded75();
  double ssim = 0;
  for (auto _ : state) {
    auto s = soi::image::ComputeSsim(a, b, {.channels = mode});
    Check(s.ok(), "ssim");
    ssim = s->ssim;
  }
  state.counters["ssim"] = ssim;
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_JpegEncode)->Arg(75)->Arg(90)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_JpegDecode)->Arg(75)->Arg(90)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Psnr)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ssim)->ArgName("per_channel")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
