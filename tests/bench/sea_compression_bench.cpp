// Compression figures of the sea-of-images tree (vis2002 section 9, Table 2) on a capture run,
// e.g. soi-sim-capture's gallery at 5 cm (docs/compression.md), every table with one codec
// (--codec: JPEG XL, the container's default, or JPEG):
//  1. ours (proxy warp) at a quality sweep: ratio against raw RGB at the cheapest quality whose
//     mean PSNR against the captured frames is at least --target-psnr;
//  2. each image on its own at equal PSNR: JPEG (the paper's "another 2-3x") and JPEG XL (the
//     tree's own gain over its codec); a target outside a codec's quality sweep is an error;
//  3. random-access decode time per image (with the codec decodes it takes, and the time of each
//     step) and compression time per image, as ratios to one JPEG decode of a captured frame
//     measured in the same process;
//  4. a peer: x265 (Debian's ffmpeg) on the capture-order sequence at equal PSNR with GOP 8, 32
//     and 250, with its random-access cost (frames to decode to reach a random frame, and time);
//  5. an ablation like Table 2: intra only (L = 1), differencing, proxy warp (on the first
//     --ablation-images), proxy warp with optimised offsets (on the first --optimize-images).
// PSNR is over the pixels the camera sees (the mirror's disc), RGB, against the captured frames.
// Writes sea_compression_bench.json and sea_compression_bench.html to --out.
//
//   sea_compression_bench --run RUN [--poses bundle.json] --images 2000 --out DIR
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bench_out_dir.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/common/run/run.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/sea/codec.hpp"
#include "soi/host/sea/sea.hpp"

namespace {

using namespace soi;  // NOLINT(google-build-using-namespace)
namespace fs = std::filesystem;
using WallClock = std::chrono::steady_clock;

double Since(WallClock::time_point t) {
  return std::chrono::duration<double>(WallClock::now() - t).count();
}

[[noreturn]] void Die(const std::string& m) {
  std::fprintf(stderr, "sea_compression_bench: %s\n", m.c_str());
  std::exit(1);
}

struct Capture {
  std::unique_ptr<dataset::DatasetReader> reader;
  camera::CameraSpec spec;
  std::vector<run::FramePose> poses;
  std::optional<scene::Proxy> proxy;
  image::Image mask;

  Result<image::Image> Load(std::size_t i) const {
    SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> b, reader->ReadFrame(poses[i].index));
    image::JpegDecodeOptions jo;
    jo.output = image::JpegDecodeOptions::Output::kRgb8;
    return image::DecodeJpeg(b, jo);
  }
  image::Image MustLoad(std::size_t i) const {
    auto r = Load(i);
    if (!r.ok()) Die(r.status().ToString());
    return std::move(*r);
  }
  double Psnr(const image::Image& a, const image::Image& b) const {
    image::PsnrOptions po;
    po.mask = mask;
    auto p = image::ComputePsnr(a, b, po);
    if (!p.ok()) Die(p.status().ToString());
    return p->psnr;
  }
  std::uint64_t raw_bytes() const {
    return poses.size() * static_cast<std::uint64_t>(spec.width) *
           static_cast<std::uint64_t>(spec.height) * 3;
  }
};

struct Row {
  std::string name;
  sea::CompressSummary s;
  int quality = 0;
  double per_image_ms = 0;
};

Row RunOurs(const Capture& c, const std::string& name, sea::PredictorKind kind, int L, int q,
            bool optimize, std::size_t images, const fs::path& out, sea::Codec codec) {
  sea::CompressInput in;
  in.camera = c.spec;
  for (std::size_t i = 0; i < images; ++i) {
    in.poses.push_back(c.poses[i].T_world_camera);
    in.frame_numbers.push_back(c.poses[i].frame_number);
  }
  in.load = [&c](std::size_t i) { return c.Load(i); };
  in.proxy = c.proxy;
  sea::CompressOptions o;
  o.predictor = kind;
  o.tree.levels_per_reference = L;
  o.codec.quality = q;
  o.codec.codec = codec;
  o.optimize = optimize;
  o.threads = 2;
  ProgressReporter progress(name + " " + sea::CodecName(codec) + " q" + std::to_string(q),
                            static_cast<std::int64_t>(images));
  auto s = sea::Compress(in, o, out, &progress);
  progress.Finish();
  if (!s.ok()) Die(name + ": " + s.status().ToString());
  Row r{name, *s, q, 1e3 * s->seconds_total / static_cast<double>(images)};
  std::printf("  %-28s %s q%-3d %9.2f MB  ratio %6.1f:1  PSNR %.2f dB (min %.2f)  %6.1f ms/image\n",
              name.c_str(), sea::CodecName(codec), q, s->file_bytes / 1e6, s->ratio(), s->mean_psnr,
              s->min_psnr, r.per_image_ms);
  return r;
}

// Mean PSNR and bytes of each image coded on its own (JPEG through TurboJPEG, or JPEG XL through
// the container's codec) at quality q, over every k-th image.
std::pair<double, double> PerImageAt(const Capture& c, sea::Codec codec, int q, std::size_t images,
                                     std::size_t stride) {
  double psnr = 0, bytes = 0;
  std::size_t n = 0;
  sea::CodecOptions co;
  co.codec = codec;
  co.quality = q;
  for (std::size_t i = 0; i < images; i += stride, ++n) {
    const image::Image img = c.MustLoad(i);
    auto enc = sea::EncodeImage(img, co);
    if (!enc.ok())
      Die("per-image " + std::string(sea::CodecName(codec)) + ": " + enc.status().ToString());
    auto dec = sea::DecodeImage(*enc, codec, img.width(), img.height());
    if (!dec.ok()) Die("per-image decode: " + dec.status().ToString());
    psnr += c.Psnr(*dec, img);
    bytes += static_cast<double>(enc->size());
  }
  return {psnr / static_cast<double>(n), bytes / static_cast<double>(n)};
}

// Linear interpolation of bytes at `psnr` over (psnr, bytes) points; NaN outside the points'
// PSNR range (never the nearest end: a clamped baseline would flatter or wrong the comparison).
double BytesAtPsnr(std::vector<std::pair<double, double>> pts, double psnr) {
  std::sort(pts.begin(), pts.end());
  if (pts.empty() || psnr < pts.front().first || psnr > pts.back().first) return NAN;
  for (std::size_t k = 1; k < pts.size(); ++k) {
    if (psnr <= pts[k].first) {
      const double f = (psnr - pts[k - 1].first) / (pts[k].first - pts[k - 1].first);
      return pts[k - 1].second + f * (pts[k].second - pts[k - 1].second);
    }
  }
  return pts.back().second;  // psnr equals the top point
}

// Per-image coding at equal PSNR: a quality sweep widened until it brackets `psnr`; an error
// naming the sweep's range when even quality 5..100 does not.
double PerImageBytesAtPsnr(const Capture& c, sea::Codec codec, double psnr, std::size_t images,
                           std::size_t stride) {
  std::vector<std::pair<double, double>> pts;
  auto sweep = [&](std::initializer_list<int> qs) {
    for (int q : qs) {
      const auto [p, b] = PerImageAt(c, codec, q, images, stride);
      pts.emplace_back(p, b);
      std::printf("  %s q%-3d PSNR %.2f dB  %.1f kB per image\n", sea::CodecName(codec), q, p,
                  b / 1e3);
    }
  };
  sweep({50, 60, 70, 75, 80, 85, 90, 95});
  std::sort(pts.begin(), pts.end());
  if (psnr < pts.front().first) sweep({5, 10, 20, 30, 40});
  if (psnr > pts.back().first) sweep({97, 98, 99, 100});
  const double bytes = BytesAtPsnr(pts, psnr);
  if (std::isnan(bytes)) {
    std::sort(pts.begin(), pts.end());
    char m[200];
    std::snprintf(m, sizeof(m),
                  "per-image %s: the target %.2f dB is outside its sweep [%.2f, %.2f] dB "
                  "(quality 5..100)",
                  sea::CodecName(codec), psnr, pts.front().first, pts.back().first);
    Die(m);
  }
  return bytes;
}

struct X265Point {
  int gop = 0, crf = 0;
  double bytes = 0, psnr = 0, encode_s = 0, decode_s = 0;
};

X265Point RunX265(const Capture& c, std::size_t images, int gop, int crf, const fs::path& dir,
                  const std::string& preset) {
  X265Point p{gop, crf};
  const fs::path file =
      dir / ("x265-g" + std::to_string(gop) + "-crf" + std::to_string(crf) + ".mkv");
  const std::string size = std::to_string(c.spec.width) + "x" + std::to_string(c.spec.height);
  const std::string enc = "ffmpeg -loglevel error -y -f rawvideo -pix_fmt rgb24 -s " + size +
                          " -r 25 -i - -c:v libx265 -preset " + preset + " -crf " +
                          std::to_string(crf) +
                          " -pix_fmt yuv420p -x265-params keyint=" + std::to_string(gop) +
                          ":min-keyint=" + std::to_string(gop) +
                          ":scenecut=0:open-gop=0:log-level=error '" + file.string() + "'";
  auto t0 = WallClock::now();
  FILE* pipe = ::popen(enc.c_str(), "w");
  if (!pipe) Die("cannot run ffmpeg");
  for (std::size_t i = 0; i < images; ++i) {
    const image::Image img = c.MustLoad(i);
    for (int y = 0; y < img.height(); ++y)
      // A short write shows as ffmpeg failing, below.
      static_cast<void>(
          std::fwrite(img.row(y), 1, static_cast<std::size_t>(img.width()) * 3, pipe));
  }
  if (::pclose(pipe) != 0) Die("ffmpeg x265 encode failed");
  p.encode_s = Since(t0);
  p.bytes = static_cast<double>(fs::file_size(file));
  const std::string dec =
      "ffmpeg -loglevel error -i '" + file.string() + "' -f rawvideo -pix_fmt rgb24 -";
  t0 = WallClock::now();
  pipe = ::popen(dec.c_str(), "r");
  if (!pipe) Die("cannot run ffmpeg");
  image::Image frame(c.spec.width, c.spec.height, image::PixelFormat::kRgb8);
  double sum = 0;
  std::size_t n = 0;
  for (; n < images; ++n) {
    bool ok = true;
    for (int y = 0; y < frame.height() && ok; ++y) {
      ok = std::fread(frame.row(y), 1, static_cast<std::size_t>(frame.width()) * 3, pipe) ==
           static_cast<std::size_t>(frame.width()) * 3;
    }
    if (!ok) break;
    sum += c.Psnr(frame, c.MustLoad(n));
  }
  ::pclose(pipe);
  p.decode_s = Since(t0);  // includes our PSNR; the pure decode is measured separately below
  if (n != images) Die("x265 decode gave " + std::to_string(n) + " of " + std::to_string(images));
  p.psnr = sum / static_cast<double>(n);
  // Pure decode time of the stream.
  t0 = WallClock::now();
  const int rc =
      std::system(("ffmpeg -loglevel error -i '" + file.string() + "' -f null -").c_str());
  if (rc != 0) Die("ffmpeg decode failed");
  p.decode_s = Since(t0);
  std::printf("  x265 GOP %-4d crf %-3d %9.2f MB  PSNR %.2f dB  encode %.1f s  decode %.2f s\n",
              gop, crf, p.bytes / 1e6, p.psnr, p.encode_s, p.decode_s);
  return p;
}

std::string Fmt(const char* f, double v) {
  const int digits = f[2] - '0';  // "%.Nf"
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sea-of-images compression figures"};
  std::string run, out = soi::bench::DefaultOutDir().string(), preset = "fast", scene_file, poses;
  std::size_t images = 2000, optimize_images = 100, codec_images = 0, x265_images = 0;
  double target = 36.0;
  std::vector<int> qualities{60, 70, 80, 90}, gops{8, 32, 250}, crfs{20, 24, 28};
  bool x265 = true, ablation = true;
  std::string codec_name = "jxl";
  std::size_t random_samples = 40, ablation_images = 0;
  app.add_option("--run", run, "capture run (RUN or RUN/dataset)")->required();
  app.add_option("--images", images, "images to compress (the first N in capture order)");
  app.add_option("--poses", poses,
                 "bundle.json of `soi bundle` (default: the run's live poses); for the oracle, "
                 "a run captured with soi-sim-capture --live-pose truth --intrinsics oracle");
  app.add_option("--out", out, "output directory");
  app.add_option("--target-psnr", target, "mean PSNR the ratio is reported at (dB)");
  app.add_option("--qualities", qualities, "codec qualities to sweep");
  app.add_option("--gops", gops, "x265 GOP lengths");
  app.add_option("--crfs", crfs, "x265 CRF values to sweep");
  app.add_option("--x265-preset", preset, "x265 preset");
  app.add_option("--optimize-images", optimize_images,
                 "images for the optimisation row (it is the slowest)");
  app.add_option("--codec-images", codec_images,
                 "images for the JPEG / JPEG XL comparison on residuals (0: skip)");
  app.add_option("--scene", scene_file, "scene for the proxy (default: the dataset's)");
  app.add_flag("!--no-x265", x265, "skip the x265 peer");
  app.add_flag("!--no-ablation", ablation, "skip the ablation");
  app.add_option("--ablation-images", ablation_images,
                 "images for the ablation's intra, differencing and proxy-warp rows (0: all)");
  app.add_option("--codec", codec_name,
                 "image codec of the tree: jxl (the container's default) "
                 "or jpeg")
      ->check(CLI::IsMember({"jxl", "jpeg"}));
  app.add_option("--random-samples", random_samples, "random images decoded for the access time")
      ->check(CLI::Range(1, 100000));
  app.add_option("--x265-images", x265_images,
                 "images for the x265 peer and its own sea-of-images baseline (0: all)");
  CLI11_PARSE(app, argc, argv);
  const sea::Codec codec = *sea::ParseCodec(codec_name);
  // Progress of a long run shows in a log as it comes (if the mode cannot be set, later).
  static_cast<void>(std::setvbuf(stdout, nullptr, _IOLBF, 0));

  Capture c;
  fs::path dir(run);
  if (fs::exists(dir / "dataset" / "metadata.json")) dir /= "dataset";
  auto opened = run::OpenRun(dir, {poses, 1});
  if (!opened.ok()) Die(opened.status().ToString());
  c.reader = std::move(opened->reader);
  c.spec = opened->spec;
  c.poses = std::move(opened->poses);
  images = std::min(images, c.poses.size());
  c.poses.resize(images);
  if (scene_file.empty() && c.reader->metadata().floor_plan.is_object())
    scene_file = c.reader->metadata().floor_plan.value("scene_file", "");
  auto scene = scene::LoadScene(scene_file);
  if (!scene.ok()) Die(scene.status().ToString());
  c.proxy = scene->proxy;
  auto cam = camera::CreateCameraModel(c.spec);
  if (!cam.ok()) Die(cam.status().ToString());
  c.mask = sea::ValidMask(**cam);
  fs::create_directories(out);
  const fs::path sea_file = fs::path(out) / "sea.soi";
  std::printf("sea_compression_bench: %zu images of %dx%d from %s (raw RGB %.1f MB)\n", images,
              c.spec.width, c.spec.height, dir.string().c_str(), c.raw_bytes() / 1e6);
  nlohmann::json J = {
      {"images", images},
      {"width", c.spec.width},
      {"height", c.spec.height},
      {"run", fs::absolute(dir).string()},
      {"poses", poses.empty() ? "live" : fs::absolute(poses).string()},
      {"intrinsics", c.reader->metadata().config.is_object()
                         ? c.reader->metadata().config.value("intrinsics", "as stated")
                         : std::string("as stated")},
      {"target_psnr", target},
      {"codec", sea::CodecName(codec)}};

  // 1. Ours, quality sweep.
  std::printf("1. proxy warp, L = 5, quality sweep\n");
  std::vector<Row> sweep;
  sweep.reserve(qualities.size());
  for (int q : qualities) {
    sweep.push_back(RunOurs(c, "proxy warp", sea::PredictorKind::kProxyWarp, 5, q, false, images,
                            fs::path(out) / ("sea-q" + std::to_string(q) + ".soi"), codec));
  }
  const Row* best = nullptr;
  for (const Row& r : sweep)
    if (r.s.mean_psnr >= target && (!best || r.s.file_bytes < best->s.file_bytes)) best = &r;
  if (!best) {
    best = &*std::max_element(sweep.begin(), sweep.end(), [](const Row& a, const Row& b) {
      return a.s.mean_psnr < b.s.mean_psnr;
    });
  }
  const int q_best = best->quality;
  const double psnr_best = best->s.mean_psnr;
  const Row chosen = *best;
  // The chosen container stays for the random-access figure and for `soi sea check`.
  for (int q : qualities)
    if (q != q_best) fs::remove(fs::path(out) / ("sea-q" + std::to_string(q) + ".soi"));
  fs::rename(fs::path(out) / ("sea-q" + std::to_string(q_best) + ".soi"), sea_file);
  nlohmann::json jsweep = nlohmann::json::array();
  for (const Row& r : sweep) {
    jsweep.push_back({{"quality", r.quality},
                      {"bytes", r.s.file_bytes},
                      {"ratio", r.s.ratio()},
                      {"mean_psnr", r.s.mean_psnr},
                      {"min_psnr", r.s.min_psnr},
                      {"ms_per_image", r.per_image_ms}});
  }
  J["ours_sweep"] = jsweep;
  J["ours"] = {{"quality", q_best},
               {"bytes", chosen.s.file_bytes},
               {"ratio", chosen.s.ratio()},
               {"mean_psnr", chosen.s.mean_psnr},
               {"min_psnr", chosen.s.min_psnr},
               {"references", chosen.s.references},
               {"residuals", chosen.s.residuals},
               {"depth", chosen.s.depth},
               {"compress_ms_per_image", chosen.per_image_ms}};

  // 2. Each image on its own at equal PSNR: JPEG (the paper's "another 2-3x") and JPEG XL (the
  // container's own codec without the tree: what the tree itself gains).
  std::printf("2. per-image JPEG and JPEG XL at %.2f dB\n", psnr_best);
  const std::size_t stride = std::max<std::size_t>(1, images / 200);
  const double jpeg_bytes = PerImageBytesAtPsnr(c, sea::Codec::kJpeg, psnr_best, images, stride) *
                            static_cast<double>(images);
  const double jpeg_over_ours = jpeg_bytes / static_cast<double>(chosen.s.file_bytes);
  std::printf("  JPEG at equal PSNR: %.2f MB, %.2fx ours\n", jpeg_bytes / 1e6, jpeg_over_ours);
  J["jpeg"] = {{"bytes_at_equal_psnr", jpeg_bytes},
               {"ratio_raw", static_cast<double>(c.raw_bytes()) / jpeg_bytes},
               {"over_ours", jpeg_over_ours}};
  const double jxl_bytes = PerImageBytesAtPsnr(c, sea::Codec::kJxl, psnr_best, images, stride) *
                           static_cast<double>(images);
  const double jxl_over_ours = jxl_bytes / static_cast<double>(chosen.s.file_bytes);
  std::printf("  JPEG XL at equal PSNR: %.2f MB, %.2fx ours\n", jxl_bytes / 1e6, jxl_over_ours);
  J["jxl_per_image"] = {{"bytes_at_equal_psnr", jxl_bytes},
                        {"ratio_raw", static_cast<double>(c.raw_bytes()) / jxl_bytes},
                        {"over_ours", jxl_over_ours}};

  // 3. Random access: decode random images from the file, against one JPEG decode of a captured
  // frame. Each image is timed end to end (DecodeNode) and then by step: blob reads, the
  // reference's decode, the residual's decode, and the warp with the residual added.
  std::printf("3. random access (%s)\n", sea::CodecName(codec));
  auto file = sea::SeaFile::Open(sea_file);
  if (!file.ok()) Die(file.status().ToString());
  const sea::SeaDirectory& sd = (*file)->directory();
  auto dec = sea::SeaDecoder::Create(sd);
  if (!dec.ok()) Die(dec.status().ToString());
  std::mt19937 rng(5);
  std::uniform_int_distribution<std::uint32_t> pick(0, static_cast<std::uint32_t>(images - 1));
  std::vector<std::uint32_t> order(random_samples);
  for (auto& o : order) o = pick(rng);
  auto t0 = WallClock::now();
  std::size_t codec_decodes = 0, residual_samples = 0;
  for (std::uint32_t i : order) {
    const std::int32_t k = sd.OwnerOfImage(i);
    codec_decodes += (*dec)->BlobsFor(k).size();
    auto img = (*dec)->DecodeNode(k, [&](std::int32_t b) { return (*file)->ReadBlob(b); });
    if (!img.ok()) Die(img.status().ToString());
  }
  const double ours_ms = 1e3 * Since(t0) / static_cast<double>(random_samples);
  double read_s = 0, ref_s = 0, res_s = 0, warp_s = 0;
  for (std::uint32_t i : order) {
    const std::int32_t k = sd.OwnerOfImage(i);
    const sea::SeaNode& n = sd.node(k);
    const std::int32_t r = n.tree.kind == sea::NodeKind::kReference ? k : n.tree.image_node;
    auto t = WallClock::now();
    auto rb = (*file)->ReadBlob(sd.node(r).blob);
    if (!rb.ok()) Die(rb.status().ToString());
    std::vector<std::uint8_t> sb;
    if (r != k) {
      auto b = (*file)->ReadBlob(n.blob);
      if (!b.ok()) Die(b.status().ToString());
      sb = std::move(*b);
    }
    read_s += Since(t);
    t = WallClock::now();
    auto ref = (*dec)->DecodeReference(r, *rb);
    if (!ref.ok()) Die(ref.status().ToString());
    ref_s += Since(t);
    if (r == k) continue;
    ++residual_samples;
    t = WallClock::now();
    auto res = sea::DecodeImage(sb, sd.header().codec, c.spec.width, c.spec.height);
    if (!res.ok()) Die(res.status().ToString());
    const double one_res = Since(t);
    res_s += one_res;
    t = WallClock::now();
    auto img = (*dec)->DecodeResidual(k, *ref, sb);
    if (!img.ok()) Die(img.status().ToString());
    warp_s += std::max(0.0, Since(t) - one_res);  // DecodeResidual decodes the residual again
  }
  const double per = 1e3 / static_cast<double>(random_samples);
  const double decodes = static_cast<double>(codec_decodes) / static_cast<double>(random_samples);
  t0 = WallClock::now();
  for (std::uint32_t i : order) (void)c.MustLoad(i);
  const double jpeg_ms = 1e3 * Since(t0) / static_cast<double>(random_samples);
  std::printf(
      "  ours %.1f ms per random image (%.2f %s decodes: %zu of %zu images are residuals), "
      "one JPEG frame %.1f ms (ratio %.2f)\n",
      ours_ms, decodes, sea::CodecName(codec), residual_samples, random_samples, jpeg_ms,
      ours_ms / jpeg_ms);
  std::printf(
      "  per image: blob reads %.2f ms, reference decode %.1f ms, residual decode %.1f ms, "
      "warp + add %.1f ms\n",
      read_s * per, ref_s * per, res_s * per, warp_s * per);
  std::printf("  compression %.1f ms per image (%.1f JPEG frame decodes)\n", chosen.per_image_ms,
              chosen.per_image_ms / jpeg_ms);
  J["random_access"] = {{"samples", random_samples},
                        {"ours_ms", ours_ms},
                        {"codec_decodes_per_image", decodes},
                        {"residual_samples", residual_samples},
                        {"read_ms", read_s * per},
                        {"reference_decode_ms", ref_s * per},
                        {"residual_decode_ms", res_s * per},
                        {"warp_add_ms", warp_s * per},
                        {"jpeg_ms", jpeg_ms},
                        {"ratio_to_jpeg", ours_ms / jpeg_ms},
                        {"blobs_read", "1 (reference) or 2 (residual)"}};

  // 4. x265.
  nlohmann::json jx = nlohmann::json::array();
  if (x265) {
    // On fewer images than the rest when asked (x265 is slow on 2 cores); then ours is run again
    // on the same images so the comparison stays like for like.
    const std::size_t xn = x265_images > 0 ? std::min(x265_images, images) : images;
    std::uint64_t ours_bytes = chosen.s.file_bytes;
    double ours_psnr = psnr_best;
    if (xn != images) {
      const Row r = RunOurs(c, "proxy warp (x265 set)", sea::PredictorKind::kProxyWarp, 5, q_best,
                            false, xn, fs::path(out) / "x265-set.soi", codec);
      ours_bytes = r.s.file_bytes;
      ours_psnr = r.s.mean_psnr;
      fs::remove(fs::path(out) / "x265-set.soi");
    }
    const double raw_x =
        static_cast<double>(c.raw_bytes()) * static_cast<double>(xn) / static_cast<double>(images);
    J["x265_images"] = xn;
    J["x265_ours"] = {{"bytes", ours_bytes}, {"mean_psnr", ours_psnr}};
    std::printf("4. x265 (preset %s) on the first %zu images in capture order\n", preset.c_str(),
                xn);
    for (int g : gops) {
      std::vector<X265Point> pts;
      std::vector<std::pair<double, double>> bp;
      for (int crf : crfs) {
        pts.push_back(RunX265(c, xn, g, crf, out, preset));
        bp.emplace_back(pts.back().psnr, pts.back().bytes);
      }
      const double bytes = BytesAtPsnr(bp, ours_psnr);
      // A random frame k of a closed GOP needs the frames from its I-frame to itself.
      double frames = 0;
      for (std::size_t k = 0; k < xn; ++k)
        frames += static_cast<double>(k % static_cast<std::size_t>(g) + 1);
      frames /= static_cast<double>(xn);
      const double per_frame_ms = 1e3 * pts.back().decode_s / static_cast<double>(xn);
      std::printf(
          "  GOP %-4d at %.2f dB: %.2f MB (ratio %.1f:1, %.2fx ours); random access "
          "%.1f frames, %.1f ms\n",
          g, ours_psnr, bytes / 1e6, raw_x / bytes, bytes / static_cast<double>(ours_bytes), frames,
          frames * per_frame_ms);
      nlohmann::json jp = nlohmann::json::array();
      for (const X265Point& p : pts) {
        jp.push_back({{"crf", p.crf},
                      {"bytes", p.bytes},
                      {"psnr", p.psnr},
                      {"encode_s", p.encode_s},
                      {"decode_s", p.decode_s}});
      }
      jx.push_back({{"gop", g},
                    {"bytes_at_equal_psnr", bytes},
                    {"ratio_raw", raw_x / bytes},
                    {"over_ours", bytes / static_cast<double>(ours_bytes)},
                    {"random_access_frames", frames},
                    {"random_access_ms", frames * per_frame_ms},
                    {"points", jp}});
    }
  }
  J["x265"] = jx;

  // 5. Ablation at the chosen quality.
  const fs::path tmp = fs::path(out) / "ablation.soi";
  std::vector<Row> ab;
  if (ablation) {
    std::printf("5. ablation at %s q%d\n", sea::CodecName(codec), q_best);
    // Every row on the same images: the first --ablation-images (all by default).
    const std::size_t an = ablation_images > 0 ? std::min(ablation_images, images) : images;
    const std::string first = an == images ? "" : " (first " + std::to_string(an) + ")";
    ab.push_back(RunOurs(c, "intra only (L = 1)" + first, sea::PredictorKind::kDifferencing, 1,
                         q_best, false, an, tmp, codec));
    ab.push_back(RunOurs(c, "differencing" + first, sea::PredictorKind::kDifferencing, 5, q_best,
                         false, an, tmp, codec));
    if (an == images) {
      ab.push_back(chosen);
    } else {
      ab.push_back(RunOurs(c, "proxy warp", sea::PredictorKind::kProxyWarp, 5, q_best, false, an,
                           tmp, codec));
    }
    ab.back().name =
        an == images ? std::string("proxy warp") : "proxy warp (first " + std::to_string(an) + ")";
    const std::size_t opt_n = std::min(optimize_images, images);
    ab.push_back(RunOurs(c, "proxy warp, no optimisation", sea::PredictorKind::kProxyWarp, 5,
                         q_best, false, opt_n, tmp, codec));
    ab.back().name = "proxy warp (first " + std::to_string(opt_n) + ")";
    ab.push_back(RunOurs(c, "optimisation", sea::PredictorKind::kProxyWarp, 5, q_best, true, opt_n,
                         tmp, codec));
    ab.back().name = "proxy warp + optimisation (first " + std::to_string(opt_n) + ")";
    fs::remove(tmp);
  }
  nlohmann::json ja = nlohmann::json::array();
  for (const Row& r : ab) {
    ja.push_back({{"name", r.name},
                  {"images", r.s.images},
                  {"bytes", r.s.file_bytes},
                  {"ratio", r.s.ratio()},
                  {"mean_psnr", r.s.mean_psnr},
                  {"references", r.s.references},
                  {"residuals", r.s.residuals},
                  {"ms_per_image", r.per_image_ms},
                  {"energy_before", r.s.mean_energy_before},
                  {"energy_after", r.s.mean_energy_after}});
  }
  J["ablation"] = ja;

  // 6. The residual codec: JPEG against JPEG XL, same tree and predictor.
  nlohmann::json jc = nlohmann::json::array();
  if (codec_images > 0) {
    const std::size_t n = std::min(codec_images, images);
    std::printf("6. codec on real residuals (first %zu images)\n", n);
    for (sea::Codec each : {sea::Codec::kJpeg, sea::Codec::kJxl}) {
      for (int q : qualities) {
        const Row r = RunOurs(c, std::string(sea::CodecName(each)), sea::PredictorKind::kProxyWarp,
                              5, q, false, n, tmp, each);
        jc.push_back({{"codec", sea::CodecName(each)},
                      {"quality", q},
                      {"bytes", r.s.file_bytes},
                      {"residual_bytes", r.s.residual_bytes},
                      {"mean_psnr", r.s.mean_psnr},
                      {"ms_per_image", r.per_image_ms}});
      }
    }
    fs::remove(tmp);
  }
  J["codec"] = jc;

  std::ofstream(fs::path(out) / "sea_compression_bench.json") << J.dump(2) << "\n";
  std::ostringstream h;
  h << "<!doctype html><meta charset=utf-8><title>sea-of-images compression</title>"
       "<style>body{font-family:sans-serif}td,th{padding:2px 10px;text-align:right}"
       "th{background:#eee}td:first-child{text-align:left}</style>"
    << "<h1>Sea-of-images compression</h1><p>" << images << " images of " << c.spec.width << "x"
    << c.spec.height << ", raw RGB " << Fmt("%.1f", c.raw_bytes() / 1e6)
    << " MB; PSNR over the mirror's disc against the captured frames.</p>"
    << "<h2>At equal PSNR (" << Fmt("%.2f", psnr_best) << " dB)</h2><table><tr><th>method<th>MB"
    << "<th>ratio to raw<th>size / ours<th>random access</tr>"
    << "<tr><td>sea of images (proxy warp, " << sea::CodecName(codec) << " q" << q_best << ")<td>"
    << Fmt("%.2f", chosen.s.file_bytes / 1e6) << "<td>" << Fmt("%.1f", chosen.s.ratio())
    << ":1<td>1.00<td>" << Fmt("%.1f", ours_ms) << " ms (" << Fmt("%.2f", decodes)
    << " decodes)</tr>"
    << "<tr><td>per-image JPEG<td>" << Fmt("%.2f", jpeg_bytes / 1e6) << "<td>"
    << Fmt("%.1f", c.raw_bytes() / jpeg_bytes) << ":1<td>" << Fmt("%.2f", jpeg_over_ours) << "<td>"
    << Fmt("%.1f", jpeg_ms) << " ms</tr>"
    << "<tr><td>per-image JPEG XL<td>" << Fmt("%.2f", jxl_bytes / 1e6) << "<td>"
    << Fmt("%.1f", c.raw_bytes() / jxl_bytes) << ":1<td>" << Fmt("%.2f", jxl_over_ours)
    << "<td>one JPEG XL decode</tr>";
  for (const auto& x : jx) {
    h << "<tr><td>x265 GOP " << x["gop"].get<int>() << " (first " << J.value("x265_images", 0)
      << " images, size / ours on those)<td>"
      << Fmt("%.2f", x["bytes_at_equal_psnr"].get<double>() / 1e6) << "<td>"
      << Fmt("%.1f", x["ratio_raw"].get<double>()) << ":1<td>"
      << Fmt("%.2f", x["over_ours"].get<double>()) << "<td>"
      << Fmt("%.1f", x["random_access_frames"].get<double>()) << " frames, "
      << Fmt("%.1f", x["random_access_ms"].get<double>()) << " ms</tr>";
  }
  h << "</table><h2>Ablation (" << sea::CodecName(codec) << " q" << q_best
    << ")</h2><table><tr><th>variant<th>images<th>MB"
    << "<th>ratio<th>PSNR dB<th>references<th>residuals<th>ms / image</tr>";
  for (const Row& r : ab) {
    h << "<tr><td>" << r.name << "<td>" << r.s.images << "<td>" << Fmt("%.2f", r.s.file_bytes / 1e6)
      << "<td>" << Fmt("%.1f", r.s.ratio()) << ":1<td>" << Fmt("%.2f", r.s.mean_psnr) << "<td>"
      << r.s.references << "<td>" << r.s.residuals << "<td>" << Fmt("%.0f", r.per_image_ms)
      << "</tr>";
  }
  h << "</table><h2>Quality sweep (proxy warp, L = 5)</h2><table><tr><th>quality<th>MB<th>ratio"
    << "<th>mean PSNR<th>min PSNR</tr>";
  for (const Row& r : sweep) {
    h << "<tr><td>" << r.quality << "<td>" << Fmt("%.2f", r.s.file_bytes / 1e6) << "<td>"
      << Fmt("%.1f", r.s.ratio()) << ":1<td>" << Fmt("%.2f", r.s.mean_psnr) << "<td>"
      << Fmt("%.2f", r.s.min_psnr) << "</tr>";
  }
  h << "</table>";
  if (!jc.empty()) {
    h << "<h2>Residual codec (first " << codec_images << " images)</h2><table><tr><th>codec"
      << "<th>quality<th>MB<th>mean PSNR<th>ms / image</tr>";
    for (const auto& x : jc) {
      h << "<tr><td>" << x["codec"].get<std::string>() << "<td>" << x["quality"].get<int>()
        << "<td>" << Fmt("%.2f", x["bytes"].get<double>() / 1e6) << "<td>"
        << Fmt("%.2f", x["mean_psnr"].get<double>()) << "<td>"
        << Fmt("%.0f", x["ms_per_image"].get<double>()) << "</tr>";
    }
    h << "</table>";
  }
  std::ofstream(fs::path(out) / "sea_compression_bench.html") << h.str();
  std::printf("wrote %s/sea_compression_bench.json and .html\n", out.c_str());
  return 0;
}
