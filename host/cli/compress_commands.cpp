// `soi compress RUN -o SEA.soi`: a capture run into the sea-of-images multiresolution tree
// (docs/compression.md); `soi sea info|check SEA.soi`: print and verify a container.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>

#include "commands.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/common/run/run.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/export/export.hpp"
#include "soi/host/sea/sea.hpp"
#include "soi/host/serve/publish.hpp"
#include "truth_log.hpp"

namespace soi::cli {
namespace {

namespace fs = std::filesystem;

// A run directory (soi-sim-capture's RUN, holding dataset/) or the dataset directory itself.
fs::path DatasetDir(const std::string& run) {
  fs::path p(run);
  if (!fs::exists(p / "metadata.json") && fs::exists(p / "dataset" / "metadata.json"))
    return p / "dataset";
  return p;
}

struct CompressArgs {
  std::string run, out, poses, truth, scene, priority = "distance", codec = "jxl",
                                             predictor = "auto", json;
  int levels = 5, quality = 85, threads = 2, limit = 0, width = 0;
  bool optimize = false;
  // Work units (soi batch compress): count the groups, encode a range of them to a part, or
  // assemble the container from parts.
  bool count_groups = false;
  std::string groups, part;
  std::vector<std::string> from_parts;
};

void RunCompress(const CompressArgs& a) {
  const char* cmd = "compress";
  const fs::path dir = DatasetDir(a.run);
  auto opened = run::OpenRun(dir, {a.poses, 1});
  if (!opened.ok()) Fail(cmd, kExitCannotOpen, opened.status().ToString());
  const dataset::DatasetReader& r = *opened->reader;
  std::vector<run::FramePose>& poses = opened->poses;
  if (!a.truth.empty()) {
    // The truth log's planar pose at each frame's capture time (height and tilt as recorded).
    auto truth = ReadTruthLog(a.truth);
    if (!truth.ok()) Fail(cmd, kExitCannotOpen, truth.status().ToString());
    for (run::FramePose& fp : poses) {
      const TruthSample s =
          TruthAt(*truth, static_cast<double>(r.record(fp.index).capture_time_ns) * 1e-9);
      const geom::Vec3d t(s.x, s.y, fp.T_world_camera.translation().z());
      const geom::SE3d::Quat q(Eigen::AngleAxisd(s.yaw, Eigen::Vector3d::UnitZ()));
      fp.T_world_camera = geom::SE3d(q, t);
    }
  }
  if (a.limit > 0 && static_cast<std::size_t>(a.limit) < poses.size())
    poses.resize(static_cast<std::size_t>(a.limit));
  if (poses.empty()) {
    Fail(cmd, kExitCannotOpen,
         dir.string() + ": no frames with a pose (" + std::to_string(opened->frames_without_pose) +
             " flagged without one)");
  }
  if (opened->frames_without_pose > 0) {
    std::fprintf(stderr, "compress: %zu frames without a live pose (no fix) left out\n",
                 opened->frames_without_pose);
  }

  sea::CompressInput in;
  in.camera = opened->spec;
  // --width: the sea stores the frames resampled (area average) to that width, the camera with
  // them; what the paper's image sizes of one capture are.
  const int width = a.width > 0 ? a.width : opened->spec.width;
  const std::int64_t scaled_height = static_cast<std::int64_t>(opened->spec.height) * width;
  if (width > opened->spec.width || scaled_height % opened->spec.width != 0) {
    Fail(cmd, kExitUsage,
         "--width " + std::to_string(width) + ": expected at most the frames' width " +
             std::to_string(opened->spec.width) + " and a height of " +
             std::to_string(opened->spec.height) + " x " + std::to_string(width) + " / " +
             std::to_string(opened->spec.width) + " in whole pixels");
  }
  if (width != opened->spec.width) {
    auto resized = camera::ResizedCameraSpec(opened->spec, width,
                                             static_cast<int>(scaled_height / opened->spec.width));
    if (!resized.ok()) Fail(cmd, kExitUsage, "--width: " + resized.status().message());
    in.camera = *resized;
  }
  for (const run::FramePose& fp : poses) {
    in.poses.push_back(fp.T_world_camera);
    in.frame_numbers.push_back(fp.frame_number);
  }
  in.load = [&r, &poses, size = cv::Size(in.camera.width, in.camera.height)](
                std::size_t i) -> Result<image::Image> {
    SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> bytes, r.ReadFrame(poses[i].index));
    image::JpegDecodeOptions jo;
    jo.output = image::JpegDecodeOptions::Output::kRgb8;
    SOI_ASSIGN_OR_RETURN(image::Image img, image::DecodeJpeg(bytes, jo));
    if (img.width() == size.width && img.height() == size.height) return img;
    cv::Mat small;
    cv::resize(img.AsMat(), small, size, 0, 0, cv::INTER_AREA);
    return image::Image::Adopt(std::move(small));
  };
  std::string scene_file = a.scene;
  if (scene_file.empty() && r.metadata().floor_plan.is_object())
    scene_file = r.metadata().floor_plan.value("scene_file", "");
  if (!scene_file.empty()) {
    auto scene = scene::LoadScene(scene_file);
    if (!scene.ok()) Fail(cmd, kExitCannotOpen, scene.status().ToString());
    in.proxy = scene->proxy;
  }
  in.source = {{"dataset", fs::absolute(dir).string()},
               {"poses", !a.truth.empty()  ? "truth log"
                         : a.poses.empty() ? "live"
                                           : "bundle"},
               {"scene_file", scene_file}};

  sea::CompressOptions o;
  o.tree.levels_per_reference = a.levels;
  o.tree.priority = a.priority == "energy" ? sea::CollapsePriority::kResidualEnergy
                                           : sea::CollapsePriority::kInverseDistance;
  auto codec = sea::ParseCodec(a.codec);
  if (!codec.ok()) Fail(cmd, kExitUsage, codec.status().message());
  o.codec.codec = *codec;
  o.codec.quality = a.quality;
  o.optimize = a.optimize;
  o.threads = a.threads;
  if (a.predictor == "differencing") {
    o.predictor = sea::PredictorKind::kDifferencing;
  } else if (a.predictor == "proxy-warp") {
    o.predictor = sea::PredictorKind::kProxyWarp;
  } else {
    o.predictor = sea::ProxyWarpAvailable() && in.proxy ? sea::PredictorKind::kProxyWarp
                                                        : sea::PredictorKind::kDifferencing;
  }
  if (a.count_groups) {
    auto groups = sea::CountReferenceGroups(in, o);
    if (!groups.ok()) Fail(cmd, kExitCannotOpen, groups.status().ToString());
    std::printf("%zu\n", *groups);
    return;
  }
  if (!a.part.empty()) {
    o.part_out = a.part;
    if (a.groups.empty()) Fail(cmd, kExitUsage, "--part needs --groups BEGIN:END");
    // The group count is the tree's, known only once it is planned: an open end is "to the last".
    const std::size_t open_end = std::numeric_limits<std::size_t>::max();
    const auto [begin, end] = ParseIndexRange(cmd, "--groups", a.groups, open_end);
    o.group_begin = begin;
    o.group_end = end == open_end ? 0 : end;
  }
  o.from_parts.assign(a.from_parts.begin(), a.from_parts.end());
  ProgressOptions po;
  po.unit = "images";
  ProgressReporter progress("compress", static_cast<std::int64_t>(poses.size()),
                            ProgressOutput::Stderr(), SteadyClock::Instance(), po);
  auto sum = sea::Compress(in, o, a.out, &progress);
  progress.Finish();
  if (!sum.ok()) {
    Fail(cmd, sum.status().code() == StatusCode::kIoError ? kExitOutputError : kExitCannotOpen,
         sum.status().ToString());
  }
  if (!a.part.empty()) {
    std::printf("%s: groups %s (%zu references, %zu residuals) -> %s\n", a.run.c_str(),
                a.groups.c_str(), sum->references, sum->residuals, a.part.c_str());
    return;
  }
  std::uint64_t jpeg_bytes = 0;
  for (const run::FramePose& fp : poses) jpeg_bytes += r.record(fp.index).frame_length;
  const sea::CompressSummary& s = *sum;
  std::printf("%s: %zu images -> %s\n", a.run.c_str(), s.images, a.out.c_str());
  std::printf("  tree: %zu nodes, depth %d, %zu references, %zu residuals, %zu placeholders\n",
              s.nodes, s.depth, s.references, s.residuals, s.placeholders);
  std::printf("  predictor %s, codec %s q%d, L = %d, priority %s%s\n", s.predictor.c_str(),
              s.codec.c_str(), a.quality, a.levels, a.priority.c_str(),
              a.optimize ? ", optimised offsets" : "");
  std::printf("  size %.2f MB (references %.2f MB, residuals %.2f MB); raw RGB %.1f MB\n",
              s.file_bytes / 1e6, s.reference_bytes / 1e6, s.residual_bytes / 1e6,
              s.raw_bytes / 1e6);
  std::printf(
      "  ratio %.1f:1 against raw RGB, %.2fx against the captured JPEG frames (%.2f MB at %dx%d)\n",
      s.ratio(), s.file_bytes ? static_cast<double>(jpeg_bytes) / s.file_bytes : 0.0,
      jpeg_bytes / 1e6, opened->spec.width, opened->spec.height);
  std::printf("  PSNR against the captured frames: mean %.2f dB, min %.2f dB\n", s.mean_psnr,
              s.min_psnr);
  if (s.mean_energy_before > 0) {
    std::printf("  residual energy: %.1f before, %.1f after the offset search\n",
                s.mean_energy_before, s.mean_energy_after);
  }
  std::printf("  time %.1f s (tree %.2f s), %.1f ms per image\n", s.seconds_total, s.seconds_tree,
              1e3 * s.seconds_total / static_cast<double>(s.images));
  for (const std::string& note : s.notes) std::printf("  note: %s\n", note.c_str());
  if (!a.json.empty()) {
    nlohmann::json j = {{"images", s.images},
                        {"frames_without_pose", opened->frames_without_pose},
                        {"width", in.camera.width},
                        {"height", in.camera.height},
                        {"nodes", s.nodes},
                        {"depth", s.depth},
                        {"references", s.references},
                        {"residuals", s.residuals},
                        {"placeholders", s.placeholders},
                        {"file_bytes", s.file_bytes},
                        {"reference_bytes", s.reference_bytes},
                        {"residual_bytes", s.residual_bytes},
                        {"raw_bytes", s.raw_bytes},
                        {"jpeg_bytes", jpeg_bytes},
                        {"ratio", s.ratio()},
                        {"mean_psnr", s.mean_psnr},
                        {"min_psnr", s.min_psnr},
                        {"seconds", s.seconds_total},
                        {"predictor", s.predictor},
                        {"codec", s.codec},
                        {"quality", a.quality},
                        {"levels_per_reference", a.levels},
                        {"priority", a.priority},
                        {"optimize", a.optimize},
                        {"notes", s.notes}};
    std::ofstream f(a.json);
    f << j.dump(2) << "\n";
    if (!f) Fail(cmd, kExitOutputError, "cannot write " + a.json);
  }
}

// A container file, a published directory or a URL of either (host/serve).
std::unique_ptr<sea::SeaFile> OpenContainer(const char* cmd, const std::string& location) {
  auto where = serve::OpenSeaLocation(location);
  auto file = where.ok() ? sea::SeaFile::Open(where->source)
                         : Result<std::unique_ptr<sea::SeaFile>>(where.status());
  if (!file.ok()) {
    Fail(cmd, file.status().code() == StatusCode::kCorrupt ? kExitCorrupt : kExitCannotOpen,
         file.status().ToString());
  }
  return std::move(*file);
}

// The blobs' bytes split by where their viewpoints stand: in each of the scene's dense_capture
// areas and elsewhere, with the compression ratio of each part against raw RGB of its images.
nlohmann::json BytesByArea(const sea::SeaDirectory& d, const scene::Scene& sc) {
  const double raw_per_image = 3.0 * d.header().width * d.header().height;
  struct Part {
    std::set<std::uint32_t> images;
    std::uint64_t bytes = 0;
  };
  std::vector<Part> parts(sc.dense_capture.size() + 1);  // the last: elsewhere
  for (const sea::SeaNode& n : d.nodes()) {
    const std::size_t k =
        scene::DenseCaptureAreaAt(sc.dense_capture, n.T_world_camera.translation().head<2>());
    parts[k].images.insert(n.tree.image);
    if (n.blob >= 0) parts[k].bytes += d.blobs()[static_cast<std::size_t>(n.blob)].size;
  }
  auto to_json = [&](const std::string& name, const Part& p) {
    const double raw = raw_per_image * static_cast<double>(p.images.size());
    return nlohmann::json{{"name", name},
                          {"images", p.images.size()},
                          {"bytes", p.bytes},
                          {"ratio", p.bytes > 0 ? raw / static_cast<double>(p.bytes) : 0.0}};
  };
  nlohmann::json j = {{"scene", sc.name}, {"areas", nlohmann::json::array()}};
  for (std::size_t k = 0; k < sc.dense_capture.size(); ++k)
    j["areas"].push_back(to_json(sc.dense_capture[k].name, parts[k]));
  j["elsewhere"] = to_json("elsewhere", parts.back());
  return j;
}

void RunInfo(const std::string& path, const std::string& areas, const std::string& json) {
  const auto file = OpenContainer("sea info", path);
  const sea::SeaDirectory& d = file->directory();
  const sea::SeaHeader& h = d.header();
  std::size_t kinds[3] = {0, 0, 0};
  std::uint64_t bytes[3] = {0, 0, 0};
  int depth = 0;
  for (const sea::SeaNode& n : d.nodes()) {
    const auto k = static_cast<std::size_t>(n.tree.kind);
    ++kinds[k];
    if (n.blob >= 0) bytes[k] += d.blobs()[static_cast<std::size_t>(n.blob)].size;
    depth = std::max(depth, static_cast<int>(n.tree.level));
  }
  std::printf("%s: sea-of-images container, format version %u\n", path.c_str(), h.format_version);
  std::printf("  images %zu of %ux%u, %u nodes (depth %d), %u blobs\n", d.image_count(), h.width,
              h.height, h.node_count, depth, h.blob_count);
  std::printf("  references %zu (%.2f MB), residuals %zu (%.2f MB), placeholders %zu\n", kinds[0],
              bytes[0] / 1e6, kinds[1], bytes[1] / 1e6, kinds[2]);
  std::printf("  codec %s, predictor %s, L = %u, root node %d\n", sea::CodecName(h.codec),
              sea::PredictorKindName(h.predictor), h.levels_per_reference, h.root);
  const auto& m = d.metadata();
  std::printf("  priority %s, optimize %s, source %s\n", m.value("priority", "?").c_str(),
              m.value("optimize", false) ? "yes" : "no",
              m.contains("source") ? m["source"].value("dataset", "?").c_str() : "?");
  if (areas.empty()) return;
  Result<scene::Scene> sc = scene::LoadScene(areas);
  if (!sc.ok()) Fail("sea info", kExitCannotOpen, "--areas: " + sc.status().ToString());
  const nlohmann::json by_area = BytesByArea(d, *sc);
  if (!json.empty()) {
    std::ofstream f(json);
    f << by_area.dump(2) << "\n";
    if (!f) Fail("sea info", kExitCannotOpen, "--json: cannot write " + json);
  }
  std::vector<nlohmann::json> rows(by_area["areas"].begin(), by_area["areas"].end());
  rows.push_back(by_area["elsewhere"]);
  for (const nlohmann::json& r : rows) {
    std::printf("  %s: %zu images, %.2f MB of blobs, %.1f:1 against raw RGB\n",
                r["name"].get<std::string>().c_str(), r["images"].get<std::size_t>(),
                r["bytes"].get<double>() / 1e6, r["ratio"].get<double>());
  }
}

void RunCheck(const std::string& path, const std::string& against) {
  const char* cmd = "sea check";
  const auto file = OpenContainer(cmd, path);
  const sea::SeaFile& f = *file;
  const sea::SeaDirectory& d = f.directory();
  auto dec = sea::SeaDecoder::Create(d);
  if (!dec.ok()) Fail(cmd, kExitCorrupt, dec.status().ToString());
  std::unique_ptr<dataset::DatasetReader> reader;
  std::map<std::uint64_t, std::size_t> by_frame;
  if (!against.empty()) {
    auto rr = dataset::DatasetReader::Open(DatasetDir(against));
    if (!rr.ok()) Fail(cmd, kExitCannotOpen, rr.status().ToString());
    reader = std::move(*rr);
    for (std::size_t k = 0; k < reader->frame_count(); ++k)
      by_frame[reader->record(k).frame_number] = k;
  }
  const image::Image mask = sea::ValidMask((*dec)->camera());
  image::PsnrOptions po;
  po.mask = mask;
  ProgressReporter progress("check", static_cast<std::int64_t>(d.image_count()));
  double psnr_sum = 0, psnr_min = INFINITY;
  std::size_t compared = 0;
  auto fetch = [&f](std::int32_t b) { return f.ReadBlob(b); };
  for (std::uint32_t i = 0; i < d.image_count(); ++i) {
    const std::int32_t node = d.OwnerOfImage(i);
    auto img = (*dec)->DecodeNode(node, fetch);
    if (!img.ok()) Fail(cmd, kExitCorrupt, img.status().ToString());
    if (reader) {
      const auto it = by_frame.find(d.node(node).frame_number);
      if (it == by_frame.end()) {
        Fail(cmd, kExitCannotOpen,
             "frame " + std::to_string(d.node(node).frame_number) + " of node " +
                 std::to_string(node) + " is not in " + against);
      }
      auto bytes = reader->ReadFrame(it->second);
      if (!bytes.ok()) Fail(cmd, kExitCannotOpen, bytes.status().ToString());
      image::JpegDecodeOptions jo;
      jo.output = image::JpegDecodeOptions::Output::kRgb8;
      auto orig = image::DecodeJpeg(*bytes, jo);
      if (!orig.ok()) Fail(cmd, kExitCannotOpen, orig.status().ToString());
      auto p = image::ComputePsnr(*img, *orig, po);
      if (!p.ok()) Fail(cmd, kExitCannotOpen, p.status().ToString());
      psnr_sum += p->psnr;
      psnr_min = std::min(psnr_min, p->psnr);
      ++compared;
    }
    progress.Add();
  }
  progress.Finish();
  std::printf("%s: ok: %zu images decode, every blob and record checks\n", path.c_str(),
              d.image_count());
  if (compared) {
    std::printf("  PSNR against %s: mean %.2f dB, min %.2f dB over %zu images\n", against.c_str(),
                psnr_sum / static_cast<double>(compared), psnr_min, compared);
  }
}

}  // namespace

void RegisterCompressCommands(CLI::App& app) {
  auto a = std::make_shared<CompressArgs>();
  CLI::App* c = app.add_subcommand("compress", "Compress a capture run into a sea-of-images tree");
  c->add_option("run", a->run, "Run directory (holding dataset/) or capture dataset")->required();
  c->add_option("-o,--out", a->out, "Output container (.soi)")->required();
  auto* poses =
      c->add_option("--poses", a->poses, "bundle.json of `soi bundle` (default: live poses)");
  c->add_option("--width", a->width,
                "store the images resampled to this width (the height in proportion; default: "
                "the frames' size)")
      ->check(CLI::PositiveNumber);
  c->add_option("--truth-log", a->truth, "poses from a soi-sim truth log (CSV)")->excludes(poses);
  c->add_option("--levels-per-reference", a->levels, "L: reference images every L levels")
      ->check(CLI::Range(1, 1000));
  c->add_option("--priority", a->priority, "edge-collapse priority")
      ->check(CLI::IsMember({"distance", "energy"}));
  c->add_flag("--optimize", a->optimize, "search proxy offsets per residual");
  c->add_option("--quality", a->quality, "codec quality 1..100")->check(CLI::Range(1, 100));
  c->add_option("--codec", a->codec, "image codec (jxl: half the size of jpeg at equal PSNR)")
      ->check(CLI::IsMember({"jpeg", "jxl"}));
  c->add_option("--predictor", a->predictor, "residual predictor")
      ->check(CLI::IsMember({"auto", "differencing", "proxy-warp"}));
  c->add_option("--scene", a->scene, "scene file for the proxy (default: the dataset's)");
  c->add_option("--threads", a->threads, "worker threads")->check(CLI::Range(1, 256));
  c->add_option("--limit", a->limit, "only the first N frames")->check(CLI::NonNegativeNumber);
  c->add_option("--json", a->json, "write the summary as JSON");
  c->add_flag("--count-groups", a->count_groups,
              "print the tree's number of reference groups and stop (soi batch compress)");
  c->add_option("--groups", a->groups,
                "BEGIN:END: with --part, encode only these reference groups (one work unit)");
  c->add_option("--part", a->part, "write --groups to this part file instead of the container");
  c->add_option("--from-parts", a->from_parts,
                "assemble the container from these part files instead of encoding")
      ->excludes("--part");
  c->callback([a] { RunCompress(*a); });

  CLI::App* s = app.add_subcommand("sea", "Inspect, publish and serve sea-of-images containers");
  s->require_subcommand(1);
  auto path = std::make_shared<std::string>();
  auto against = std::make_shared<std::string>();
  CLI::App* info = s->add_subcommand("info", "Print a container's header and tree");
  info->add_option("container", *path, "container (.soi), published sea or its URL")->required();
  auto areas = std::make_shared<std::string>();
  auto info_json = std::make_shared<std::string>();
  info->add_option("--areas", *areas,
                   "a scene file: the blobs' bytes and compression ratio in each of its "
                   "dense_capture areas and elsewhere");
  info->add_option("--json", *info_json, "with --areas: write the split as JSON to this file")
      ->needs("--areas");
  info->callback([path, areas, info_json] { RunInfo(*path, *areas, *info_json); });
  CLI::App* check = s->add_subcommand("check", "Verify every record and blob; decode every image");
  check->add_option("container", *path, "container (.soi), published sea or its URL")->required();
  check->add_option("--against", *against, "compare with the captured frames of this run (PSNR)");
  check->callback([path, against] { RunCheck(*path, *against); });
}

}  // namespace soi::cli
