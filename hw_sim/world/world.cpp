#include "soi/hw_sim/world/world.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>

namespace soi::sim {

using hal::InputLine;

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kRpmToRadS = kTwoPi / 60.0;

// Steady time shifted so the simulator starts at 0 (fault times and stamps read from there).
class OffsetSteadyClock final : public Clock {
 public:
  OffsetSteadyClock() : origin_(SteadyClock::Instance().NowNs()) {}
  // Atomic: the Modbus threads may read the clock meanwhile.
  void Restart() { origin_.store(SteadyClock::Instance().NowNs(), std::memory_order_relaxed); }
  std::int64_t NowNs() const override {
    return SteadyClock::Instance().NowNs() - origin_.load(std::memory_order_relaxed);
  }
  bool SleepUntil(std::int64_t deadline_ns) override {
    return SteadyClock::Instance().SleepUntil(deadline_ns +
                                              origin_.load(std::memory_order_relaxed));
  }

 private:
  std::atomic<std::int64_t> origin_;
};

std::int64_t FaultTimeNs(const FaultCommand& f) {
  return f.at_s ? static_cast<std::int64_t>(std::llround(*f.at_s * 1e9)) : 0;
}

geom::SE2d DefaultStart(const scene::Scene& s) {
  if (s.walk_path && s.walk_path->points.size() >= 2) {
    const geom::Vec2d a = s.walk_path->points[0], b = s.walk_path->points[1];
    return {a.x(), a.y(), std::atan2(b.y() - a.y(), b.x() - a.x())};
  }
  if (s.walk_path && !s.walk_path->points.empty())
    return {s.walk_path->points[0].x(), s.walk_path->points[0].y(), 0.0};
  Eigen::AlignedBox2d box;
  for (const geom::Vec2d& p : s.rooms.at(0).floor) box.extend(p);
  const geom::Vec2d c = box.center();
  return {c.x(), c.y(), 0.0};
}

TruthSample Lerp(const TruthSample& a, const TruthSample& b, std::int64_t t) {
  const double u = b.t_ns == a.t_ns
                       ? 0.0
                       : static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  TruthSample s;
  s.t_ns = t;
  s.cart = geom::Interpolate(a.cart, b.cart, u);
  s.camera = geom::Interpolate(a.camera, b.camera, u);
  s.left_rpm = a.left_rpm + u * (b.left_rpm - a.left_rpm);
  s.right_rpm = a.right_rpm + u * (b.right_rpm - a.right_rpm);
  s.left_wheel_rad = a.left_wheel_rad + u * (b.left_wheel_rad - a.left_wheel_rad);
  s.right_wheel_rad = a.right_wheel_rad + u * (b.right_wheel_rad - a.right_wheel_rad);
  return s;
}

}  // namespace

const char* FrameFateName(FrameFate f) {
  switch (f) {
    case FrameFate::kDeliver: return "deliver";
    case FrameFate::kDrop: return "drop";
    case FrameFate::kBlack: return "black";
    case FrameFate::kGarbage: return "garbage";
    case FrameFate::kStalled: return "stalled";
  }
  return "?";
}

std::vector<Segment2> ObstacleSegments(const scene::Scene& scene) {
  const scene::FloorPlan plan(scene);
  std::vector<Segment2> out;
  for (const scene::Segment& w : plan.walls()) out.push_back({w.a, w.b});
  for (const scene::Polygon2& poly : plan.obstacles()) {
    for (std::size_t i = 0; i < poly.size(); ++i)
      out.push_back({poly[i], poly[(i + 1) % poly.size()]});
  }
  return out;
}

World::World(scene::Scene scene, WorldOptions options)
    : scene_(std::move(scene)),
      options_(std::move(options)),
      drive_(options_.drive),
      rng_(options_.seed ^ 0xC0FFEEull),
      garbage_rng_(options_.seed ^ 0x6A7BA6Eull) {
  if (options_.lockstep) {
    manual_ = std::make_unique<ManualClock>(0);
    clock_ = manual_.get();
  } else {
    steady_offset_ = std::make_unique<OffsetSteadyClock>();
    clock_ = steady_offset_.get();
  }
  modbus_ = std::make_unique<ModbusDriveServer>(*clock_);
  gpio_ = std::make_shared<SimGpioBank>(*clock_);
  gamepad_ = std::make_shared<SimGamepadState>(*clock_);
  // The physics turns the wheels; the encoders count what the wheels really did.
  drive_.SetEncodersFollowMotor(false);
  drive_.Advance(0);
}

World::~World() {
  modbus_->Stop();
  if (manual_) manual_->Shutdown();
}

Result<std::unique_ptr<World>> World::Create(scene::Scene scene, WorldOptions options) {
  if (scene.rooms.empty()) return InvalidArgument("scene '" + scene.name + "' has no rooms");
  if (options.physics_tick_ns <= 0) {
    return InvalidArgument("world: physics_tick_ns must be > 0, got " +
                           std::to_string(options.physics_tick_ns));
  }
  if (options.truth_period_ns < options.physics_tick_ns)
    return InvalidArgument("world: truth_period_ns must be at least one physics tick");
  const geom::SE2d start = options.script  ? options.script->At(0)
                           : options.start ? *options.start
                                           : DefaultStart(scene);
  std::unique_ptr<World> w(new World(std::move(scene), std::move(options)));
  std::vector<Segment2> obstacles = ObstacleSegments(w->scene_);
  w->obstacle_count_ = obstacles.size();
  w->physics_ = std::make_unique<CartPhysics>(w->options_.geometry, std::move(obstacles), start,
                                              w->options_.seed);
  w->physics_->SetSlip(w->options_.slip);
  const double clearance = w->physics_->Clearance(start);
  if (clearance < 0) {
    return InvalidArgument("start pose (" + std::to_string(start.x) + ", " +
                           std::to_string(start.y) + ") of scene '" + w->scene_.name +
                           "': the cart's footprint overlaps a wall or obstacle by " +
                           std::to_string(-clearance) + " m");
  }
  SOI_RETURN_IF_ERROR(w->modbus_->AddDrive(w->options_.drive_slave_id, &w->drive_));
  for (int id : w->options_.spare_drive_ids) {
    auto spare = std::make_unique<Zlac8015d>(w->options_.drive);
    spare->Advance(0);
    if (Status s = w->modbus_->AddDrive(id, spare.get()); !s.ok())
      return s.WithContext("spare drive");
    w->spare_drives_.emplace_back(id, std::move(spare));
  }
  w->RecordLocked(true);
  return w;
}

void World::RestartClock() {
  std::lock_guard lock(mu_);
  if (steady_offset_ && now_ns_ == 0)
    static_cast<OffsetSteadyClock*>(steady_offset_.get())->Restart();
}

std::int64_t World::now_ns() const {
  std::lock_guard lock(mu_);
  return now_ns_;
}

std::int64_t World::AdvanceTo(std::int64_t t_ns) {
  std::lock_guard lock(mu_);
  const std::int64_t tick = options_.physics_tick_ns;
  while (now_ns_ + tick <= t_ns && !power_lost_) TickLocked(now_ns_ + tick);
  return now_ns_;
}

void World::TickLocked(std::int64_t t_ns) {
  if (manual_) manual_->AdvanceTo(t_ns);
  while (!schedule_.empty() && FaultTimeNs(schedule_.front()) <= t_ns) {
    const FaultCommand f = schedule_.front();
    schedule_.erase(schedule_.begin());
    ApplyLocked(f);
    if (power_lost_) return;
  }
  const double dt = static_cast<double>(t_ns - now_ns_) * 1e-9;
  for (auto& [id, spare] : spare_drives_) spare->Advance(t_ns);
  if (options_.script) {
    ScriptedTickLocked(t_ns, dt);
    now_ns_ = t_ns;
    RecordLocked(false);
    return;
  }
  drive_.Advance(t_ns);
  left_rpm_ = drive_.output(Wheel::kLeft).speed_rpm;
  right_rpm_ = drive_.output(Wheel::kRight).speed_rpm;
  // Mirrored right motor: -rpm rolls its wheel forward.
  const StepResult r = physics_->Step(dt, left_rpm_ * kRpmToRadS, -right_rpm_ * kRpmToRadS);
  drive_.AddWheelRevolutions(Wheel::kLeft, r.left_wheel_rad / kTwoPi);
  drive_.AddWheelRevolutions(Wheel::kRight, -r.right_wheel_rad / kTwoPi);
  left_wheel_rad_ += r.left_wheel_rad;
  right_wheel_rad_ += r.right_wheel_rad;

  if (r.collided) {
    contact_front_ = contact_front_ || r.bumper_front;
    contact_rear_ = contact_rear_ || r.bumper_rear;
  } else if (physics_->Clearance(physics_->pose()) > options_.bumper_release_clearance_m) {
    contact_front_ = contact_rear_ = false;
  }
  gpio_->SetInput(InputLine::kBumperFront, contact_front_ || fault_front_);
  gpio_->SetInput(InputLine::kBumperRear, contact_rear_ || fault_rear_);
  now_ns_ = t_ns;
  RecordLocked(false);
}

// The cart moves as the script says; the wheels (and so the encoders and the drive's speed
// feedback) turn as a differential drive without slip must turn to make that motion.
void World::ScriptedTickLocked(std::int64_t t_ns, double dt) {
  drive_.Advance(t_ns);  // registers, watchdog and battery go on; its motors move nothing
  const geom::SE2d before = physics_->pose();
  const geom::SE2d after = options_.script->At(t_ns);
  const double dth = geom::WrapAngle(after.theta - before.theta);
  const double mid = before.theta + 0.5 * dth;
  const double ds = std::cos(mid) * (after.x - before.x) + std::sin(mid) * (after.y - before.y);
  const double half_track = 0.5 * options_.geometry.track_width_m;
  const double radius = 0.5 * options_.geometry.wheel_diameter_m;
  const double lw = (ds - dth * half_track) / radius;
  const double rw = (ds + dth * half_track) / radius;
  physics_->set_pose(after);
  left_rpm_ = dt > 0 ? lw / dt / kRpmToRadS : 0.0;
  right_rpm_ = dt > 0 ? -rw / dt / kRpmToRadS : 0.0;  // mirrored right motor
  drive_.SetSpeedFeedback(std::array<double, 2>{left_rpm_, right_rpm_});
  drive_.AddWheelRevolutions(Wheel::kLeft, lw / kTwoPi);
  drive_.AddWheelRevolutions(Wheel::kRight, -rw / kTwoPi);
  left_wheel_rad_ += lw;
  right_wheel_rad_ += rw;
  gpio_->SetInput(InputLine::kBumperFront, fault_front_);
  gpio_->SetInput(InputLine::kBumperRear, fault_rear_);
}

Zlac8015d* World::drive_at(int slave_id) {
  if (slave_id == options_.drive_slave_id) return &drive_;
  for (auto& [id, d] : spare_drives_)
    if (id == slave_id) return d.get();
  return nullptr;
}

std::vector<int> World::drive_slave_ids() const {
  std::vector<int> ids{options_.drive_slave_id};
  for (const auto& [id, d] : spare_drives_) ids.push_back(id);
  return ids;
}

// ---------------------------------------------------------------- faults

Status World::Inject(std::string_view text) {
  SOI_ASSIGN_OR_RETURN(FaultCommand f, ParseFaultCommand(text));
  return Inject(f);
}

Status World::Inject(const FaultCommand& fault) {
  if (fault.drive_id && drive_at(*fault.drive_id) == nullptr) {
    std::string ids;
    for (int id : drive_slave_ids()) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
    return NotFound("'" + fault.ToString() + "': no drive at slave id " +
                    std::to_string(*fault.drive_id) + " (the drives are id " + ids + ")");
  }
  std::lock_guard lock(mu_);
  if (power_lost_) return FailedPrecondition("'" + fault.ToString() + "': power is lost");
  if (!fault.at_s || FaultTimeNs(fault) <= now_ns_) {
    ApplyLocked(fault);
    return Status::Ok();
  }
  // Stable: faults at the same time apply in the order given.
  const auto pos = std::upper_bound(
      schedule_.begin(), schedule_.end(), fault,
      [](const FaultCommand& a, const FaultCommand& b) { return FaultTimeNs(a) < FaultTimeNs(b); });
  schedule_.insert(pos, fault);
  return Status::Ok();
}

void World::ApplyLocked(const FaultCommand& f) {
  switch (f.kind) {
    case FaultKind::kDriveOff:
    case FaultKind::kDriveOn:
      for (int id : drive_slave_ids()) {
        if (f.drive_id && *f.drive_id != id) continue;
        modbus_->SetAnswering(id, f.kind == FaultKind::kDriveOn);
        if (id == options_.drive_slave_id) answering_ = f.kind == FaultKind::kDriveOn;
      }
      break;
    case FaultKind::kDriveCrc: modbus_->SetCrcErrorRate(f.value, options_.seed + 17); break;
    case FaultKind::kDriveWrong: modbus_->SetWrongReplyRate(f.value, options_.seed + 19); break;
    case FaultKind::kDriveLatency:
      modbus_->SetExtraLatencyMs(static_cast<int>(std::lround(f.value)));
      break;
    case FaultKind::kDriveFaultBits: {
      Zlac8015d* d = f.drive_id ? drive_at(*f.drive_id) : &drive_;
      if (f.left) d->RaiseFault(Wheel::kLeft, f.fault_bits);
      if (f.right) d->RaiseFault(Wheel::kRight, f.fault_bits);
      break;
    }
    case FaultKind::kWheelSlip: physics_->SlipBurst(f.value, f.duration_s); break;
    case FaultKind::kCameraStall:
      camera_.stall_until_ns = now_ns_ + static_cast<std::int64_t>(std::llround(f.value * 1e9));
      break;
    case FaultKind::kCameraDrop: camera_.drop_rate = f.value; break;
    case FaultKind::kCameraBlack: camera_.black_rate = f.value; break;
    case FaultKind::kCameraGarbage: camera_.garbage_rate = f.value; break;
    case FaultKind::kCameraOk: camera_ = CameraFaults{}; break;
    case FaultKind::kEstopPress:
    case FaultKind::kEstopRelease:
      gpio_->SetInput(InputLine::kEstop, f.kind == FaultKind::kEstopPress);
      break;
    case FaultKind::kBumperHit:
    case FaultKind::kBumperRelease: {
      const bool hit = f.kind == FaultKind::kBumperHit;
      (f.front ? fault_front_ : fault_rear_) = hit;
      if (f.front) {
        gpio_->SetInput(InputLine::kBumperFront, contact_front_ || fault_front_);
      } else {
        gpio_->SetInput(InputLine::kBumperRear, contact_rear_ || fault_rear_);
      }
      break;
    }
    case FaultKind::kGpioLost:
    case FaultKind::kGpioOk: gpio_->SetLost(f.kind == FaultKind::kGpioLost); break;
    case FaultKind::kBatteryLow: drive_.SetBatteryStateOfCharge(f.value); break;
    case FaultKind::kDiskFull: disk_.full = true; break;
    case FaultKind::kPowerLoss:
      power_lost_ = true;
      if (log_.is_open()) log_.flush();
      if (power_loss_handler_) power_loss_handler_(cart_pids_);
      break;
  }
}

std::size_t World::pending_faults() const {
  std::lock_guard lock(mu_);
  return schedule_.size();
}

void World::SetPowerLossHandler(std::function<void(const std::vector<int>& pids)> handler) {
  std::lock_guard lock(mu_);
  power_loss_handler_ = std::move(handler);
}

void World::RegisterCartProcess(int pid) {
  std::lock_guard lock(mu_);
  if (std::find(cart_pids_.begin(), cart_pids_.end(), pid) == cart_pids_.end())
    cart_pids_.push_back(pid);
}

std::vector<int> World::cart_processes() const {
  std::lock_guard lock(mu_);
  return cart_pids_;
}

bool World::power_lost() const {
  std::lock_guard lock(mu_);
  return power_lost_;
}

bool World::drive_answering() const {
  std::lock_guard lock(mu_);
  return answering_;
}

CameraFaults World::camera_faults() const {
  std::lock_guard lock(mu_);
  return camera_;
}

FrameFate World::NextFrameFate(std::int64_t t_ns) {
  std::lock_guard lock(mu_);
  if (t_ns < camera_.stall_until_ns) return FrameFate::kStalled;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Both dice are always drawn so one rate does not shift the other's sequence.
  const double d = u(rng_), b = u(rng_);
  if (d < camera_.drop_rate) return FrameFate::kDrop;
  if (b < camera_.black_rate) return FrameFate::kBlack;
  if (camera_.garbage_rate > 0 && u(garbage_rng_) < camera_.garbage_rate)
    return FrameFate::kGarbage;
  return FrameFate::kDeliver;
}

DiskState World::disk() const {
  std::lock_guard lock(mu_);
  return disk_;
}

// ---------------------------------------------------------------- truth

TruthSample World::CurrentLocked() const {
  TruthSample s;
  s.t_ns = now_ns_;
  s.cart = physics_->pose();
  s.camera = physics_->camera_pose();
  s.left_rpm = left_rpm_;
  s.right_rpm = right_rpm_;
  s.left_wheel_rad = left_wheel_rad_;
  s.right_wheel_rad = right_wheel_rad_;
  return s;
}

void World::RecordLocked(bool force) {
  if (!force && last_record_ns_ >= 0 && now_ns_ - last_record_ns_ < options_.truth_period_ns)
    return;
  last_record_ns_ = now_ns_;
  history_.push_back(CurrentLocked());
  const auto keep_ns = static_cast<std::int64_t>(options_.truth_history_s * 1e9);
  while (history_.size() > 2 && now_ns_ - history_.front().t_ns > keep_ns) history_.pop_front();
  if (log_.is_open()) WriteLogLocked(history_.back());
}

TruthSample World::Truth() const {
  std::lock_guard lock(mu_);
  return CurrentLocked();
}

Result<TruthSample> World::TruthAt(std::int64_t t_ns) const {
  std::lock_guard lock(mu_);
  const std::int64_t oldest = history_.empty() ? now_ns_ : history_.front().t_ns;
  if (t_ns < oldest || t_ns > now_ns_) {
    return NotFound("truth at t = " + std::to_string(t_ns) + " ns: outside the kept history [" +
                    std::to_string(oldest) + ", " + std::to_string(now_ns_) + "] ns");
  }
  const TruthSample now = CurrentLocked();
  if (t_ns == now_ns_) return now;
  // First sample later than t; the current state closes the last interval.
  const auto it = std::upper_bound(history_.begin(), history_.end(), t_ns,
                                   [](std::int64_t t, const TruthSample& s) { return t < s.t_ns; });
  const TruthSample& after = it == history_.end() ? now : *it;
  const TruthSample& before = *std::prev(it);
  return Lerp(before, after, t_ns);
}

Status World::OpenTruthLog(const std::string& path) {
  std::lock_guard lock(mu_);
  if (log_.is_open()) log_.close();
  log_.open(path, std::ios::out | std::ios::trunc);
  if (!log_) return ErrnoStatus("truth log '" + path + "'", errno);
  log_csv_ = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
  log_.precision(10);
  if (log_csv_) {
    log_ << "t_s,x,y,theta,cam_qw,cam_qx,cam_qy,cam_qz,cam_tx,cam_ty,cam_tz,left_rpm,right_rpm,"
            "left_wheel_rad,right_wheel_rad\n";
  }
  for (const TruthSample& s : history_) WriteLogLocked(s);
  return Status::Ok();
}

void World::CloseTruthLog() {
  std::lock_guard lock(mu_);
  if (log_.is_open()) log_.close();
}

void World::WriteLogLocked(const TruthSample& s) {
  const auto& q = s.camera.rotation();
  const auto& t = s.camera.translation();
  const double ts = static_cast<double>(s.t_ns) * 1e-9;
  if (log_csv_) {
    log_ << ts << ',' << s.cart.x << ',' << s.cart.y << ',' << s.cart.theta << ',' << q.w() << ','
         << q.x() << ',' << q.y() << ',' << q.z() << ',' << t.x() << ',' << t.y() << ',' << t.z()
         << ',' << s.left_rpm << ',' << s.right_rpm << ',' << s.left_wheel_rad << ','
         << s.right_wheel_rad << '\n';
  } else {
    log_ << "{\"t\":" << ts << ",\"cart\":[" << s.cart.x << ',' << s.cart.y << ',' << s.cart.theta
         << "],\"camera\":{\"q\":[" << q.w() << ',' << q.x() << ',' << q.y() << ',' << q.z()
         << "],\"t\":[" << t.x() << ',' << t.y() << ',' << t.z() << "]},\"rpm\":[" << s.left_rpm
         << ',' << s.right_rpm << "],\"wheel_rad\":[" << s.left_wheel_rad << ','
         << s.right_wheel_rad << "]}\n";
  }
}

}  // namespace soi::sim
