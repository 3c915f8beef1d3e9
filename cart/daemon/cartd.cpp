#include "soi/cart/daemon/cartd.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numbers>

#include "soi/cart/backends/sim/sim_camera_source.hpp"
#include "soi/cart/backends/sim/sim_gamepad_client.hpp"
#include "soi/cart/backends/sim/sim_gpio_client.hpp"
#include "soi/cart/camera/options.hpp"
#include "soi/cart/drive/zlac8015d_drive.hpp"
#include "soi/cart/gamepad/usb_gamepad.hpp"
#include "soi/cart/gpio/gpiod_lines.hpp"
#include "soi/cart/motion/plan_io.hpp"
#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/core/log.hpp"
#include "soi/common/coverage/region.hpp"

namespace soi::cart::daemon {

namespace pb = ::soi::v1::cart;
namespace fs = std::filesystem;

namespace {

constexpr const char* kVersion = "0.1.0";

// The simulator's time on this process's steady clock: one Now() round trip fixes the offset
// (both sides run on CLOCK_MONOTONIC, so it does not drift). Thread-safe.
class SimTimeClock final : public Clock {
 public:
  explicit SimTimeClock(std::int64_t offset_ns) : offset_ns_(offset_ns) {}
  std::int64_t NowNs() const override { return SteadyClock::Instance().NowNs() - offset_ns_; }
  bool SleepUntil(std::int64_t deadline_ns) override {
    return SteadyClock::Instance().SleepUntil(deadline_ns + offset_ns_);
  }

 private:
  std::int64_t offset_ns_;
};

pb::SafetyState ToProto(safety::SafetyState s) {
  switch (s) {
    case safety::SafetyState::kDisarmed: return pb::SAFETY_STATE_DISABLED;
    case safety::SafetyState::kEnabled: return pb::SAFETY_STATE_ENABLED;
    case safety::SafetyState::kMoving: return pb::SAFETY_STATE_MOVING;
    case safety::SafetyState::kStopped: return pb::SAFETY_STATE_STOPPED;
    case safety::SafetyState::kEstopLatched: return pb::SAFETY_STATE_ESTOP_LATCHED;
    case safety::SafetyState::kFault: return pb::SAFETY_STATE_FAULT;
  }
  return pb::SAFETY_STATE_UNSPECIFIED;
}

pb::RunState ToProto(RunState s) {
  switch (s) {
    case RunState::kIdle: return pb::RUN_STATE_IDLE;
    case RunState::kRunning: return pb::RUN_STATE_RUNNING;
    case RunState::kPaused: return pb::RUN_STATE_PAUSED;
    case RunState::kDone: return pb::RUN_STATE_DONE;
    case RunState::kStopped: return pb::RUN_STATE_STOPPED;
  }
  return pb::RUN_STATE_IDLE;
}

void SetError(pb::Reply* reply, const Status& s) {
  pb::ErrorCode code = pb::ERROR_CODE_INTERNAL;
  switch (s.code()) {
    case StatusCode::kOk: code = pb::ERROR_CODE_NONE; break;
    case StatusCode::kInvalidArgument:
    case StatusCode::kParseError: code = pb::ERROR_CODE_INVALID_ARGUMENT; break;
    case StatusCode::kFailedPrecondition:
    case StatusCode::kNotFound:
    case StatusCode::kUnavailable: code = pb::ERROR_CODE_FAILED_PRECONDITION; break;
    case StatusCode::kUnsupported: code = pb::ERROR_CODE_UNSUPPORTED; break;
    default: break;
  }
  reply->mutable_error()->set_code(code);
  reply->mutable_error()->set_message(s.message());
}

std::string DefaultRunName(std::int64_t now_ns) {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  const std::size_t n = std::strftime(buf, sizeof(buf), "run-%Y%m%d-%H%M%S", &tm);
  return std::string(buf, n) + "-" + std::to_string((now_ns / 1'000'000) % 1000);
}

void AddPolygon(const scene::Polygon2& poly, pb::MapView::Polygon* out) {
  for (const geom::Vec2d& v : poly) {
    out->add_xy(v.x());
    out->add_xy(v.y());
  }
}

// The console's map of `scene`: walls, the walkable region (its largest piece's outer boundary,
// every piece's holes as obstacles) and the fiducial map.
pb::MapView MakeMapView(const scene::Scene& scene, const fiducial::FiducialSurvey& fiducials) {
  pb::MapView m;
  m.set_scene_name(scene.name);
  const scene::FloorPlan plan(scene);
  for (const scene::Segment& w : plan.walls()) {
    pb::MapView::Segment* seg = m.add_walls();
    seg->set_x0(w.a.x());
    seg->set_y0(w.a.y());
    seg->set_x1(w.b.x());
    seg->set_y1(w.b.y());
  }
  if (scene.walkable.is_explicit()) {
    AddPolygon(scene.walkable.outer, m.mutable_walkable());
    for (const scene::Polygon2& h : scene.walkable.holes) AddPolygon(h, m.add_obstacles());
  } else if (Result<coverage::WalkableRegion> region =
                 coverage::WalkableRegionFromScene(scene, 0.0);
             region.ok() && !region->empty()) {
    const std::vector<coverage::RegionPolygon>& pieces = region->polygons();
    auto area = [](const scene::Polygon2& p) {
      double a = 0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        const geom::Vec2d& u = p[i];
        const geom::Vec2d& v = p[(i + 1) % p.size()];
        a += u.x() * v.y() - v.x() * u.y();
      }
      return std::abs(a) / 2;
    };
    std::size_t largest = 0;
    for (std::size_t i = 1; i < pieces.size(); ++i)
      if (area(pieces[i].outer) > area(pieces[largest].outer)) largest = i;
    AddPolygon(pieces[largest].outer, m.mutable_walkable());
    for (const coverage::RegionPolygon& piece : pieces)
      for (const scene::Polygon2& h : piece.holes) AddPolygon(h, m.add_obstacles());
  }
  for (const fiducial::SurveyedFiducial& sf : fiducials.fiducials) {
    const scene::Fiducial& f = sf.tag;
    pb::MapView::Fiducial* out = m.add_fiducials();
    const geom::Vec3d p = f.pose.translation();
    const geom::Vec3d n = f.normal();
    out->set_id(static_cast<std::uint32_t>(f.id));
    out->set_x(p.x());
    out->set_y(p.y());
    out->set_z(p.z());
    out->set_yaw(std::atan2(n.y(), n.x()));
    out->set_size_m(f.size);
  }
  return m;
}

// The map the cart tracks against (config.hpp, FiducialsSection): the survey the config names, or
// as a labelled oracle the scene's exact tags, stated with a survey's smallest sigmas.
Result<fiducial::FiducialSurvey> LiveFiducialMap(const CartdConfig& c, const scene::Scene& scene) {
  if (!c.fiducials.oracle_scene) {
    Result<fiducial::FiducialSurvey> s = fiducial::LoadFiducialSurvey(c.fiducials.map);
    if (!s.ok()) {
      return Status(s.status().code(),
                    c.file.string() + ": fiducials.map: " + s.status().message());
    }
    if (!s->scene.empty() && s->scene != scene.name) {
      GetLogger("cartd")->warn("fiducial map {} says it maps '{}'; the scene is '{}'",
                               c.fiducials.map.string(), s->scene, scene.name);
    }
    return s;
  }
  GetLogger("cartd")->warn(
      "fiducials: oracle: scene: tracking against the scene's exact tag poses (an oracle no "
      "real cart has; an ablation)");
  fiducial::FiducialSurvey s;
  s.name = scene.name + " (oracle: the scene's exact tags)";
  s.scene = scene.name;
  s.sigma_position_m = 1e-4;
  s.sigma_normal_deg = 0.01;
  for (const scene::Fiducial& f : scene.fiducials)
    s.fiducials.push_back({f, s.sigma_position_m, s.sigma_normal_deg * M_PI / 180});
  return s;
}

}  // namespace

Result<std::unique_ptr<Cartd>> Cartd::Create(CartdConfig config, const BackendRegistry& backends,
                                             Clock* clock) {
  std::unique_ptr<Cartd> d(new Cartd(std::move(config), backends));
  const CartdConfig& c = d->config_;
  SOI_ASSIGN_OR_RETURN(d->scene_, scene::LoadScene(c.scene));
  SOI_ASSIGN_OR_RETURN(d->fiducial_map_, LiveFiducialMap(c, d->scene_));
  d->map_view_ = MakeMapView(d->scene_, d->fiducial_map_);
  if (c.data_dir.empty()) return InvalidArgument(c.file.string() + ": data_dir is required");
  if (clock != nullptr) {
    d->clock_ = clock;
  } else if (c.clock == ClockSource::kSim) {
    SOI_ASSIGN_OR_RETURN(auto client,
                         sim::SimLink::Connect(c.sim.socket, "soi-cartd-clock",
                                               std::chrono::milliseconds(c.sim.reply_timeout_ms)));
    if (client->hello().lockstep) {
      return Unsupported("clock: sim: soi-sim at " + c.sim.socket +
                         " runs in lockstep; use clock: lockstep, or start it without --lockstep");
    }
    SOI_ASSIGN_OR_RETURN(const sim::SimTimeMap map,
                         sim::SimTimeMap::Measure(*client, SteadyClock::Instance()));
    d->owned_clock_ = std::make_unique<SimTimeClock>(map.offset_ns());
    d->clock_ = d->owned_clock_.get();
  } else if (c.clock == ClockSource::kLockstep) {
    // A step renders the frames due on the way: far longer than a request's usual reply.
    SOI_ASSIGN_OR_RETURN(
        auto lockstep,
        LockstepClock::Connect(c.sim.socket,
                               std::max(std::chrono::milliseconds(60000),
                                        std::chrono::milliseconds(c.sim.reply_timeout_ms))));
    d->lockstep_ = lockstep.get();
    d->owned_clock_ = std::move(lockstep);
    d->clock_ = d->owned_clock_.get();
  } else {
    d->clock_ = &SteadyClock::Instance();
  }
  SOI_ASSIGN_OR_RETURN(d->supervisor_,
                       safety::SafetySupervisor::Create(
                           *d->clock_, c.safety,
                           [p = d.get()](const safety::SafetyEvent& e) { p->OnSafetyEvent(e); }));
  motion::FollowerOptions follower;
  follower.wheel_diameter_m = c.wheel_diameter_m;
  follower.track_width_m = c.track_width_m;
  follower.max_wheel_rad_s = c.drive.zlac8015d.drive.max_wheel_rad_s;
  follower.max_yaw_rate = c.zigzag.turn_rate;
  follower.max_accel = c.zigzag.max_accel;
  SOI_RETURN_IF_ERROR(follower.Validate());
  d->run_ = std::make_unique<RunController>(d->scene_, c.data_dir, follower);
  SOI_RETURN_IF_ERROR(d->MakeDevices());
  return d;
}

Cartd::~Cartd() {
  (void)Shutdown();
}

Status Cartd::MakeDevices() {
  const CartdConfig& c = config_;
  // Each section's backend was checked against the registry when the config was read; a
  // config built by hand may still name one this registry lacks.
  auto missing = [&c](const char* section, const std::string& type) {
    return InvalidArgument(c.file.string() + ": " + section + ".type '" + type +
                           "' is not a backend of this build");
  };
  const auto* drive = backends_->drives.Find(c.drive.type);
  if (drive == nullptr) return missing("drive", c.drive.type);
  SOI_ASSIGN_OR_RETURN(drive_, drive->make(c, *clock_));
  const auto* gpio = backends_->gpio.Find(c.gpio.type);
  if (gpio == nullptr) return missing("gpio", c.gpio.type);
  SOI_ASSIGN_OR_RETURN(gpio_, gpio->make(c, *clock_));
  const auto* camera = backends_->cameras.Find(c.camera.type);
  if (camera == nullptr) return missing("camera", c.camera.type);
  SOI_ASSIGN_OR_RETURN(camera_, camera->make(c, *clock_));
  const auto* gamepad = backends_->gamepads.Find(c.gamepad.type);
  if (gamepad == nullptr) return missing("gamepad", c.gamepad.type);
  SOI_ASSIGN_OR_RETURN(gamepad_, gamepad->make(c, *clock_));
  if (!drive_ || !gpio_ || !camera_)
    return InvalidArgument(c.file.string() + ": the drive, gpio and camera sections are required");
  return Status::Ok();
}

Status Cartd::Start() {
  auto log = GetLogger("cartd");
  const CartdConfig& c = config_;
  // The drive first: its watchdog protects everything that follows.
  SOI_RETURN_IF_ERROR(drive_->Configure());
  SOI_RETURN_IF_ERROR(drive_->Activate());
  SOI_RETURN_IF_ERROR(gpio_->Configure());
  SOI_RETURN_IF_ERROR(gpio_->Activate());
  if (gamepad_) {
    SOI_RETURN_IF_ERROR(gamepad_->Configure());
    SOI_RETURN_IF_ERROR(gamepad_->Activate());
  }
  SOI_RETURN_IF_ERROR(camera_->Configure());
  SOI_ASSIGN_OR_RETURN(camera_format_, camera_->Negotiate(c.camera.format));

  // The intrinsics: the config's calibration, else what the camera itself states.
  std::optional<camera::CameraSpec> spec = c.camera.model;
  std::string intrinsics_source =
      c.camera.model_file.empty() ? std::string("camera.model") : c.camera.model_file.string();
  if (!spec) {
    spec = camera_->StatedIntrinsics();
    intrinsics_source = c.camera.oracle_intrinsics ? "oracle: simulator" : "stated by the camera";
  }
  if (!spec) {
    return InvalidArgument(
        c.file.string() + ": camera.model is required for a " + c.camera.type +
        " camera, which states no intrinsics of its own: the calibration (the camera-MODEL.yaml "
        "`soi calibrate intrinsics` writes) or the mirror's nominal spec, docs/camera-models.md");
  }
  if (c.camera.oracle_intrinsics) {
    log->warn(
        "camera: intrinsics: oracle: tracking with the simulator's own camera spec (an oracle no "
        "real cart has; every pose figure of this run is an oracle on the intrinsics)");
  }
  SOI_ASSIGN_OR_RETURN(camera_model_, camera::CreateCameraModel(*spec));
  LocalizerOptions lo;
  lo.tracker = c.tracking;
  lo.tracker.intrinsics_sigma_px = c.camera.model_sigma_px;
  if (c.map_sigma_from_map) lo.tracker.map_sigma_m = fiducial_map_.sigma_position_m;
  lo.filter = c.pose_filter;
  lo.corner_bearings = c.corner_bearings;
  lo.wheel_diameter_m = c.wheel_diameter_m;
  lo.track_width_m = c.track_width_m;
  SOI_ASSIGN_OR_RETURN(fiducial::FiducialMap live_map, fiducial_map_.Map());
  SOI_ASSIGN_OR_RETURN(
      localizer_, Localizer::Create(scene_, std::move(live_map), *camera_model_, lo, odometry_));

  metadata_.software_version = std::string("soi-cartd ") + kVersion;
  metadata_.camera_intrinsics = camera::CameraSpecToJson(*spec);
  metadata_.config = {{"cart", c.name},
                      {"scene", scene_.name},
                      {"intrinsics", intrinsics_source},
                      {"fiducial_map", c.fiducials.oracle_scene ? std::string("oracle: scene")
                                                                : c.fiducials.map.string()},
                      {"wheel_diameter_m", c.wheel_diameter_m},
                      {"track_width_m", c.track_width_m}};
  // The bundle adjustment's prior: the map as surveyed, with its stated sigmas.
  metadata_.fiducials = fiducial_map_.MetadataFiducials();
  metadata_.floor_plan = {{"scene_file", c.scene.string()}};

  std::error_code ec;
  fs::create_directories(c.data_dir, ec);
  if (ec) return IoError("creating data_dir " + c.data_dir.string() + ": " + ec.message());

  api::ApiServerOptions ao;
  ao.socket_path = c.api.socket;
  ao.rate_limit_hz = c.api.rate_limit_hz;
  fs::create_directories(fs::path(ao.socket_path).parent_path(), ec);
  serialized_ = std::make_unique<SerializedHandler>(*this);
  SOI_ASSIGN_OR_RETURN(api_, api::ApiServer::Start(ao, *serialized_, *clock_));
  if (c.console) {
    fs::create_directories(fs::path(c.console->token_file).parent_path(), ec);
    auto con = console::ConsoleServer::Start(*c.console, *serialized_, *clock_);
    if (!con.ok()) return con.status().WithContext(c.file.string() + ": console");
    console_ = std::move(*con);
    // The token goes to the log once, when it is made; later starts name the file only.
    if (console_->token_created()) {
      log->warn("console: {} (a new access token; it is kept in {})", console_->login_url(),
                c.console->token_file);
    } else {
      log->info("console: {} (access token in {})", console_->url(), c.console->token_file);
    }
    SetPreviewSink([con = console_.get()](std::shared_ptr<const std::string> jpeg) {
      con->PublishPreview(std::move(jpeg));
    });
  }
  log_lines_ = std::make_shared<LogLineSink>([this] { return clock_->NowNs(); },
                                             [this](const pb::LogLine& line) {
                                               if (api_) api_->PublishLog(line);
                                               if (console_) console_->PublishLog(line);
                                             });
  log_lines_->set_level(spdlog::level::info);
  AddLogSink(log_lines_);

  if (!c.sim.socket.empty()) {
    // The simulator's `failure power loss` kills the processes registered here, as a real power
    // loss would.
    SOI_ASSIGN_OR_RETURN(auto client, sim::SimLink::Connect(c.sim.socket, "soi-cartd"));
    SOI_RETURN_IF_ERROR(client->RegisterCart(static_cast<int>(getpid())));
  }

  if (c.preview.enabled) {
    std::lock_guard lock(preview_mu_);
    SOI_ASSIGN_OR_RETURN(preview_,
                         capture::PreviewEncoder::Create(*camera_model_, c.preview, preview_sink_));
    log->info("preview: {}x{} panorama, elevation {:.1f} .. {:.1f} deg, {} Hz, quality {}",
              preview_->width(), preview_->height(), preview_->elevation_min_deg(),
              preview_->elevation_max_deg(), c.preview.hz, c.preview.jpeg_quality);
  }
  StartLive();

  if (lockstep_ != nullptr) {
    // Before each step every frame announced is through the pipeline (the recording one, or the
    // live one between runs): the next cycle sees its pose, and no frame is dropped for speed.
    // Frames before the floor went to a pipeline since stopped (it took them; the camera never
    // hands them to the next one).
    lockstep_->SetDrain([this](std::uint64_t sequence_end) {
      const capture::CapturePipeline* p = pipeline_ ? pipeline_.get() : live_.get();
      return p == nullptr || sequence_end <= lockstep_floor_ ||
             p->WaitTaken(sequence_end, std::chrono::seconds(2));
    });
  }
  started_ = true;
  control_thread_ = std::thread([this] { ControlLoop(); });
  log->info("soi-cartd {} ready: scene '{}', drive {}, camera {} {}x{}, API {}", kVersion,
            scene_.name, drive_->name(), camera_->name(), camera_format_.width,
            camera_format_.height, c.api.socket);
  systemd_.Ready("ready: scene " + scene_.name);
  return Status::Ok();
}

Status Cartd::Shutdown() {
  if (shut_down_) return Status::Ok();
  shut_down_ = true;
  shutting_down_ = true;  // no live pipeline comes back once the run has ended
  auto log = GetLogger("cartd");
  systemd_.Stopping();
  Status first;
  auto keep = [&](const Status& s) {
    if (!s.ok() && first.ok()) first = s;
    if (!s.ok()) log->warn("shutdown: {}", s.ToString());
  };
  if (started_) {
    // End the run and stop the wheels from the control thread, then stop it.
    keep(OnControl([this] {
      if (run_->active()) EndRun(false, "daemon shutting down");
      supervisor_->RequestStop(safety::EventSource::kOther, "daemon shutting down");
      return Status::Ok();
    }));
    stop_ = true;
    if (control_thread_.joinable()) control_thread_.join();
  }
  if (log_lines_) RemoveLogSink(log_lines_);
  if (console_) {
    SetPreviewSink({});
    console_->Stop();
  }
  if (api_) api_->Stop();
  // Ramp to zero and disable (the backend waits for the wheels to stop).
  if (drive_ && drive_->active()) keep(drive_->Deactivate());
  if (pipeline_) {
    keep(pipeline_->Stop());
    pipeline_.reset();
  }
  StopLive();
  if (preview_) preview_->Stop();  // the pointer stays: the sink setters may still look
  if (camera_ && camera_->active()) keep(camera_->Deactivate());
  // The GPIO outputs (status LED, beeper, fiducial lights) carry no safety: a lost GPIO backend
  // that cannot switch them off is logged, not a failed shutdown.
  if (gpio_ && gpio_->active()) {
    if (Status s = gpio_->Deactivate(); !s.ok()) log->warn("shutdown: {}", s.ToString());
  }
  if (gamepad_ && gamepad_->active()) keep(gamepad_->Deactivate());
  for (hal::Device* d : std::initializer_list<hal::Device*>{drive_.get(), camera_.get(),
                                                            gpio_.get(), gamepad_.get()})
    if (d && d->state() != hal::DeviceState::kUnconfigured) (void)d->Cleanup();
  log->info("soi-cartd stopped");
  return first;
}

void Cartd::Post(std::function<void()> task) {
  std::lock_guard lock(tasks_mu_);
  tasks_.push_back(std::move(task));
}

Status Cartd::OnControl(std::function<Status()> task) {
  if (std::this_thread::get_id() == control_thread_.get_id() || !control_thread_.joinable())
    return task();
  auto promise = std::make_shared<std::promise<Status>>();
  std::future<Status> result = promise->get_future();
  Post([promise, t = std::move(task)] { promise->set_value(t()); });
  if (result.wait_for(std::chrono::seconds(2)) != std::future_status::ready)
    return Status(StatusCode::kTimeout, "the control loop did not answer within 2 s");
  return result.get();
}

void Cartd::ControlLoop() {
  auto log = GetLogger("cartd");
  const auto period = static_cast<std::int64_t>(1e9 / config_.control_hz);
  if (lockstep_ != nullptr) lockstep_->BecomeConductor();
  std::int64_t next = clock_->NowNs();
  std::int64_t last = next;
  while (!stop_) {
    const std::int64_t now = clock_->NowNs();
    const double dt = static_cast<double>(now - last) * 1e-9;
    last = now;
    Cycle(now, dt);
    next += period;
    if (next < clock_->NowNs()) next = clock_->NowNs();  // overran: no catch-up burst
    clock_->SleepUntil(next);
  }
  // Leave the wheels at zero whatever happened.
  if (drive_->active() && drive_->latched_fault().ok()) (void)drive_->Write({});
  if (lockstep_ != nullptr) {
    lockstep_->LeaveConductor();
    const LockstepStats s = lockstep_->stats();
    log->info(
        "lockstep: {:.1f} s of simulator time in {:.1f} s ({:.2f} x real time), {} steps, "
        "{:.1f} s waiting for the pipeline ({} drains gave up), {:.1f} s for the simulator",
        static_cast<double>(s.sim_ns) * 1e-9, static_cast<double>(s.wall_ns) * 1e-9, s.speed(),
        s.steps, static_cast<double>(s.drain_wall_ns) * 1e-9, s.drain_timeouts,
        static_cast<double>(s.step_wall_ns) * 1e-9);
  }
}

hal::WheelSpeeds Cartd::TeleopWheels(double v, double w) const {
  const double r = 0.5 * config_.wheel_diameter_m;
  v = std::clamp(v, -config_.teleop_max_speed_m_s, config_.teleop_max_speed_m_s);
  w = std::clamp(w, -config_.teleop_max_turn_rad_s, config_.teleop_max_turn_rad_s);
  return {(v - 0.5 * w * config_.track_width_m) / r, (v + 0.5 * w * config_.track_width_m) / r};
}

motion::PoseEstimate Cartd::PoseForRun() const {
  const LivePose live = localizer_->Live();
  motion::PoseEstimate p;
  p.pose = live.pose;
  p.covariance = live.valid ? live.covariance : Eigen::Matrix3d::Identity() * 100.0;
  return p;
}

// One control cycle: read the inputs, decide, write the outputs. Everything here runs on the
// control thread, which every device but the camera is bound to.
void Cartd::Cycle(std::int64_t now, double dt) {
  RunPostedTasks();
  CycleInputs in = ReadInputs();
  const safety::CycleOutput out = Decide(now, dt, &in);
  WriteOutputs(now, out, in);
}

// The API's and console's commands, in the order they were posted.
void Cartd::RunPostedTasks() {
  std::deque<std::function<void()>> tasks;
  {
    std::lock_guard lock(tasks_mu_);
    tasks.swap(tasks_);
  }
  for (auto& t : tasks) t();
}

// GPIO, the drive's feedback and the gamepad, each handed to the supervisor as it is read.
Cartd::CycleInputs Cartd::ReadInputs() {
  auto log = GetLogger("cartd");
  CycleInputs in;
  std::vector<hal::GpioEvent>& events = in.events;
  // GPIO before and after the drive read: an e-stop seen first skips the read (its round trip
  // would only delay the stop), one arriving during it still makes this cycle (Decide).
  PollGpio(&events);
  in.estop_edge = std::any_of(events.begin(), events.end(), [](const hal::GpioEvent& e) {
    return e.line == hal::InputLine::kEstop && e.active;
  });
  if (Status s = in.estop_edge ? Status::Ok() : drive_->Read(&feedback_);
      s.ok() && !in.estop_edge) {
    supervisor_->OnDriveFeedback(feedback_);
    odometry_.Add({feedback_.stamp_ns, feedback_.left_angle_rad, feedback_.right_angle_rad,
                   feedback_.left_counts, feedback_.right_counts});
  }
  supervisor_->OnDriveLatchedFault(drive_->latched_fault());

  if (gamepad_) {
    hal::GamepadState pad;
    if (gamepad_->Poll(&pad).ok() && pad.connected) {
      supervisor_->OnGamepadDeadman(pad.deadman);
      const bool console_holds = authority_.Held();
      // The pad on the cart drives when no console client holds control.
      if (!console_holds && !run_->active() && pad.deadman) {
        supervisor_->SetControlAuthority(true);
        safety::OperatorCommand cmd;
        cmd.sequence = ++gamepad_sequence_;
        cmd.deadman = pad.deadman;
        cmd.source = safety::CommandSource::kGamepad;
        cmd.wheels = TeleopWheels(pad.axes[1] * config_.teleop_max_speed_m_s,
                                  -pad.axes[0] * config_.teleop_max_turn_rad_s);
        supervisor_->OnOperatorCommand(cmd);
      }
    }
  }
  return in;
}

// The GPIO lines' events. A backend that fails (a lost line, an unplugged expander) leaves the
// e-stop unknown: the supervisor latches the cart (OnGpioHealth) and ReopenGpio tries a fresh
// backend once a second until one reads again.
void Cartd::PollGpio(std::vector<hal::GpioEvent>* events) {
  Status s = gpio_->active() ? gpio_->WaitEvents(0, events)
                             : Unavailable(gpio_->name() + " is not open (" +
                                           std::string(hal::DeviceStateName(gpio_->state())) + ")");
  supervisor_->OnGpioHealth(s);
}

void Cartd::ReopenGpio(std::int64_t now) {
  if (!supervisor_->gpio_lost() || now < gpio_retry_ns_) return;
  gpio_retry_ns_ = now + kNanosPerSecond;
  auto log = GetLogger("cartd");
  const auto* backend = backends_->gpio.Find(config_.gpio.type);
  if (backend == nullptr) return;  // MakeDevices found it; a registry does not change
  auto fresh = backend->make(config_, *clock_);
  if (!fresh.ok()) {
    log->info("gpio: still lost: {}", fresh.status().ToString());
    return;
  }
  // The old backend goes first: a real one holds the lines, and a second request would be
  // refused as busy. A fresh one that fails stays (not active) until the next attempt.
  if (gpio_->active()) (void)gpio_->Deactivate();
  gpio_ = std::move(fresh).value();
  Status s = gpio_->Configure();
  if (s.ok()) s = gpio_->Activate();
  if (!s.ok()) {
    log->info("gpio: still lost: {}", s.ToString());
    return;
  }
  log->warn("gpio: {} open again; re-arm to move", gpio_->name());
}

// Once a second: a step of the wall clock against the monotonic one (NTP's first sync on a cart
// that booted offline, an operator's `date -s`) is logged, since the log's times jump with it.
// Nothing else here reads the wall clock but default run names: control, timeouts, watchdog
// pings and frame stamps are on the daemon's clock.
void Cartd::WatchWallClock() {
  const std::int64_t steady = SteadyClock::Instance().NowNs();
  if (wall_check_steady_ns_ != 0 && steady - wall_check_steady_ns_ < kNanosPerSecond) return;
  const std::int64_t wall = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count();
  if (wall_check_steady_ns_ != 0) {
    const std::int64_t step = (wall - wall_check_wall_ns_) - (steady - wall_check_steady_ns_);
    if (std::abs(step) > kNanosPerSecond / 2) {
      GetLogger("cartd")->warn(
          "wall clock stepped by {:+.1f} s; the log's times jump with it, the daemon's timing "
          "(its {} clock) does not",
          static_cast<double>(step) * 1e-9,
          config_.clock == ClockSource::kSteady ? "steady" : "simulator's");
    }
  }
  wall_check_steady_ns_ = steady;
  wall_check_wall_ns_ = wall;
}

// The run's wheel command, a last look at GPIO, and the supervisor's decision.
safety::CycleOutput Cartd::Decide(std::int64_t now, double dt, CycleInputs* in) {
  auto log = GetLogger("cartd");
  std::vector<hal::GpioEvent>& events = in->events;
  // The run.
  if (waiting_for_fix_) {
    // The run is supervised from its start: hold the wheels still (a fresh zero command) until
    // the first fix, so the supervisor's command timeout does not end it meanwhile.
    supervisor_->OnRunCommand({});
    const LivePose live = localizer_->Live();
    if (live.valid) {
      waiting_for_fix_ = false;
      if (Status s = run_->Begin(PoseForRun()); !s.ok()) {
        log->error("run: {}", s.ToString());
        supervisor_->EndRun();
        EndRun(false, s.message());
      }
    } else if (now > fix_deadline_ns_) {
      waiting_for_fix_ = false;
      supervisor_->EndRun();
      EndRun(false, "no fiducial fix within 10 s of the start" +
                        (live.no_fix_reason.empty() ? std::string()
                                                    : "; last frame: " + live.no_fix_reason));
    }
  }
  if (run_->snapshot().state == RunState::kRunning) {
    const motion::FollowerCommand cmd = run_->Update(PoseForRun(), dt);
    supervisor_->OnRunCommand(cmd.wheels);
    if (cmd.done) {
      supervisor_->EndRun();
      EndRun(true, "all rows covered");
    }
  }

  if (!in->estop_edge) PollGpio(&events);
  for (const hal::GpioEvent& e : events) supervisor_->OnGpioEvent(e);

  return supervisor_->Cycle();
}

// The cycle's one drive write (or e-stop), then what follows from the decision: the run paused
// or ended, coverage, the live camera, the status LED, the watchdog ping and the snapshot.
void Cartd::WriteOutputs(std::int64_t now, const safety::CycleOutput& out, const CycleInputs& in) {
  auto log = GetLogger("cartd");
  const std::vector<hal::GpioEvent>& events = in.events;
  bool reached_drive = false;  // a quick stop or a speed write the drive acknowledged
  if (out.emergency_stop) {
    if (Status s = drive_->EmergencyStop(); !s.ok()) {
      log->error("e-stop: {}", s.ToString());
    } else {
      reached_drive = true;
    }
  }
  if (drive_->active() && drive_->latched_fault().ok()) {
    const Status ws = drive_->Write(out.command);
    supervisor_->OnDriveWriteResult(ws);
    last_command_ = out.command;
    reached_drive = reached_drive || ws.ok();
  }
  // Latency ends here, not after the pause below: stopping the capture flushes the dataset.
  MeasureLatency(out, events, reached_drive, clock_->NowNs());
  if (out.end_run && (run_->active() || waiting_for_fix_)) {
    const std::string why(safety::StopReasonName(out.end_run_reason));
    // A safety stop pauses (the operator clears the cause, re-arms, enables and resumes); judge
    // by the state as well as the reason, since a stalled drive can first show as the run's
    // command timeout.
    // A lost operator link (or a released gamepad deadman) pauses too: the operator reconnects
    // and resumes where the run was.
    const bool safety_stop = out.state == safety::SafetyState::kEstopLatched ||
                             out.state == safety::SafetyState::kFault ||
                             !drive_->latched_fault().ok() ||
                             out.end_run_reason == safety::StopReason::kBumperFront ||
                             out.end_run_reason == safety::StopReason::kBumperRear ||
                             out.end_run_reason == safety::StopReason::kRunUnsupervised;
    if (safety_stop) {
      PauseRun(why);
    } else {
      EndRun(false, why);
    }
  }
  if (run_->snapshot().state == RunState::kRunning && !supervisor_->run_active()) {
    // The supervisor's run ended without telling this cycle why (its event says): follow it.
    if (!drive_->latched_fault().ok()) {
      PauseRun("drive fault");
    } else {
      EndRun(false, "the safety supervisor ended the run");
    }
  }

  // Coverage grows with the frames written.
  if (pipeline_) {
    const capture::CaptureCounters cc = pipeline_->counters();
    if (cc.written > coverage_written_) {
      const LivePose live = localizer_->Live();
      for (; coverage_written_ < cc.written; ++coverage_written_)
        if (live.valid) run_->AddFrame(live.pose.x, live.pose.y);
    }
    if ((capture_stopped_ || !pipeline_->running()) && run_->active()) {
      const capture::StopInfo si = pipeline_->stop_info();
      const std::string why = std::string("capture stopped: ") +
                              std::string(capture::StopReasonName(si.reason)) + ": " + si.message;
      supervisor_->RequestStop(safety::EventSource::kOther, why);
      supervisor_->EndRun();
      EndRun(false, why);
    }
  }
  // The live camera: replaced after a camera failure, retried once a second.
  if (live_ && (live_stopped_ || !live_->running())) StopLive();
  if (!live_ && !pipeline_ && config_.capture.live && now >= live_retry_ns_) StartLive();
  (void)gpio_->WriteOutput(hal::OutputLine::kStatusLed, out.drive_enabled);
  ReopenGpio(now);
  WatchWallClock();
  systemd_.Ping(SteadyClock::Instance().NowNs());
  UpdateStatus(now);
}

void Cartd::StartLive() {
  if (!config_.capture.live || shutting_down_ || live_ || pipeline_) return;
  auto log = GetLogger("cartd");
  live_retry_ns_ = clock_->NowNs() + kNanosPerSecond;
  if (!camera_->active()) {
    if (Status s = camera_->Activate(); !s.ok()) {
      log->warn("live camera: {}", s.ToString());
      return;
    }
  }
  capture::CaptureOptions co;
  co.queue_capacity = config_.capture.queue_frames;
  co.disk_reserve_bytes = 0;
  capture::PipelineDeps deps;
  deps.camera = camera_.get();
  deps.analyzer = localizer_.get();
  deps.clock = clock_;
  deps.preview = preview_.get();
  deps.on_stop = [this](const capture::StopInfo& si) {
    GetLogger("cartd")->warn("live camera stopped: {} ({})", capture::StopReasonName(si.reason),
                             si.message);
    live_stopped_ = true;  // the control loop restarts it (on_stop must not Stop())
  };
  Result<std::unique_ptr<capture::CapturePipeline>> p =
      capture::CapturePipeline::StartLive(camera_format_, co, std::move(deps));
  if (!p.ok()) {
    log->warn("live camera: {}", p.status().ToString());
    (void)camera_->Deactivate();
    return;
  }
  live_ = std::move(*p);
  live_stopped_ = false;
}

void Cartd::StopLive() {
  if (!live_) return;
  if (Status s = live_->Stop(); !s.ok()) GetLogger("cartd")->warn("live camera: {}", s.ToString());
  lockstep_floor_ = std::max(lockstep_floor_, live_->taken_end());
  live_.reset();
}

Status Cartd::StartCapture() {
  StopLive();  // the recording pipeline takes the camera over (it stays active)
  if (!camera_->active()) {
    if (Status s = camera_->Activate(); !s.ok()) {
      StartLive();
      return s;
    }
  }
  capture::CaptureOptions co;
  co.jpeg_quality = config_.capture.jpeg_quality;
  co.encoder_threads = config_.capture.encoder_threads;
  co.queue_capacity = config_.capture.queue_frames;
  co.disk_reserve_bytes = static_cast<std::uint64_t>(config_.capture.disk_reserve_mb * 1024 * 1024);
  co.durability = config_.capture.durability;
  co.append = true;  // a resumed run continues its dataset
  capture::PipelineDeps deps;
  deps.camera = camera_.get();
  deps.analyzer = localizer_.get();
  deps.poses = localizer_.get();
  deps.clock = clock_;
  deps.preview = preview_.get();
  if (config_.capture.free_space_from_sim) {
    // Called on the writer thread only, so one client of its own serves it.
    auto client = std::make_shared<std::unique_ptr<sim::SimLink>>();
    deps.free_space = [client,
                       socket = config_.sim.socket](const fs::path& dir) -> Result<std::uint64_t> {
      if (!*client) {
        SOI_ASSIGN_OR_RETURN(*client, sim::SimLink::Connect(socket, "soi-cartd-disk"));
      }
      SOI_ASSIGN_OR_RETURN(const bool full, (*client)->DiskFull());
      if (full) return std::uint64_t{0};
      return capture::StatvfsFreeSpace(dir);
    };
  }
  deps.on_stop = [this](const capture::StopInfo& si) {
    GetLogger("cartd")->warn("capture stopped: {} ({})", capture::StopReasonName(si.reason),
                             si.message);
    capture_stopped_ = true;  // the control loop ends the run (on_stop must not Stop())
  };
  Result<std::unique_ptr<capture::CapturePipeline>> p = capture::CapturePipeline::Start(
      run_->dataset_dir(), metadata_, camera_format_, co, std::move(deps));
  if (!p.ok()) {
    (void)camera_->Deactivate();
    StartLive();
    return p.status();
  }
  pipeline_ = std::move(*p);
  capture_stopped_ = false;
  coverage_written_ = 0;
  (void)gpio_->WriteOutput(hal::OutputLine::kFiducialLights, true);
  return Status::Ok();
}

void Cartd::StopCapture(const std::string& why) {
  auto log = GetLogger("cartd");
  if (pipeline_) {
    if (Status s = pipeline_->Stop(); !s.ok()) log->error("capture: {}", s.ToString());
    const capture::CaptureCounters cc = pipeline_->counters();
    log->info("capture stopped ({}): {} captured, {} written, {} dropped", why, cc.captured,
              cc.written, cc.dropped_total());
    lockstep_floor_ = std::max(lockstep_floor_, pipeline_->taken_end());
    pipeline_.reset();
  }
  if (config_.capture.live && !shutting_down_) {
    StartLive();  // the camera stays active: the live pose and the preview go on
  } else {
    // A paused run's live pipeline may hold the camera: a device is used by one thread at a
    // time, so it stops first (a Deactivate under its Dequeue took the reply the capture thread
    // was polling for, and shutdown hung in the join; found by the fault campaign).
    StopLive();
    if (camera_->active()) (void)camera_->Deactivate();
  }
  (void)gpio_->WriteOutput(hal::OutputLine::kFiducialLights, false);
}

void Cartd::SetPreviewSink(capture::PreviewSink sink) {
  std::lock_guard lock(preview_mu_);
  preview_sink_ = sink;
  if (preview_) preview_->SetSink(std::move(sink));
}

std::shared_ptr<const std::string> Cartd::LatestPreview() const {
  std::lock_guard lock(preview_mu_);
  return preview_ ? preview_->latest() : nullptr;
}

std::optional<capture::PreviewCounters> Cartd::PreviewStats() const {
  std::lock_guard lock(preview_mu_);
  if (!preview_) return std::nullopt;
  return preview_->counters();
}

void Cartd::PauseRun(const std::string& reason) {
  waiting_for_fix_ = false;
  StopCapture(reason);
  run_->Pause();
  Publish(pb::EVENT_KIND_RUN, "run-paused", reason);
}

Status Cartd::ResumeRun() {
  if (run_->snapshot().state != RunState::kPaused)
    return FailedPrecondition("the run is not paused");
  SOI_RETURN_IF_ERROR(supervisor_->StartRun());
  if (Status s = StartCapture(); !s.ok()) {
    supervisor_->EndRun();
    return s;
  }
  waiting_for_fix_ = true;
  fix_deadline_ns_ = clock_->NowNs() + 10 * kNanosPerSecond;
  Publish(pb::EVENT_KIND_RUN, "run-resumed", run_->snapshot().name);
  return Status::Ok();
}

void Cartd::MeasureLatency(const safety::CycleOutput& out,
                           const std::vector<hal::GpioEvent>& events, bool reached_drive,
                           std::int64_t written_ns) {
  for (const hal::GpioEvent& e : events)
    if (e.line == hal::InputLine::kEstop && e.active) estop_edge_ns_ = e.stamp_ns;
  // A latency ends with a stop the drive acknowledged; a cycle whose write failed ends none (the
  // edge waits for the next cycle's write).
  const bool zero = out.command.left == 0 && out.command.right == 0;
  if (reached_drive && estop_edge_ns_ && zero) {
    last_estop_latency_ms_ = static_cast<double>(written_ns - *estop_edge_ns_) * 1e-6;
    estop_edge_ns_.reset();
  }
  if (reached_drive && out.reason == safety::StopReason::kDeadman && zero && was_moving_ &&
      last_teleop_ns_ > 0)
    last_deadman_stop_ms_ = static_cast<double>(written_ns - last_teleop_ns_) * 1e-6;
  if (reached_drive) was_moving_ = out.motion_allowed && !zero;
}

void Cartd::EndRun(bool done, const std::string& reason) {
  waiting_for_fix_ = false;
  StopCapture(reason);
  run_->End(done, reason);
  Publish(pb::EVENT_KIND_RUN, done ? "run-done" : "run-stopped", reason);
}

Status Cartd::StartRun(const pb::StartRun& r) {
  if (run_->active()) return FailedPrecondition("a run is already active");
  coverage::ZigzagOptions z = config_.zigzag;
  const pb::ZigzagParameters& p = r.zigzag();
  if (p.row_spacing_m() > 0) z.row_spacing = p.row_spacing_m();
  if (p.speed_m_s() > 0) z.speed = p.speed_m_s();
  if (p.margin_m() > 0) z.wall_margin = p.margin_m();
  for (const pb::DenseArea& a : p.dense_areas()) {
    if (a.xy_size() % 2 != 0) {
      return InvalidArgument("zigzag.dense_areas '" + a.name() + "': xy has " +
                             std::to_string(a.xy_size()) + " numbers, expected x, y pairs");
    }
    coverage::DenseArea d;
    d.name = a.name();
    d.row_spacing = a.row_spacing_m();
    for (int i = 0; i + 1 < a.xy_size(); i += 2) d.area.emplace_back(a.xy(i), a.xy(i + 1));
    z.dense_areas.push_back(std::move(d));
  }
  if (p.auto_angle()) {
    z.row_angle.reset();
  } else if (p.row_angle_rad() != 0) {
    z.row_angle = p.row_angle_rad();
  }
  SOI_RETURN_IF_ERROR(z.Validate());
  const std::string name = r.run_name().empty() ? DefaultRunName(clock_->NowNs()) : r.run_name();
  const LivePose live = localizer_->Live();
  std::optional<geom::Vec2d> start;
  if (live.valid) start = geom::Vec2d(live.pose.x, live.pose.y);
  SOI_RETURN_IF_ERROR(run_->Prepare(name, z, r.resume(), start));
  SOI_RETURN_IF_ERROR(supervisor_->StartRun());
  if (Status s = StartCapture(); !s.ok()) {
    supervisor_->EndRun();
    run_->End(false, s.message());
    return s;
  }
  // Motion waits for the first fiducial fix of this capture.
  waiting_for_fix_ = true;
  fix_deadline_ns_ = clock_->NowNs() + 10 * kNanosPerSecond;
  Publish(pb::EVENT_KIND_RUN, "run-started", name);
  return Status::Ok();
}

// The API's requests, one handler each: whether it needs control authority, and what it does.
// Handlers run on the API or console thread (one at a time, through SerializedHandler) and
// reach the devices only through tasks on the control thread (OnControl, Post).
struct Cartd::Route {
  bool needs_authority = false;
  Status (Cartd::*handle)(RequestContext& r) = nullptr;
};

const Cartd::Route* Cartd::FindRoute(pb::Request::CommandCase command) {
  static const std::map<pb::Request::CommandCase, Route> routes = {
      {pb::Request::kGetStatus, {false, &Cartd::OnGetStatus}},
      {pb::Request::kAcquireControl, {false, &Cartd::OnAcquireControl}},
      {pb::Request::kReleaseControl, {false, &Cartd::OnReleaseControl}},
      {pb::Request::kDrive, {true, &Cartd::OnDrive}},
      {pb::Request::kEnable, {true, &Cartd::OnEnable}},
      {pb::Request::kDisable, {false, &Cartd::OnDisable}},
      {pb::Request::kEstop, {false, &Cartd::OnEstop}},  // any client, authority or not
      {pb::Request::kRearm, {true, &Cartd::OnRearm}},
      {pb::Request::kStartRun, {true, &Cartd::OnStartRun}},
      {pb::Request::kPauseRun, {true, &Cartd::OnPauseRun}},
      {pb::Request::kResumeRun, {true, &Cartd::OnResumeRun}},
      {pb::Request::kStopRun, {true, &Cartd::OnStopRun}},
      {pb::Request::kSetExposure, {false, &Cartd::OnSetExposure}},
      {pb::Request::kGetEvents, {false, &Cartd::OnGetEvents}},
      {pb::Request::kGetPlan, {false, &Cartd::OnGetPlan}},
      {pb::Request::kGetMap, {false, &Cartd::OnGetMap}},
      {pb::Request::kGetCoverage, {false, &Cartd::OnGetCoverage}},
  };
  const auto it = routes.find(command);
  return it == routes.end() ? nullptr : &it->second;
}

void Cartd::HandleRequest(const api::ClientInfo& client, const pb::Request& req, pb::Reply* reply) {
  RequestContext r{client, req, reply};
  // The holder's link is alive; no need to wait for the control loop to note it (it runs the
  // posted tasks in order, so the heartbeat lands before this request's own task).
  if (authority_.Holds(client.id)) Post([this] { supervisor_->OnConsoleHeartbeat(); });
  const Route* route = FindRoute(req.command_case());
  Status st;
  if (route == nullptr) {
    st = Unsupported("unknown request");
  } else {
    if (route->needs_authority) st = authority_.Require(client.id, &r.denied);
    if (st.ok()) st = (this->*route->handle)(r);
  }
  if (!st.ok()) SetError(reply, st);
  // A refusal because another client holds control is PERMISSION_DENIED, not FAILED_PRECONDITION.
  if (!st.ok() && r.denied) reply->mutable_error()->set_code(pb::ERROR_CODE_PERMISSION_DENIED);
}

Status Cartd::OnGetStatus(RequestContext& r) {
  *r.reply->mutable_status() = CurrentStatus();
  return Status::Ok();
}

Status Cartd::OnAcquireControl(RequestContext& r) {
  if (Status s =
          authority_.Acquire(r.client.id, r.client.name, r.request.acquire_control().force());
      !s.ok()) {
    r.denied = true;
    return s;
  }
  Status st = OnControl([this] {
    supervisor_->SetControlAuthority(true);
    return Status::Ok();
  });
  Publish(pb::EVENT_KIND_CONTROL, "control-acquired", r.client.name);
  return st;
}

Status Cartd::OnReleaseControl(RequestContext& r) {
  ClientGone(r.client);
  return Status::Ok();
}

Status Cartd::OnDrive(RequestContext& r) {
  const pb::Drive& d = r.request.drive();
  if (!std::isfinite(d.linear_m_s()) || !std::isfinite(d.angular_rad_s()))
    return InvalidArgument("drive: linear_m_s and angular_rad_s must be finite");
  return OnControl([this, d] {
    safety::OperatorCommand cmd;
    cmd.sequence = d.sequence();
    cmd.deadman = d.deadman();
    cmd.source = safety::CommandSource::kConsole;
    cmd.wheels = TeleopWheels(d.linear_m_s(), d.angular_rad_s());
    const bool ok = supervisor_->OnOperatorCommand(cmd);
    if (ok && cmd.deadman) last_teleop_ns_ = clock_->NowNs();
    return ok ? Status::Ok()
              : FailedPrecondition("drive command refused (state " +
                                   std::string(safety::SafetyStateName(supervisor_->state())) +
                                   ")");
  });
}

Status Cartd::OnEnable(RequestContext&) {
  return OnControl([this] {
    if (!drive_->latched_fault().ok()) SOI_RETURN_IF_ERROR(drive_->ClearFaults());
    return supervisor_->Enable(config_.drive.zlac8015d.drive.watchdog_ms);
  });
}

Status Cartd::OnDisable(RequestContext&) {
  return OnControl([this] {
    supervisor_->Disable();
    return Status::Ok();
  });
}

Status Cartd::OnEstop(RequestContext& r) {
  const std::string why = r.request.estop().reason().empty() ? "console e-stop by " + r.client.name
                                                             : r.request.estop().reason();
  return OnControl([this, why] {
    estop_edge_ns_ = clock_->NowNs();
    supervisor_->ConsoleEstop(why);
    return Status::Ok();
  });
}

Status Cartd::OnRearm(RequestContext&) {
  return OnControl([this] {
    if (supervisor_->snapshot().estop_line_active)
      return FailedPrecondition("the e-stop button is still pressed; release it first");
    // The drive latched its own e-stop or alarm; clearing it re-enables the drive, which is
    // safe because the supervisor keeps the command at zero until a fresh Enable.
    if (!drive_->latched_fault().ok()) SOI_RETURN_IF_ERROR(drive_->ClearFaults());
    supervisor_->OnDriveLatchedFault(drive_->latched_fault());
    return supervisor_->Rearm();
  });
}

Status Cartd::OnStartRun(RequestContext& r) {
  return OnControl([this, start = r.request.start_run()] { return StartRun(start); });
}

Status Cartd::OnPauseRun(RequestContext&) {
  return OnControl([this] {
    if (run_->snapshot().state != RunState::kRunning)
      return FailedPrecondition("no run is running");
    // As a safety stop pauses: the supervised run ends (wheels at zero), the capture stops and
    // the progress stays, so ResumeRun starts a supervised run again. (Pausing only the run's
    // state left the supervisor's run active: ResumeRun was refused and the run then ended on
    // its command timeout; found by the fault campaign.)
    supervisor_->EndRun();
    PauseRun("paused by the operator");
    return Status::Ok();
  });
}

Status Cartd::OnResumeRun(RequestContext&) {
  return OnControl([this] { return ResumeRun(); });
}

Status Cartd::OnStopRun(RequestContext&) {
  return OnControl([this] {
    if (!run_->active()) return FailedPrecondition("no run is active");
    supervisor_->EndRun();
    EndRun(false, "stopped by the operator");
    return Status::Ok();
  });
}

Status Cartd::OnSetExposure(RequestContext&) {
  return Unsupported("exposure changes take effect at the next capture start (not yet wired)");
}

Status Cartd::OnGetEvents(RequestContext& r) {
  std::lock_guard lock(status_mu_);
  for (const pb::Event& e : recent_events_) {
    if (e.sequence() > r.request.get_events().after_sequence()) {
      *r.reply->mutable_events()->add_events() = e;
    }
  }
  return Status::Ok();
}

Status Cartd::OnGetPlan(RequestContext& r) {
  const std::optional<coverage::ZigzagPlan> plan = run_->plan();
  if (!plan) return FailedPrecondition("no run has been planned");
  pb::Plan* out = r.reply->mutable_plan();
  for (const coverage::ZigzagRow& row : plan->rows) {
    pb::Plan::Row* row_out = out->add_rows();
    row_out->set_x0(row.start.x());
    row_out->set_y0(row.start.y());
    row_out->set_x1(row.end.x());
    row_out->set_y1(row.end.y());
  }
  out->set_plan_hash(motion::PlanHash(*plan));
  out->set_path_length_m(plan->stats.path_length);
  out->set_coverage_fraction(plan->stats.covered_fraction);
  return Status::Ok();
}

Status Cartd::OnGetMap(RequestContext& r) {
  *r.reply->mutable_map() = map_view_;
  return Status::Ok();
}

Status Cartd::OnGetCoverage(RequestContext& r) {
  const std::optional<motion::CompactCoverage> cov = run_->Coverage();
  if (!cov) return FailedPrecondition("no run has been planned");
  pb::Coverage* out = r.reply->mutable_coverage();
  out->set_origin_x(cov->origin_x);
  out->set_origin_y(cov->origin_y);
  out->set_cell_m(cov->cell_size_m);
  out->set_width(static_cast<std::uint32_t>(cov->width));
  out->set_height(static_cast<std::uint32_t>(cov->height));
  out->set_counts(std::string(cov->cells.begin(), cov->cells.end()));
  // Of the walkable cells (255 marks the others), those with at least one frame.
  std::size_t walkable = 0, covered = 0;
  for (std::uint8_t v : cov->cells) {
    walkable += v != 255;
    covered += v != 255 && v > 0;
  }
  out->set_covered_fraction(walkable ? static_cast<double>(covered) / walkable : 0.0);
  return Status::Ok();
}

void Cartd::ClientGone(const api::ClientInfo& client) {
  if (!authority_.Release(client.id)) return;
  (void)OnControl([this] {
    supervisor_->SetControlAuthority(false);
    return Status::Ok();
  });
  Publish(pb::EVENT_KIND_CONTROL, "control-released", client.name);
}

pb::HelloReply Cartd::Describe() {
  pb::HelloReply h;
  h.set_version(pb::API_VERSION_CURRENT);
  h.set_cart_name(config_.name);
  h.set_scene_name(scene_.name);
  h.set_daemon_version(kVersion);
  return h;
}

void Cartd::Publish(pb::EventKind kind, const std::string& what, const std::string& detail) {
  pb::Event e;
  {
    std::lock_guard lock(status_mu_);
    e.set_sequence(++event_sequence_);
    e.set_time_ns(clock_->NowNs());
    e.set_kind(kind);
    e.set_what(what);
    e.set_detail(detail);
    recent_events_.push_back(e);
    while (recent_events_.size() > 512) recent_events_.pop_front();
  }
  if (api_) api_->PublishEvent(e);
  if (console_) console_->PublishEvent(e);
}

void Cartd::OnSafetyEvent(const safety::SafetyEvent& e) {
  safety::LoggingEventSink()(e);
  Publish(pb::EVENT_KIND_SAFETY, std::string(safety::EventKindName(e.kind)), e.text);
}

void Cartd::UpdateStatus(std::int64_t now) {
  pb::Status s;
  s.set_time_ns(now);
  const LivePose live = localizer_->Live();
  pb::Pose2* p = s.mutable_pose();
  p->set_x(live.pose.x);
  p->set_y(live.pose.y);
  p->set_theta(live.pose.theta);
  for (int i = 0; i < 9; ++i) p->add_covariance(live.covariance(i / 3, i % 3));
  s.set_pose_source(live.source == LivePoseSource::kFiducials  ? pb::POSE_SOURCE_FIDUCIALS
                    : live.source == LivePoseSource::kOdometry ? pb::POSE_SOURCE_ODOMETRY
                                                               : pb::POSE_SOURCE_NONE);
  for (std::uint32_t id : live.visible_ids) s.add_visible_fiducials(id);
  if (!live.valid) s.set_no_fix_reason(live.no_fix_reason);
  s.set_predicted_fiducials(static_cast<std::uint32_t>(live.predicted));
  s.set_tracking_ms(live.tracking_ms);
  // The recording pipeline's counters during a run, the live one's otherwise.
  if (const capture::CapturePipeline* pl = pipeline_ ? pipeline_.get() : live_.get()) {
    const capture::CaptureCounters cc = pl->counters();
    pb::CaptureCounters* c = s.mutable_capture();
    // Frame rate over the last second or so (a new pipeline starts its counters at zero).
    if (cc.captured < rate_captured_ || rate_ns_ == 0) {
      rate_captured_ = cc.captured;
      rate_ns_ = now;
    } else if (now - rate_ns_ >= kNanosPerSecond) {
      frame_rate_hz_ = static_cast<double>(cc.captured - rate_captured_) * 1e9 /
                       static_cast<double>(now - rate_ns_);
      rate_captured_ = cc.captured;
      rate_ns_ = now;
    }
    c->set_frame_rate_hz(frame_rate_hz_);
    c->set_captured(cc.captured);
    c->set_analyzed(cc.analyzed);
    c->set_encoded(cc.encoded);
    c->set_written(cc.written);
    for (int i = 0; i < capture::kDropReasonCount; ++i) {
      if (cc.dropped[i] > 0) {
        (*c->mutable_dropped())[std::string(
            capture::DropReasonName(static_cast<capture::DropReason>(i)))] = cc.dropped[i];
      }
    }
    c->set_queue_depth(static_cast<std::uint32_t>(cc.analyze_queue_depth + cc.encode_queue_depth));
    s.set_disk_free_bytes(cc.last_free_bytes);
  }
  s.set_battery_volts(feedback_.bus_voltage);
  s.set_drive_faults_left(feedback_.left_faults);
  s.set_drive_faults_right(feedback_.right_faults);
  s.set_drive_fault(drive_->latched_fault().ok() ? "" : drive_->latched_fault().message());
  s.set_safety(ToProto(supervisor_->state()));
  s.set_stop_reason(std::string(safety::StopReasonName(supervisor_->reason())));
  const RunSnapshot run = run_->snapshot();
  s.set_run(ToProto(run.state));
  s.set_rows_done(static_cast<std::uint32_t>(run.rows_done));
  s.set_rows_total(static_cast<std::uint32_t>(run.rows_total));
  s.set_run_name(run.name);
  s.set_run_end_reason(run.end_reason);
  s.set_control_holder(authority_.holder_name());
  s.set_wheel_left_rad_s(feedback_.speed.left);
  s.set_wheel_right_rad_s(feedback_.speed.right);
  s.set_last_estop_latency_ms(last_estop_latency_ms_);
  s.set_last_deadman_stop_ms(last_deadman_stop_ms_);
  std::lock_guard lock(status_mu_);
  s.set_last_event_sequence(event_sequence_);
  status_ = std::move(s);
}

pb::Status Cartd::CurrentStatus() {
  std::lock_guard lock(status_mu_);
  return status_;
}

}  // namespace soi::cart::daemon
