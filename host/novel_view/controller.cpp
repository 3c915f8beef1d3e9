// RunRender: the path's viewpoints, each frame rendered (through the prefetcher's cut for a
// container), written and, with a true-image source, scored; then index.html and frames.json.
#include "soi/host/novel_view/controller.hpp"

#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "soi/common/core/clock.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/scene/find.hpp"
#include "soi/host/features/features_file.hpp"
#include "soi/host/prefetch/prefetch_source.hpp"
#include "soi/host/render/path_file.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/render/views.hpp"
#include "soi/host/report/html.hpp"
#include "soi/host/serve/publish.hpp"

namespace soi::novel_view {
namespace {

namespace fs = std::filesystem;

// The mean distance from p to the images of a simplex: the paper's measure of how far the images
// a frame is made from are (Table 3 compares it for the cut and for every captured image).
double TrioDistance(const geom::Vec2d& p, const std::unordered_map<std::uint64_t, geom::Vec2d>& at,
                    const nav::SampleId* ids, int n) {
  double sum = 0;
  int used = 0;
  for (int k = 0; k < n; ++k) {
    auto it = at.find(static_cast<std::uint64_t>(ids[k]));
    if (it == at.end()) continue;
    sum += (it->second - p).norm();
    ++used;
  }
  return used > 0 ? sum / used : 0.0;
}

// PSNR over the pixels the true image sees (the black outside the mirror's circle would
// otherwise count as perfect agreement). +inf for identical pixels.
double MaskedPsnr(const image::Image& a, const TrueImage& truth) {
  double se = 0;
  std::size_t n = 0;
  for (int y = 0; y < a.height(); ++y) {
    const std::uint8_t* pa = a.row(y);
    const std::uint8_t* pb = truth.rgb.row(y);
    for (int x = 0; x < a.width(); ++x) {
      if (!truth.Seen(x, y)) continue;
      for (int c = 0; c < 3; ++c) {
        const double d = static_cast<double>(pa[3 * x + c]) - pb[3 * x + c];
        se += d * d;
      }
      n += 3;
    }
  }
  if (n == 0) return 0;
  return se == 0 ? std::numeric_limits<double>::infinity()
                 : 10 * std::log10(255.0 * 255.0 / (se / static_cast<double>(n)));
}

// The viewer's path: points on the capture plane (with a view each when the file gives one) and
// the scene it came from, if any.
struct PathInput {
  std::vector<render::PathPoint> points;
  std::optional<scene::Scene> scene;
};

// A scene name that is found nowhere fails, naming where it was looked for; a file that does not
// exist is nullopt (the caller says what it expected).
Result<std::optional<scene::Scene>> LoadSceneArg(const std::string& name_or_file) {
  auto p = scene::FindScene(name_or_file);
  if (!p.ok()) return NotFound(p.status().message());
  if (!fs::exists(*p)) return std::optional<scene::Scene>();
  auto s = scene::LoadScene(*p);
  if (!s.ok()) return IoError(s.status().ToString());
  return std::optional<scene::Scene>(std::move(*s));
}

// A path file (render/path_file.hpp: CSV x,y or a recorded walk, YAML points or walk_path), or a
// scene (name or file) with a walk_path.
Result<PathInput> LoadPath(const std::string& arg) {
  PathInput in;
  const fs::path p = arg;
  const std::string ext = p.extension().string();
  bool scene_file = false;
  if (fs::exists(p) && (ext == ".yaml" || ext == ".yml")) {
    try {
      scene_file = static_cast<bool>(YAML::LoadFile(arg)["rooms"]);
    } catch (const YAML::Exception& e) {
      return IoError(arg + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
    }
  }
  if (ext == ".csv" || ((ext == ".yaml" || ext == ".yml") && fs::exists(p) && !scene_file)) {
    auto file = render::ReadPathFile(p);
    if (!file.ok()) return IoError(file.status().ToString());
    in.points = std::move(file->points);
  } else {
    SOI_ASSIGN_OR_RETURN(in.scene, LoadSceneArg(arg));
    if (!in.scene) return NotFound(arg + ": no such scene or path file");
    if (!in.scene->walk_path) return IoError(arg + ": the scene has no walk_path");
    for (const geom::Vec2d& q : in.scene->walk_path->points) {
      if (!q.allFinite()) return IoError(arg + ": walk_path: a point is not finite");
      render::PathPoint pp;
      pp.x = q.x();
      pp.y = q.y();
      in.points.push_back(pp);
    }
  }
  if (in.points.empty()) return IoError(arg + ": the path has no points");
  return in;
}

// The image source of a capture dataset, its poses live, a bundle's or the truth's.
// The dataset's frames with their poses (live or bundle; the truth's with `true_pose`), only
// those of `only` when given (a features file's images: every method then renders from the same
// images).
Result<std::unique_ptr<render::ImageSource>> OpenSource(
    const RenderRunOptions& o, const std::unordered_set<nav::SampleId>* only) {
  render::DatasetPoses poses;
  if (!o.poses.empty()) {
    poses.kind = render::DatasetPoses::Kind::kBundle;
    poses.bundle_json = o.poses;
  }
  auto src = render::DatasetSource::Open(o.input, poses);
  if (!src.ok()) return IoError(src.status().ToString());
  if (!o.true_pose && only == nullptr) return std::unique_ptr<render::ImageSource>(std::move(*src));
  render::DatasetPoses given;
  given.kind = render::DatasetPoses::Kind::kGiven;
  for (const render::SourceNode& n : (*src)->nodes()) {
    if (only != nullptr && only->count(n.id) == 0) continue;
    geom::SE3d T = n.T_world_camera;
    if (o.true_pose) {
      // The truth's planar pose at the frame's capture time (height as recorded).
      const auto& rec = (*src)->reader().record(static_cast<std::size_t>(n.id));
      const TruePose s = o.true_pose(static_cast<double>(rec.capture_time_ns) * 1e-9);
      T = geom::SE3d(geom::SE3d::Quat(Eigen::AngleAxisd(s.yaw, Eigen::Vector3d::UnitZ())),
                     {s.x, s.y, n.T_world_camera.translation().z()});
    }
    given.given[static_cast<std::size_t>(n.id)] = T;
  }
  if (given.given.empty()) {
    return InvalidArgument(o.features + ": none of its images is a frame of " + o.input +
                           " with a pose");
  }
  auto reopened = render::DatasetSource::Open(o.input, given);
  if (!reopened.ok()) return IoError(reopened.status().ToString());
  return std::unique_ptr<render::ImageSource>(std::move(*reopened));
}

Result<render::ViewSpec> ParseView(const RenderRunOptions& o) {
  render::ViewSpec spec;
  if (o.view == "omni") {
    spec.kind = render::ViewKind::kOmni;
  } else if (o.view == "cylindrical") {
    spec.kind = render::ViewKind::kCylindrical;
  } else if (o.view == "planar") {
    spec.kind = render::ViewKind::kPlanar;
  } else {
    return InvalidArgument("view: " + o.view + ": expected omni, cylindrical or planar");
  }
  if (std::sscanf(o.size.c_str(), "%dx%d", &spec.width, &spec.height) != 2)
    return InvalidArgument("size: " + o.size + ": expected WxH, e.g. 512x512");
  spec.fov_deg = o.fov_deg;
  spec.pitch_deg = o.pitch_deg;
  return spec;
}

struct Viewpoint {
  geom::Vec2d p;
  double yaw;                       // radians
  std::optional<double> pitch_deg;  // the file's, else the options'
  std::optional<double> fov_deg;    // the file's, else the options'
};

// A recorded walk gives one frame per sample, looking where it looked; otherwise a viewpoint
// every step along each segment, facing along it.
std::vector<Viewpoint> Viewpoints(const std::vector<render::PathPoint>& points, double step) {
  std::vector<Viewpoint> views;
  bool has_views = !points.empty();
  for (const render::PathPoint& q : points) has_views = has_views && q.yaw_deg.has_value();
  if (has_views) {
    for (const render::PathPoint& q : points)
      views.push_back({{q.x, q.y}, *q.yaw_deg * M_PI / 180.0, q.pitch_deg, q.fov_deg});
    return views;
  }
  for (std::size_t k = 0; k + 1 < points.size(); ++k) {
    const geom::Vec2d p0(points[k].x, points[k].y);
    const geom::Vec2d d = geom::Vec2d(points[k + 1].x, points[k + 1].y) - p0;
    const double len = d.norm();
    if (len <= 0) continue;
    const double yaw = std::atan2(d.y(), d.x());
    for (double s = 0; s < len; s += step) views.push_back({p0 + d * (s / len), yaw, {}, {}});
  }
  if (points.size() == 1 || views.empty())
    views.push_back({{points.back().x, points.back().y}, 0, {}, {}});
  return views;
}

double Mean(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  return v.empty() ? 0.0 : m / static_cast<double>(v.size());
}

}  // namespace

Status RenderRunOptions::Validate() const {
  if (input.empty())
    return InvalidArgument("input: expected a container (.soi) or a capture dataset directory");
  if (path.empty()) return InvalidArgument("path: expected a scene or a path file");
  if (out.empty()) return InvalidArgument("out: expected an output directory");
  if (auto m = render::ParseMethod(method); !m.ok())
    return InvalidArgument("method: " + m.status().message());
  SOI_RETURN_IF_ERROR(ParseView(*this).status());
  if (!(step_m > 0)) return InvalidArgument("step_m: expected a positive distance in metres");
  if (threads < 1 || threads > 256)
    return InvalidArgument("threads: " + std::to_string(threads) + " is not in [1, 256]");
  if (!(budget_mb > 0)) return InvalidArgument("budget_mb: expected a positive size in MB");
  if (!(reader_mb_s > 0))
    return InvalidArgument("reader_mb_s: expected a positive bandwidth in MB/s");
  if (!(speed_m_s > 0)) return InvalidArgument("speed_m_s: expected a positive speed in m/s");
  if (!poses.empty() && true_pose)
    return InvalidArgument("poses: give a bundle's poses or the true poses (true_pose), not both");
  return Status::Ok();
}

Result<RenderRunSummary> RunRender(const RenderRunOptions& o) {
  SOI_RETURN_IF_ERROR(o.Validate());
  const render::Method method = *render::ParseMethod(o.method);
  const render::ViewSpec spec = *ParseView(o);

  SOI_ASSIGN_OR_RETURN(PathInput path, LoadPath(o.path));
  if (!o.scene.empty()) {
    SOI_ASSIGN_OR_RETURN(path.scene, LoadSceneArg(o.scene));
    if (!path.scene) return NotFound(o.scene + ": no such scene");
  }
  // The images: a container through the prefetcher's cut, or a capture dataset directly.
  const bool sea_input = serve::IsSeaLocation(o.input);
  // A features file (soi features) of the dataset: the feature warp's features, and the images
  // every method renders from (those the features were found in).
  std::optional<features::FeaturesFile> feature_file;
  std::unordered_set<nav::SampleId> feature_images;
  if (method == render::Method::kFeature && o.features.empty()) {
    return InvalidArgument("method: feature needs features (soi features)");
  }
  if (!o.features.empty()) {
    if (sea_input) {
      return InvalidArgument("features: " + o.features + " belongs to a capture dataset; " +
                             o.input + " is a container (the container does not carry features)");
    }
    auto f = features::ReadFeatures(o.features);
    if (!f.ok()) return Status(f.status().code(), f.status().message());
    for (const features::FeaturesFile::Image& im : f->images) feature_images.insert(im.id);
    feature_file = std::move(*f);
  }
  std::unique_ptr<prefetch::PrefetchedSea> sea;
  std::unique_ptr<render::ImageSource> source;
  if (sea_input) {
    if (!o.poses.empty() || o.true_pose)
      return InvalidArgument("poses and true_pose apply to a capture dataset; " + o.input +
                             " carries its own poses");
    prefetch::PrefetchedSeaOptions po;
    po.prefetcher.cut.budget_mb = o.budget_mb;
    auto where = serve::OpenSeaLocation(o.input);
    if (!where.ok()) return IoError(where.status().ToString());
    // Over HTTP the network paces the reads; a disk is modelled at the option's bandwidth.
    po.bytes_per_second = where->remote ? 0 : o.reader_mb_s * 1e6;
    auto opened = prefetch::PrefetchedSea::Open(where->source, po);
    if (!opened.ok()) return IoError(opened.status().ToString());
    sea = std::move(*opened);
  } else {
    SOI_ASSIGN_OR_RETURN(source, OpenSource(o, feature_file ? &feature_images : nullptr));
  }
  const camera::CameraModel& capture_camera = sea ? sea->camera() : source->camera();
  const std::vector<render::SourceNode>& capture_nodes = sea ? sea->all_nodes() : source->nodes();
  auto view_cam = render::MakeViewCamera(spec, capture_camera);
  if (!view_cam.ok()) return InvalidArgument(view_cam.status().ToString());

  std::optional<render::ProxyGeometry> proxy;
  if (path.scene && path.scene->proxy) {
    auto p = render::ProxyGeometry::Build(*path.scene->proxy);
    if (!p.ok()) return IoError(path.scene->name + ": " + p.status().ToString());
    proxy = std::move(*p);
  }
  if (method == render::Method::kProxy && !proxy)
    return InvalidArgument(
        "method: proxy needs a scene with a proxy (a scene as the path, or scene)");
  std::optional<render::FeatureMesh> features;
  if (feature_file && method == render::Method::kFeature) {
    features = render::FeatureMesh::From(feature_file->set);
  }
  render::RendererOptions ro;
  ro.threads = o.threads;
  std::unique_ptr<render::NovelViewRenderer> direct;
  std::unique_ptr<prefetch::CutRenderer> through_cut;
  if (sea) {
    prefetch::CutRendererOptions co;
    co.renderer = ro;
    // Offline: every frame from the cut that has caught up with it; in real time the frame uses
    // whatever the cut holds when its time comes.
    co.wait_idle_s = o.real_time ? 0 : 10;
    auto r = prefetch::CutRenderer::Create(*sea, proxy ? &*proxy : nullptr, co);
    if (!r.ok()) return InvalidArgument(r.status().ToString());
    through_cut = std::move(*r);
  } else {
    auto r = render::NovelViewRenderer::Create(*source, proxy ? &*proxy : nullptr, ro,
                                               features ? &*features : nullptr);
    if (!r.ok()) return InvalidArgument(r.status().ToString());
    direct = std::move(*r);
  }
  TrueImageFn true_image;
  if (o.true_images) {
    if (!path.scene)
      return InvalidArgument("true_images: needs the scene (a scene as the path, or scene)");
    auto t = o.true_images(*path.scene);
    if (!t.ok()) return IoError(t.status().ToString());
    true_image = std::move(*t);
  }

  // Eye height: the captures' mean.
  double height = 0;
  for (const render::SourceNode& n : capture_nodes) height += n.T_world_camera.translation().z();
  height /= static_cast<double>(capture_nodes.size());
  const std::vector<Viewpoint> views = Viewpoints(path.points, o.step_m);

  fs::create_directories(o.out);
  ProgressReporter progress("render", static_cast<std::int64_t>(views.size()), o.progress,
                            SteadyClock::Instance(), {.unit = "frames"});
  RenderRunSummary sum;
  sum.frames = views.size();
  sum.through_cut = static_cast<bool>(through_cut);
  sum.scored = static_cast<bool>(true_image);
  // The page of every frame (and its true image), written when the last frame is.
  std::ostringstream along;
  along << views.size() << " frames every " << o.step_m << " m along " << o.path;
  std::string html = "<p>" + report::HtmlEscape(along.str()) + "</p>\n";
  image::Image frame;
  double current_fov = spec.fov_deg;
  nlohmann::json frames_json = nlohmann::json::array();
  std::vector<double> psnrs, ssims, psnrs_world;
  // Every captured image, for the distance to the images a frame could have used at best.
  nav::Delaunay2 all_captures;
  std::unordered_map<std::uint64_t, geom::Vec2d> capture_at;
  {
    std::vector<nav::Sample2> samples;
    for (const render::SourceNode& n : capture_nodes) {
      samples.push_back({n.id, n.plane_position});
      capture_at[static_cast<std::uint64_t>(n.id)] = n.plane_position;
    }
    all_captures.insert(samples);
  }
  nav::Locator2 all_locator(all_captures);
  double sum_used = 0, sum_best = 0, render_s = 0, walked_m = 0;
  // Real time: frame k is due step/speed seconds after frame k - 1, as for a viewer walking.
  const auto walk_start = std::chrono::steady_clock::now();
  const double frame_s = o.step_m / o.speed_m_s;
  for (std::size_t k = 0; k < views.size(); ++k) {
    if (o.real_time) {
      std::this_thread::sleep_until(
          walk_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           std::chrono::duration<double>(frame_s * static_cast<double>(k))));
    }
    render::ViewSpec vs = spec;
    vs.pitch_deg = views[k].pitch_deg.value_or(spec.pitch_deg);
    vs.fov_deg = views[k].fov_deg.value_or(spec.fov_deg);
    if (vs.kind == render::ViewKind::kPlanar && vs.fov_deg != current_fov) {
      // A recorded walk's zoom: the planar camera of that field of view.
      view_cam = render::MakeViewCamera(vs, capture_camera);
      if (!view_cam.ok()) return InvalidArgument(view_cam.status().ToString());
      current_fov = vs.fov_deg;
    }
    const geom::SE3d T =
        render::ViewPose(vs, {views[k].p.x(), views[k].p.y(), height}, views[k].yaw);
    render::RenderInfo info;
    // The walking velocity along the path, for the prefetcher's prediction.
    const geom::Vec2d velocity =
        k + 1 < views.size() && (views[k + 1].p - views[k].p).norm() > 0
            ? geom::Vec2d((views[k + 1].p - views[k].p).normalized() * o.speed_m_s)
            : geom::Vec2d::Zero();
    const auto render_start = std::chrono::steady_clock::now();
    const Status s =
        through_cut ? through_cut->Render({view_cam->get(), T}, method, &frame, &info, velocity)
                    : direct->Render({view_cam->get(), T}, method, &frame, &info);
    render_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
    if (k > 0) walked_m += (views[k].p - views[k - 1].p).norm();
    if (!s.ok()) {
      if (sum.without_images == 0) sum.first_failure = s.ToString();
      ++sum.without_images;
    }
    if (info.outside_hull) ++sum.outside_hull;
    const nav::Location best = all_locator.locate(views[k].p);
    const double d_used = TrioDistance(views[k].p, capture_at, info.ids.data(), info.images_used);
    const double d_best =
        TrioDistance(views[k].p, capture_at, best.ids.data(), std::min(best.size, 3));
    sum_used += d_used;
    sum_best += d_best;
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%05zu.png", k);
    SOI_RETURN_IF_ERROR(image::WritePng(fs::path(o.out) / name, frame));
    nlohmann::json fj = {{"file", name},
                         {"x", views[k].p.x()},
                         {"y", views[k].p.y()},
                         {"yaw_deg", views[k].yaw * 180 / M_PI},
                         {"outside_hull", info.outside_hull},
                         {"rendered", s.ok()},
                         {"trio_distance_m", d_used},
                         {"trio_distance_all_m", d_best}};
    std::ostringstream title;
    title << name << " (" << views[k].p.x() << ", " << views[k].p.y() << ")"
          << (info.outside_hull ? " outside the capture hull" : "");
    std::string truth_img, caption;
    if (true_image && s.ok()) {
      TrueImage truth;
      const geom::SE3d T_true = o.truth_from_map ? *o.truth_from_map * T : T;
      if (Status t = true_image(*view_cam->get(), T_true, &truth); !t.ok())
        return Status(t.code(), "true image of " + std::string(name) + ": " + t.ToString());
      if (o.truth_from_map) {
        TrueImage world;
        if (Status t = true_image(*view_cam->get(), T, &world); !t.ok())
          return Status(t.code(), "true image of " + std::string(name) + ": " + t.ToString());
        const double pw = MaskedPsnr(frame, world);
        fj["psnr_db_world_frame"] = std::isfinite(pw) ? nlohmann::json(pw) : nlohmann::json("inf");
        if (std::isfinite(pw) && !info.outside_hull) psnrs_world.push_back(pw);
      }
      char tname[32];
      std::snprintf(tname, sizeof(tname), "truth_%05zu.png", k);
      SOI_RETURN_IF_ERROR(image::WritePng(fs::path(o.out) / tname, truth.rgb));
      const double psnr = MaskedPsnr(frame, truth);
      auto ssim = image::ComputeSsim(frame, truth.rgb);
      fj["truth"] = tname;
      fj["psnr_db"] = std::isfinite(psnr) ? nlohmann::json(psnr) : nlohmann::json("inf");
      if (ssim.ok()) fj["ssim"] = ssim->ssim;
      if (std::isfinite(psnr) && !info.outside_hull) psnrs.push_back(psnr);
      if (ssim.ok() && !info.outside_hull) ssims.push_back(ssim->ssim);
      truth_img = report::ImageTag(tname, "the simulator's true image");
      std::ostringstream c;
      c << name << ": PSNR " << psnr << " dB against the true image";
      caption = c.str();
    }
    html += report::ImageFigure(name, title.str(), caption, truth_img);
    frames_json.push_back(fj);
    progress.Add();
  }
  progress.Finish();
  sum.html_path = (fs::path(o.out) / "index.html").string();
  SOI_RETURN_IF_ERROR(report::WriteTextFile(
      sum.html_path, report::HtmlPage(std::string("soi render: ") + render::MethodName(method) +
                                          ", " + o.view + " " + o.size,
                                      html, "img{max-width:32%;margin:2px}")));
  nlohmann::json summary = {{"frames", views.size()},
                            {"mean_render_ms", 1e3 * render_s / std::max<double>(views.size(), 1)},
                            {"outside_hull", sum.outside_hull},
                            {"without_images", sum.without_images},
                            {"first_failure", sum.first_failure},
                            {"method", render::MethodName(method)},
                            {"view", o.view},
                            {"size", o.size},
                            {"source", sea ? "container through the prefetcher's cut" : "dataset"}};
  sum.truth_frames_scored = psnrs.size();
  sum.mean_psnr_db = Mean(psnrs);
  sum.mean_ssim = Mean(ssims);
  if (true_image) {
    summary["truth_frames_scored"] = sum.truth_frames_scored;
    summary["mean_psnr_db"] = sum.mean_psnr_db;
    summary["mean_ssim"] = sum.mean_ssim;
    summary["truth_frame"] = o.truth_from_map ? "map (its datum taken out)" : "world";
    if (o.truth_from_map) {
      sum.mean_psnr_db_world_frame = Mean(psnrs_world);
      summary["mean_psnr_db_world_frame"] = sum.mean_psnr_db_world_frame;
      const geom::SE2d m = geom::ProjectToSE2(*o.truth_from_map);
      summary["truth_from_map"] = {{"x_m", m.x}, {"y_m", m.y}, {"yaw_deg", m.theta * 180 / M_PI}};
    }
  }
  if (through_cut) {
    const prefetch::CutStats st = sea->prefetcher().stats();
    summary["prefetch"] = {
        {"pace", o.real_time ? "real time" : "offline (waits for the cut)"},
        {"speed_m_s", o.speed_m_s},
        // Frames slower than step/speed walk slower than asked: said here.
        {"walked_speed_m_s", walked_m / std::max(std::chrono::duration<double>(
                                                     std::chrono::steady_clock::now() - walk_start)
                                                     .count(),
                                                 1e-9)},
        {"budget_mb", o.budget_mb},
        {"reader_mb_s", o.reader_mb_s},
        {"trio_distance_ratio", sum_best > 0 ? sum_used / sum_best : 1.0},
        {"mean_trio_distance_m", sum_used / std::max<double>(views.size(), 1)},
        {"mean_trio_distance_all_m", sum_best / std::max<double>(views.size(), 1)},
        {"frames_without_images", sum.without_images},
        {"bytes_read", st.bytes_read},
        {"nodes_fetched", st.nodes_fetched},
        {"nodes_evicted", st.nodes_evicted},
        {"load_errors", st.load_errors}};
  }
  sum.frames_json_path = (fs::path(o.out) / "frames.json").string();
  {
    std::ofstream fjson(sum.frames_json_path);
    fjson << nlohmann::json{{"format", "soi-render"},
                            {"format_version", 1},
                            {"summary", summary},
                            {"frames", frames_json}}
                 .dump(2)
          << "\n";
    if (!fjson) return IoError("cannot write " + sum.frames_json_path);
  }
  return sum;
}

}  // namespace soi::novel_view
