#include "soi/hw_sim/dynamic/multi_video.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/media/video_file.hpp"
#include "soi/common/scene/motion.hpp"
#include "soi/hw_sim/objects/object_capture.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::sim {
namespace {

using scene::Vec3d;
constexpr double kDeg = M_PI / 180;
constexpr double kSpeedOfSound = 343.0;  // m/s at 20 degrees C

nlohmann::json PoseJson(const geom::SE3d& T) {
  const Eigen::Quaterniond q = T.rotation();
  const Vec3d t = T.translation();
  return {{"q", {q.w(), q.x(), q.y(), q.z()}}, {"t", {t.x(), t.y(), t.z()}}};
}
nlohmann::json VecJson(const Vec3d& v) {
  return {v.x(), v.y(), v.z()};
}

// Where a camera at rig coordinates (azimuth, elevation about the target; or a lateral offset
// along a row) stands.
Vec3d RigPosition(const MultiVideoOptions& o, double azimuth_deg, double elevation_deg,
                  double lateral_m) {
  const double back = (o.facing_deg + 180) * kDeg;
  if (o.layout == RigLayout::kRow) {
    const Vec3d side(-std::sin(back), std::cos(back), 0);
    return o.target + o.distance_m * Vec3d(std::cos(back), std::sin(back), 0) + lateral_m * side;
  }
  const double a = back + azimuth_deg * kDeg, e = elevation_deg * kDeg;
  return o.target +
         o.distance_m * Vec3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
}

// The clap: a sum of damped partials, evaluated in continuous time so that every camera hears
// it at its exact (sub-sample) arrival time. tau is seconds after the clap.
struct Clap {
  struct Partial {
    double amplitude, frequency, decay, phase;
  };
  std::vector<Partial> partials;
  explicit Clap(std::uint64_t seed) {
    std::mt19937_64 rng(seed ^ 0xC1A9ull);
    std::uniform_real_distribution<double> f(500, 7000), d(0.004, 0.03), p(0, 2 * M_PI),
        a(0.3, 1.0);
    for (int k = 0; k < 48; ++k) partials.push_back({a(rng), f(rng), d(rng), p(rng)});
    // A clap peaks near full scale at the microphone (some 50 dB over a quiet room's noise).
    double peak = 0;
    for (double tau = 0; tau < 0.05; tau += 1.0 / 96000) peak = std::max(peak, std::abs(Raw(tau)));
    scale = peak > 0 ? 0.6 / peak : 1;
  }
  double Raw(double tau) const {
    double s = 0;
    for (const Partial& q : partials)
      s +=
          q.amplitude * std::exp(-tau / q.decay) * std::sin(2 * M_PI * q.frequency * tau + q.phase);
    return s * (1 - std::exp(-tau / 0.0004));
  }
  double operator()(double tau) const { return tau < 0 || tau > 0.25 ? 0 : scale * Raw(tau); }
  double scale = 1;
};

void ApplyColour(image::Image* rgb, const Vec3d& gain, const Vec3d& offset) {
  for (int y = 0; y < rgb->height(); ++y) {
    std::uint8_t* p = rgb->row(y);
    for (int x = 0; x < rgb->width() * 3; ++x) {
      const int c = x % 3;
      p[x] = static_cast<std::uint8_t>(
          std::clamp(std::lround(gain[c] * p[x] + 255 * offset[c]), 0L, 255L));
    }
  }
}

}  // namespace

const char* RigLayoutName(RigLayout layout) {
  switch (layout) {
    case RigLayout::kArc: return "arc";
    case RigLayout::kRow: return "row";
    case RigLayout::kGrid: return "grid";
  }
  return "?";
}

Result<RigLayout> RigLayoutFromName(const std::string& name) {
  for (RigLayout l : {RigLayout::kArc, RigLayout::kRow, RigLayout::kGrid})
    if (name == RigLayoutName(l)) return l;
  return InvalidArgument("rig layout '" + name + "': expected arc, row or grid");
}

Status MultiVideoOptions::Validate() const {
  const std::string w = "multi-video: ";
  if (layout != RigLayout::kGrid && (cameras < 2 || cameras > 64))
    return InvalidArgument(w + "cameras must be 2..64");
  if (layout == RigLayout::kGrid && (grid_rows < 2 || grid_cols < 2 || grid_rows * grid_cols > 64))
    return InvalidArgument(w + "a grid needs 2..64 cameras in at least 2 rows and 2 columns");
  if (!(spacing_deg > 0 && spacing_deg < 60)) return InvalidArgument(w + "spacing_deg in (0, 60)");
  if (!(distance_m > 0.2)) return InvalidArgument(w + "distance_m must exceed 0.2");
  if (width < 16 || height < 16 || width > 4096 || height > 4096)
    return InvalidArgument(w + "image size must be 16..4096 on each side");
  if (focal_px < 0) return InvalidArgument(w + "focal_px must be >= 0 (0: a 60 degree field)");
  if (!(fps > 0 && fps <= 240)) return InvalidArgument(w + "fps in (0, 240]");
  if (!(duration_s > 2 / fps && duration_s <= 600))
    return InvalidArgument(w + "duration_s must hold at least 2 frames and at most 600 s");
  if (!(max_start_offset_s >= 0 && max_start_offset_s < duration_s / 2))
    return InvalidArgument(w + "max_start_offset_s in [0, duration_s / 2)");
  if (gain_sigma < 0 || offset_sigma < 0 || misalign_deg < 0 || read_noise < 0 || shot_noise < 0 ||
      audio_noise < 0 || survey_sigma_m < 0)
    return InvalidArgument(w + "sigmas and noise levels must be >= 0");
  if (samples_per_pixel < 1) return InvalidArgument(w + "samples_per_pixel >= 1");
  if (audio_rate < 8000 || audio_rate > 192000) return InvalidArgument(w + "audio_rate 8k..192k");
  if (probes < 0) return InvalidArgument(w + "probes >= 0");
  if (crf < 0 || crf > 51) return InvalidArgument(w + "crf 0..51");
  return Status::Ok();
}

std::vector<RigCamera> MakeRig(const MultiVideoOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> start(0, o.max_start_offset_s);
  const int rows = o.layout == RigLayout::kGrid ? o.grid_rows : 1;
  const int cols = o.layout == RigLayout::kGrid ? o.grid_cols : o.cameras;
  std::vector<RigCamera> rig;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      RigCamera cam;
      cam.name = fmt::format("cam_{:02d}", static_cast<int>(rig.size()));
      cam.row = r;
      cam.col = c;
      const double a = (c - (cols - 1) / 2.0) * o.spacing_deg;
      if (o.layout == RigLayout::kRow) {
        cam.lateral_m = (c - (cols - 1) / 2.0) * o.distance_m * std::tan(o.spacing_deg * kDeg);
      } else {
        cam.azimuth_deg = a;
        cam.elevation_deg =
            o.layout == RigLayout::kGrid ? ((rows - 1) / 2.0 - r) * o.spacing_deg : 0;
      }
      const Vec3d p = RigPosition(o, cam.azimuth_deg, cam.elevation_deg, cam.lateral_m);
      const geom::SE3d aimed = LookAt(p, o.target);
      const Vec3d tilt = o.misalign_deg * kDeg * Vec3d(n01(rng), n01(rng), 0.3 * n01(rng));
      cam.T_world_camera = aimed * geom::SE3d::FromAngleAxis(tilt, Vec3d::Zero());
      cam.start_s = o.synchronized ? 0.0 : start(rng);
      for (int k = 0; k < 3; ++k) {
        cam.gain[k] = std::max(0.5, 1 + o.gain_sigma * n01(rng));
        cam.offset[k] = o.offset_sigma * n01(rng);
      }
      cam.audio_delay_s = o.travel_time ? (p - o.sound_source).norm() / kSpeedOfSound : 0;
      rig.push_back(cam);
    }
  }
  // The reference camera defines the colours and the clock.
  rig[0].gain = Vec3d::Ones();
  rig[0].offset = Vec3d::Zero();
  return rig;
}

Status RenderDynamic(const scene::Scene& scene, const camera::CameraModel& camera,
                     const geom::SE3d& T_world_camera, double t, const RenderOptions& options,
                     image::Image* rgb) {
  // The scene is compiled anew for every instant: Embree's build of these scenes takes a few
  // milliseconds, small beside the frame's shading.
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<SceneRenderer> r,
                       SceneRenderer::Create(scene::SceneAt(scene, t)));
  RenderedFrame f;
  SOI_RETURN_IF_ERROR(r->Render(camera, T_world_camera, options, &f));
  *rgb = std::move(f.rgb);
  return Status::Ok();
}

Status CaptureMultiVideo(const scene::Scene& scene, const MultiVideoOptions& o,
                         const std::filesystem::path& dir,
                         const std::function<void(int, int)>& on_frame) {
  SOI_RETURN_IF_ERROR(o.Validate());
  if (!scene.capabilities.dynamic) {
    return FailedPrecondition("multi-video: scene '" + scene.name +
                              "' is static (capabilities.dynamic is false): nothing to film in "
                              "time; capture it with the cart instead");
  }
  std::error_code ec;
  for (const char* sub : {"videos", "truth"}) {
    std::filesystem::create_directories(dir / sub, ec);
    if (ec) return IoError("cannot create " + (dir / sub).string() + ": " + ec.message());
  }
  const std::vector<RigCamera> rig = MakeRig(o);
  const double focal =
      o.focal_px > 0 ? o.focal_px : 0.5 * o.width / std::tan(30 * kDeg);  // 60 degree field
  const camera::CameraSpec spec = PinholeSpec(o.width, o.height, focal);
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<camera::CameraModel> cam, camera::CreateCameraModel(spec));
  const int frames = static_cast<int>(std::floor(o.duration_s * o.fps + 1e-9));
  double last_start = 0;
  for (const RigCamera& c : rig) last_start = std::max(last_start, c.start_s);
  const double clap = o.clap_time_s >= 0 ? o.clap_time_s : last_start + 0.15;
  const Clap clap_sound(o.seed);
  const int total = static_cast<int>(rig.size()) * frames + o.probes;
  int done = 0;
  std::mt19937_64 rng(o.seed * 7919 + 1);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);

  nlohmann::json rig_json = {{"format", "soi-multi-video"},
                             {"version", 1},
                             {"scene", scene.name},
                             {"layout", RigLayoutName(o.layout)},
                             {"rows", o.layout == RigLayout::kGrid ? o.grid_rows : 1},
                             {"columns", o.layout == RigLayout::kGrid ? o.grid_cols : o.cameras},
                             {"target", VecJson(o.target)},
                             {"reference_camera", rig[0].name},
                             {"positions", "measured with a tape"},
                             {"position_sigma_m", o.survey_sigma_m},
                             {"cameras", nlohmann::json::array()}};
  if (o.audio) rig_json["sound_source"] = VecJson(o.sound_source);
  nlohmann::json truth = {{"camera", camera::CameraSpecToJson(spec)},
                          {"fps", o.fps},
                          {"frames", frames},
                          {"clap_time_s", clap},
                          {"speed_of_sound", kSpeedOfSound},
                          {"travel_time", o.travel_time},
                          {"cameras", nlohmann::json::array()},
                          {"probes", nlohmann::json::array()}};
  for (std::size_t ci = 0; ci < rig.size(); ++ci) {
    const RigCamera& c = rig[ci];
    const std::filesystem::path video = dir / "videos" / (c.name + ".mkv");
    media::VideoWriterOptions vo;
    vo.crf = o.crf;
    if (o.audio) {
      // The camera's microphone: the clap at its arrival, room noise, a mains hum.
      media::AudioTrack track;
      track.rate = o.audio_rate;
      const auto n = static_cast<std::size_t>(std::llround(frames / o.fps * o.audio_rate));
      track.samples.resize(n);
      const double mic_gain = 0.7 + 0.6 * u01(rng), hum_phase = 2 * M_PI * u01(rng);
      for (std::size_t k = 0; k < n; ++k) {
        const double t_scene = c.start_s + static_cast<double>(k) / o.audio_rate;
        track.samples[k] = static_cast<float>(
            mic_gain * clap_sound(t_scene - clap - c.audio_delay_s) + o.audio_noise * n01(rng) +
            0.3 * o.audio_noise * std::sin(2 * M_PI * 50 * t_scene + hum_phase));
      }
      vo.audio_wav = dir / "videos" / (c.name + ".wav");
      SOI_RETURN_IF_ERROR(media::WriteWav(vo.audio_wav, track));
    }
    SOI_ASSIGN_OR_RETURN(media::VideoWriter writer,
                         media::VideoWriter::Open(video, o.width, o.height, o.fps, vo));
    for (int k = 0; k < frames; ++k) {
      const double t = c.start_s + k / o.fps;
      RenderOptions ro;
      ro.samples_per_pixel = o.samples_per_pixel;
      ro.read_noise = o.read_noise;
      ro.shot_noise = o.shot_noise;
      ro.seed = o.seed * 1000003 + ci * 100003 + static_cast<std::uint64_t>(k);
      image::Image frame;
      Status st = RenderDynamic(scene, *cam, c.T_world_camera, t, ro, &frame);
      if (!st.ok()) return st.WithContext(fmt::format("{} frame {}", c.name, k));
      ApplyColour(&frame, c.gain, c.offset);
      SOI_RETURN_IF_ERROR(writer.Write(frame));
      if (on_frame) on_frame(++done, total);
    }
    SOI_RETURN_IF_ERROR(writer.Finish());
    if (o.audio) std::filesystem::remove(vo.audio_wav, ec);
    Vec3d measured = c.T_world_camera.translation();
    for (int k = 0; k < 3; ++k) measured[k] += o.survey_sigma_m * n01(rng);
    rig_json["cameras"].push_back({{"name", c.name},
                                   {"video", "videos/" + c.name + ".mkv"},
                                   {"row", c.row},
                                   {"column", c.col},
                                   {"position", VecJson(measured)}});
    truth["cameras"].push_back({{"name", c.name},
                                {"start_s", c.start_s},
                                {"offset_to_reference_s", c.start_s - rig[0].start_s},
                                {"T_world_camera", PoseJson(c.T_world_camera)},
                                {"gain", VecJson(c.gain)},
                                {"offset", VecJson(c.offset)},
                                {"audio_delay_s", c.audio_delay_s}});
  }
  // Probes: between neighbouring cameras (a grid: inside a cell), at times every camera filmed,
  // away from the first and last frames.
  double t0 = 0, t1 = 1e300;
  for (const RigCamera& c : rig) {
    t0 = std::max(t0, c.start_s);
    t1 = std::min(t1, c.start_s + (frames - 1) / o.fps);
  }
  t0 += 1 / o.fps;
  t1 -= 1 / o.fps;
  const int cols = o.layout == RigLayout::kGrid ? o.grid_cols : o.cameras;
  const int rows = o.layout == RigLayout::kGrid ? o.grid_rows : 1;
  for (int p = 0; p < o.probes && t1 > t0; ++p) {
    const int c0 = static_cast<int>(u01(rng) * (cols - 1));
    const int r0 = rows > 1 ? static_cast<int>(u01(rng) * (rows - 1)) : 0;
    const double fc = 0.2 + 0.6 * u01(rng), fr = rows > 1 ? 0.2 + 0.6 * u01(rng) : 0.0;
    const double t = t0 + (t1 - t0) * u01(rng);
    auto at = [&](int r, int c) -> const RigCamera& {
      return rig[static_cast<std::size_t>(r * cols + c)];
    };
    std::vector<std::pair<const RigCamera*, double>> corners = {{&at(r0, c0), (1 - fc) * (1 - fr)},
                                                                {&at(r0, c0 + 1), fc * (1 - fr)}};
    if (rows > 1) {
      corners.push_back({&at(r0 + 1, c0), (1 - fc) * fr});
      corners.push_back({&at(r0 + 1, c0 + 1), fc * fr});
    }
    double az = 0, el = 0, lat = 0;
    for (const auto& [c, w] : corners) {
      az += w * c->azimuth_deg;
      el += w * c->elevation_deg;
      lat += w * c->lateral_m;
    }
    // Orientation: the corners' true rotations blended pairwise (slerp), as their positions.
    geom::SE3d top =
        geom::Interpolate(corners[0].first->T_world_camera, corners[1].first->T_world_camera, fc);
    if (rows > 1) {
      const geom::SE3d bottom =
          geom::Interpolate(corners[2].first->T_world_camera, corners[3].first->T_world_camera, fc);
      top = geom::Interpolate(top, bottom, fr);
    }
    const geom::SE3d T(top.rotation(), RigPosition(o, az, el, lat));
    image::Image img;
    RenderOptions ro;
    ro.samples_per_pixel = std::max(4, o.samples_per_pixel);
    Status st = RenderDynamic(scene, *cam, T, t, ro, &img);
    if (!st.ok()) return st.WithContext(fmt::format("probe {}", p));
    const std::string name = fmt::format("probe_{:03d}.png", p);
    SOI_RETURN_IF_ERROR(image::WritePng(dir / "truth" / name, img.view()));
    nlohmann::json ids = nlohmann::json::array(), ws = nlohmann::json::array();
    for (const auto& [c, w] : corners) {
      ids.push_back(c->name);
      ws.push_back(w);
    }
    truth["probes"].push_back({{"image", "truth/" + name},
                               {"cameras", ids},
                               {"weights", ws},
                               {"time_reference_s", t - rig[0].start_s},
                               {"scene_time_s", t},
                               {"T_world_camera", PoseJson(T)}});
    if (on_frame) on_frame(++done, total);
  }
  for (const auto& [path, j] :
       {std::pair{dir / "rig.json", rig_json}, std::pair{dir / "truth" / "truth.json", truth}}) {
    std::ofstream out(path);
    out << j.dump(2) << "\n";
    if (!out) return IoError("cannot write " + path.string());
  }
  return Status::Ok();
}

}  // namespace soi::sim
