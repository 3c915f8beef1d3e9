// soi-sim-capture: a capture dataset written by the simulator directly, with the truth beside it.
//
//   soi-sim-capture --scene gallery --spacing 0.05 --size 1024 --out RUN [--limit N] [--seed S]
//
// Plans the cart's zigzag over the scene's walkable region (common/coverage), renders each with the
// ray tracer through the camera spec (the simulator's default paraboloid, or --camera FILE) from
// the camera pose the cart would have there, and writes RUN/dataset (a real capture dataset: JPEG
// frames, records with a live pose, metadata with camera, floor plan and fiducials) and
// RUN/truth.csv (the CSV form of soi-sim --truth-log; with a surveyed map, RUN/survey-truth.csv:
// what the survey got wrong, per tag). No cart and no drive: the live pose is the
// cart's own fix (`--live-pose tracker`, the default: every frame detected at full resolution and
// solved from its bearings, PoseFromBearings, against the building's surveyed map, which is also
// the metadata's fiducials), or, as a labelled oracle, the truth (`--live-pose truth`, with the
// scene's exact tags: to measure the host stages after capture alone). The frames are rendered
// through the true camera (the nominal paraboloid as a typical mirror assembly makes it, as
// soi-sim's: `--camera-assembly`, or the spec of `--camera FILE`); the cart states what it knows
// (`--intrinsics`: the nominal spec by default, a calibration's camera.yaml, or `oracle`, the true
// camera, labelled), and its fix and the metadata use that. `--camera-truth FILE` writes the true
// spec for scoring.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/camera/camera_spec_yaml.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"
#include "soi/common/dataset/writer.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/fiducial/pose_from_bearings.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/scene/find.hpp"
#include "soi/common/scene/floor.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/frames/camera_assembly.hpp"
#include "soi/hw_sim/frames/frame_stream.hpp"
#include "soi/hw_sim/render/renderer.hpp"
#include "soi/hw_sim/world/survey.hpp"

namespace {

using namespace soi;  // NOLINT(google-build-using-namespace)

int Fail(const std::string& message) {
  std::cerr << "soi-sim-capture: " << message << "\n";
  return 2;
}

struct Viewpoint {
  geom::SE2d cart;
  double t_s = 0;  // capture time along the walk
};

// The viewpoints of the zigzag the cart itself would drive over the walkable region (common's
// boustrophedon planner, rows `spacing` apart along x, no extra wall margin): one every
// `spacing` along each row, in driving order, stamped with the time the walk reaches it at
// `speed` along the rows and the transitions between them. Only those inside `region` (XMIN
// YMIN XMAX YMAX) when one is given.
Result<std::vector<Viewpoint>> PlanWalk(const scene::Scene& scene, double spacing, double speed,
                                        bool heading_travel, const std::vector<double>& region) {
  SOI_ASSIGN_OR_RETURN(const coverage::WalkableRegion walkable,
                       coverage::WalkableRegionFromScene(scene, 0.0));
  coverage::ZigzagOptions o;
  o.row_spacing = spacing;
  o.row_angle = 0.0;
  o.wall_margin = 0.0;
  o.speed = o.transit_speed = speed;
  SOI_ASSIGN_OR_RETURN(const coverage::ZigzagPlan plan, coverage::ZigzagPlanner(o).Plan(walkable));
  auto inside = [&region](const geom::Vec2d& p) {
    return region.size() != 4 ||
           (p.x() >= region[0] && p.y() >= region[1] && p.x() <= region[2] && p.y() <= region[3]);
  };
  std::vector<Viewpoint> out;
  double walked = 0;  // metres along the path
  for (std::size_t r = 0; r < plan.rows.size(); ++r) {
    const coverage::ZigzagRow& row = plan.rows[r];
    const geom::Vec2d d = row.end - row.start;
    const double length = d.norm();
    const geom::Vec2d dir = length > 0 ? geom::Vec2d(d / length) : geom::Vec2d(1, 0);
    const double theta = heading_travel ? std::atan2(dir.y(), dir.x()) : 0.0;
    const int n = static_cast<int>(std::floor(length / spacing + 1e-9)) + 1;
    for (int k = 0; k < n; ++k) {
      const geom::Vec2d p = row.start + dir * (k * spacing);
      if (inside(p)) out.push_back({{p.x(), p.y(), theta}, (walked + k * spacing) / speed});
    }
    walked += length;
    if (r < plan.transitions.size()) {
      const std::vector<geom::Vec2d>& tr = plan.transitions[r];
      for (std::size_t k = 1; k < tr.size(); ++k) walked += (tr[k] - tr[k - 1]).norm();
    }
  }
  return out;
}

// The cart's own fix from a frame, as its localizer makes the first one: the whole frame at full
// resolution against the surveyed map, the pose from the bearings to the tags' corners
// (PoseFromBearings). Holds the
// detector and a gray buffer reused frame to frame.
class CartFix {
 public:
  static Result<std::unique_ptr<CartFix>> Create(const scene::Scene& scene,
                                                 const fiducial::FiducialSurvey& survey,
                                                 const camera::CameraModel& camera,
                                                 const geom::SE3d& T_cart_camera) {
    std::unique_ptr<CartFix> f(new CartFix(T_cart_camera));
    SOI_ASSIGN_OR_RETURN(f->map_, survey.Map());
    fiducial::TrackerOptions to;
    to.map_sigma_m = survey.sigma_position_m;  // the survey's sigma in the bearings
    const scene::FloorPlan plan(scene);
    SOI_ASSIGN_OR_RETURN(f->tracker_, fiducial::FiducialTracker::Create(
                                          f->map_, plan.walls(), camera, to, plan.occluders()));
    f->solver_ = std::make_unique<fiducial::PoseFromBearings>(f->map_, T_cart_camera);
    return f;
  }

  // Fills the record's detections and live pose, or flags it without one. True with a pose.
  Result<bool> Fix(const image::Image& rgb, dataset::FrameRecord* r) {
    if (gray_.width() != rgb.width() || gray_.height() != rgb.height())
      gray_ = image::Image(rgb.width(), rgb.height(), image::PixelFormat::kGray8);
    cv::Mat g = gray_.AsMat();
    cv::cvtColor(rgb.AsMat(), g, cv::COLOR_RGB2GRAY);
    SOI_RETURN_IF_ERROR(tracker_->DetectFullFrame(gray_.view(), 1.0, &tracked_));
    r->detections = tracked_.detections;
    const Result<fiducial::PlanarPoseEstimate> est = solver_->Estimate(tracked_.corner_bearings);
    if (!est.ok()) {
      r->flags |= dataset::kFlagPoseInvalid | dataset::kFlagFewFiducials;
      return false;
    }
    const geom::SE3d T = geom::LiftToSE3(est->pose, 0.0) * T_cart_camera_;
    const auto& q = T.rotation();
    r->position = {T.translation().x(), T.translation().y(), T.translation().z()};
    r->orientation = {q.w(), q.x(), q.y(), q.z()};
    return true;
  }

 private:
  explicit CartFix(const geom::SE3d& T_cart_camera) : T_cart_camera_(T_cart_camera) {}
  geom::SE3d T_cart_camera_;
  fiducial::FiducialMap map_;
  std::unique_ptr<fiducial::FiducialTracker> tracker_;
  std::unique_ptr<fiducial::PoseFromBearings> solver_;
  image::Image gray_;
  fiducial::TrackResult tracked_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Renders a zigzag capture of a scene into a dataset, with its truth log"};
  std::string scene_arg = "gallery", out_dir, camera_file, heading = "travel",
              live_pose = "tracker", camera_assembly = "typical", camera_truth,
              intrinsics = "nominal";
  std::uint64_t assembly_seed = 0;
  double spacing = 0.05, speed = 0.3, read_noise = 0, shot_noise = 0;
  int size = 1024, quality = 90, spp = 1, threads = 0;
  std::int64_t limit = 0;
  std::uint64_t seed = 1;
  std::vector<double> region;
  app.add_option("--scene", scene_arg,
                 "built-in scene name (NAME.yaml on the scene path) or a scene file");
  app.add_option("--spacing", spacing, "distance between rows and between viewpoints (m)")
      ->check(CLI::PositiveNumber);
  app.add_option("--size", size, "image width and height (pixels)")->check(CLI::Range(16, 8192));
  app.add_option("--out", out_dir, "run directory: RUN/dataset and RUN/truth.csv")->required();
  app.add_option("--limit", limit, "stop after this many frames (0: the whole walk)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "renderer seed (sensor noise, antialiasing jitter)");
  app.add_option("--camera", camera_file,
                 "the true camera's spec YAML (default: the nominal paraboloid as "
                 "--camera-assembly makes it)");
  app.add_option("--camera-assembly", camera_assembly,
                 "without --camera: typical (a real mirror and lens's tolerances) or ideal (the "
                 "nominal exactly)")
      ->check(CLI::IsMember({"typical", "ideal"}));
  auto* assembly_seed_opt = app.add_option("--camera-assembly-seed", assembly_seed,
                                           "which typical assembly (default --seed)");
  app.add_option("--camera-truth", camera_truth, "write the true camera spec (YAML) here");
  app.add_option("--intrinsics", intrinsics,
                 "the camera the cart states: nominal (the mirror's spec), a calibration's "
                 "camera.yaml, or oracle (the true camera, labelled)");
  app.add_option("--quality", quality, "JPEG quality of the frames")->check(CLI::Range(1, 100));
  app.add_option("--spp", spp, "samples per pixel")->check(CLI::Range(1, 256));
  app.add_option("--read-noise", read_noise, "sensor read noise (linear signal)");
  app.add_option("--shot-noise", shot_noise, "sensor shot noise (linear signal)");
  app.add_option("--speed", speed, "walking speed for the capture times (m/s)")
      ->check(CLI::PositiveNumber);
  app.add_option("--heading", heading, "travel: the cart faces along each row; fixed: always +x")
      ->check(CLI::IsMember({"travel", "fixed"}));
  app.add_option("--region", region, "only viewpoints inside XMIN YMIN XMAX YMAX (m)")->expected(4);
  app.add_option("--threads", threads, "render threads (0: all cores)");
  app.add_option("--live-pose", live_pose,
                 "tracker: the cart's own fix from each frame against the surveyed map; truth: "
                 "the true pose (an oracle, labelled in the metadata)")
      ->check(CLI::IsMember({"tracker", "truth"}));
  CLI11_PARSE(app, argc, argv);

  const Result<std::filesystem::path> found = scene::FindScene(scene_arg);
  if (!found.ok()) return Fail(found.status().message());
  const std::filesystem::path& scene_path = *found;
  if (!std::filesystem::exists(scene_path))
    return Fail("scene '" + scene_arg + "': no file " + scene_path.string());
  Result<scene::Scene> scene = scene::LoadScene(scene_path);
  if (!scene.ok()) return Fail(scene.status().message());

  // The true camera the frames are rendered through, and the one the cart states.
  camera::CameraSpec spec;
  if (!camera_file.empty()) {
    if (assembly_seed_opt->count() > 0 || camera_assembly != "typical")
      return Fail("--camera-assembly: not with --camera (that file is the true camera)");
    auto loaded = camera::LoadCameraSpec(camera_file);
    if (!loaded.ok()) return Fail("--camera: " + loaded.status().message());
    spec = *loaded;
  } else {
    std::string report;
    auto assembled =
        sim::AssembledNominalCamera(size, size, camera_assembly,
                                    assembly_seed_opt->count() > 0 ? assembly_seed : seed, &report);
    if (!assembled.ok()) return Fail("--camera-assembly: " + assembled.status().message());
    spec = *assembled;
    if (!report.empty()) std::cerr << "soi-sim-capture: camera: " << report << "\n";
  }
  auto model = camera::CreateCameraModel(spec);
  if (!model.ok()) return Fail("camera: " + model.status().message());
  if (!camera_truth.empty()) {
    std::ofstream t(camera_truth, std::ios::trunc);
    t << camera::CameraSpecToYaml(spec);
    if (!t) return Fail("--camera-truth: cannot write " + camera_truth);
  }
  camera::CameraSpec stated = camera::NominalParaboloidSpec(spec.width, spec.height);
  std::string stated_label = "nominal spec (uncalibrated)";
  if (intrinsics == "oracle") {
    stated = spec;
    stated_label = "oracle: the true camera";
  } else if (intrinsics != "nominal") {
    auto loaded = camera::LoadCameraSpec(intrinsics);
    if (!loaded.ok()) return Fail("--intrinsics: " + loaded.status().message());
    if (loaded->width != spec.width || loaded->height != spec.height) {
      return Fail("--intrinsics " + intrinsics + ": a " + std::to_string(loaded->width) + "x" +
                  std::to_string(loaded->height) + " camera for " + std::to_string(spec.width) +
                  "x" + std::to_string(spec.height) + " frames");
    }
    stated = *loaded;
    stated_label = "calibrated: " + std::filesystem::path(intrinsics).filename().string();
  }
  auto stated_model = camera::CreateCameraModel(stated);
  if (!stated_model.ok()) return Fail("--intrinsics: " + stated_model.status().message());
  auto renderer = sim::SceneRenderer::Create(*scene);
  if (!renderer.ok()) return Fail(renderer.status().message());

  auto planned = PlanWalk(*scene, spacing, speed, heading == "travel", region);
  if (!planned.ok()) return Fail("scene '" + scene->name + "': " + planned.status().message());
  std::vector<Viewpoint> walk = std::move(*planned);
  if (walk.empty()) return Fail("scene '" + scene->name + "': no walkable viewpoint");
  if (limit > 0 && static_cast<std::size_t>(limit) < walk.size())
    walk.resize(static_cast<std::size_t>(limit));

  const std::filesystem::path run(out_dir);
  std::error_code ec;
  std::filesystem::create_directories(run, ec);
  if (ec) return Fail("creating " + run.string() + ": " + ec.message());

  const bool oracle_pose = live_pose == "truth";
  dataset::Metadata meta;
  meta.software_version = "soi-sim-capture 1";
  meta.camera_intrinsics = camera::CameraSpecToJson(stated);
  const sim::CartGeometry geometry;
  std::unique_ptr<CartFix> fix;
  if (oracle_pose) {
    nlohmann::json fids = nlohmann::json::array();
    for (const scene::Fiducial& f : scene->fiducials) {
      const geom::Vec3d p = f.pose.translation();
      fids.push_back({{"family", scene::TagFamilyName(f.family)},
                      {"id", f.id},
                      {"size", f.size},
                      {"position", {p.x(), p.y(), p.z()}}});
    }
    meta.fiducials = fids;
  } else {
    // The building's map as a survey records it (soi-sim survey's defaults): what the fix is
    // solved against and the bundle's prior. The oracle run keeps the scene's exact tags.
    sim::SurveyOptions so;
    so.seed = seed;
    const Result<sim::SimulatedSurvey> survey = sim::SurveyScene(*scene, so);
    if (!survey.ok()) return Fail("survey: " + survey.status().message());
    meta.fiducials = survey->survey.MetadataFiducials();
    // What the survey got wrong, beside truth.csv: for scoring the bundle's outliers only.
    std::ofstream errors(run / "survey-truth.csv", std::ios::trunc);
    errors << "family,id,position_error_m,normal_error_deg,blunder\n";
    for (const sim::SurveyError& e : survey->errors) {
      errors << scene::TagFamilyName(e.family) << ',' << e.id << ',' << e.position_error_m << ','
             << e.normal_error_deg << ',' << (e.blunder ? 1 : 0) << '\n';
    }
    if (!errors) return Fail("cannot write " + (run / "survey-truth.csv").string());
    auto f = CartFix::Create(*scene, survey->survey, **stated_model,
                             geom::SE3d(geometry.camera_rotation, geometry.camera_offset_m));
    if (!f.ok()) return Fail("tracker: " + f.status().message());
    fix = std::move(f).value();
  }
  meta.floor_plan = {{"scene_file", std::filesystem::absolute(scene_path).string()}};
  meta.config = {{"scene", scene->name},
                 {"capture", "soi-sim-capture"},
                 {"live_pose", oracle_pose ? "truth (oracle)" : "tracker: fix per frame"},
                 {"fiducial_map", oracle_pose ? "oracle: scene" : "survey (soi-sim survey)"},
                 {"intrinsics", stated_label},
                 {"spacing_m", spacing},
                 {"heading", heading},
                 {"seed", seed},
                 {"region", region},
                 {"samples_per_pixel", spp},
                 {"read_noise", read_noise},
                 {"shot_noise", shot_noise}};

  dataset::WriterOptions wo;
  wo.durability.every_frames = 64;  // nothing races the writer; commit in batches
  auto writer = dataset::DatasetWriter::Create(run / "dataset", meta, wo);
  if (!writer.ok()) return Fail(writer.status().message());

  std::ofstream truth(run / "truth.csv", std::ios::trunc);
  if (!truth) return Fail("cannot write " + (run / "truth.csv").string());
  truth.precision(10);
  truth << "t_s,x,y,theta,cam_qw,cam_qx,cam_qy,cam_qz,cam_tx,cam_ty,cam_tz,left_rpm,right_rpm,"
           "left_wheel_rad,right_wheel_rad\n";

  auto jpeg = image::JpegEncoder::Create();
  if (!jpeg.ok()) return Fail(jpeg.status().message());
  image::JpegEncodeOptions jo;
  jo.quality = quality;
  sim::RenderOptions ro;
  ro.samples_per_pixel = spp;
  ro.read_noise = read_noise;
  ro.shot_noise = shot_noise;
  ro.threads = threads;
  if (Status s = ro.Validate(); !s.ok()) return Fail(s.message());

  sim::RenderedFrame frame;
  std::size_t fixed = 0;
  geom::SE2d odom;
  std::mt19937_64 odo_rng(seed ^ 0x5851f42d4c957f2dULL);
  std::normal_distribution<double> n01(0, 1);
  std::vector<std::uint8_t> bytes;
  ProgressOptions po;
  po.unit = "frames";
  ProgressReporter progress("capture", static_cast<std::int64_t>(walk.size()),
                            ProgressOutput::Stderr(), SteadyClock::Instance(), po);
  for (std::size_t k = 0; k < walk.size(); ++k) {
    const geom::SE3d pose = sim::CameraPoseOf(geometry, walk[k].cart);
    ro.seed = seed * 0x9E3779B97F4A7C15ull + k;
    if (Status s = (*renderer)->Render(**model, pose, ro, &frame); !s.ok())
      return Fail("frame " + std::to_string(k) + ": " + s.message());
    if (Status s = jpeg->EncodeTo(frame.rgb, jo, &bytes); !s.ok())
      return Fail("frame " + std::to_string(k) + ": " + s.message());
    dataset::FrameRecord r;
    r.frame_number = k;
    r.capture_time_ns = static_cast<std::int64_t>(std::llround(walk[k].t_s * 1e9));
    r.exposure_us = 10000;
    r.gain = 1.0f;
    if (oracle_pose) {
      odom = walk[k].cart;
    } else if (k > 0) {
      // What wheel encoders integrate: the step between viewpoints with 1 % of scale error
      // and 0.5 degrees per metre of heading drift (random walks), never the truth itself.
      const geom::SE2d step = walk[k - 1].cart.inverse() * walk[k].cart;
      const double d = std::hypot(step.x, step.y);
      const geom::SE2d noisy{step.x * (1 + 0.01 * n01(odo_rng)), step.y * (1 + 0.01 * n01(odo_rng)),
                             step.theta + 0.0087 * std::sqrt(d) * n01(odo_rng)};
      odom = odom * noisy;
    } else {
      odom = {0, 0, 0};  // encoders start anywhere: odometry is relative
    }
    r.odom_x = odom.x;
    r.odom_y = odom.y;
    r.odom_theta = odom.theta;
    const auto& q = pose.rotation();
    const auto& t = pose.translation();
    if (oracle_pose) {
      r.position = {t.x(), t.y(), t.z()};
      r.orientation = {q.w(), q.x(), q.y(), q.z()};
    } else {
      const Result<bool> got = fix->Fix(frame.rgb, &r);
      if (!got.ok()) return Fail("frame " + std::to_string(k) + ": " + got.status().message());
      fixed += *got ? 1 : 0;
    }
    if (Status s = (*writer)->Append(r, bytes); !s.ok())
      return Fail("frame " + std::to_string(k) + ": " + s.message());
    truth << walk[k].t_s << ',' << walk[k].cart.x << ',' << walk[k].cart.y << ','
          << walk[k].cart.theta << ',' << q.w() << ',' << q.x() << ',' << q.y() << ',' << q.z()
          << ',' << t.x() << ',' << t.y() << ',' << t.z() << ",0,0,0,0\n";
    progress.Add();
  }
  progress.Finish();
  if (Status s = (*writer)->Close(); !s.ok()) return Fail(s.message());
  truth.close();
  if (!truth) return Fail("writing " + (run / "truth.csv").string() + " failed");
  std::cout << "soi-sim-capture: " << walk.size() << " frames of " << scene->name << " at "
            << spacing << " m, " << size << "x" << size << " -> " << (run / "dataset").string()
            << ", truth " << (run / "truth.csv").string() << "; live pose: "
            << (oracle_pose ? std::string("the truth (oracle)")
                            : std::to_string(fixed) + " frames with a fix from their tags")
            << "\n";
  return 0;
}
