// The simulated world: one scene, one cart (a ZLAC8015D-class drive, differential-drive physics,
// GPIO lines, a gamepad, a battery), the fault schedule and the truth log. soi-sim owns one;
// tests build one directly and step it in lockstep.
//
// Time: the world's clock reads simulator time, 0 at the start, in nanoseconds. Real time: a
// steady clock offset to start at 0 (the world loop calls AdvanceTo(clock().NowNs())). Lockstep:
// a ManualClock that moves only inside AdvanceTo, one physics tick at a time, so every request
// stamp, GPIO event and watchdog expiry lands on an exact tick.
//
// Sign convention of the wheels: the right motor is mounted mirrored, so the cart rolls forward
// with the left motor at +rpm and the right motor at -rpm (a positive drive rpm turns the left
// wheel forward and the right wheel backward). Encoders count motor revolutions in the same
// sense.
//
// Thread-safe: every public method takes the world's mutex (the world loop, the control server
// and the Modbus server's threads all reach it); the drive, GPIO bank and gamepad state have
// their own locks as well.
#pragma once

#include <cstdint>
#include <deque>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/fault_command.hpp"
#include "soi/hw_sim/modbus_server.hpp"
#include "soi/hw_sim/sim_devices.hpp"
#include "soi/hw_sim/world/motion_script.hpp"
#include "soi/hw_sim/zlac8015d.hpp"

namespace soi::sim {

inline constexpr std::int64_t kDefaultPhysicsTickNs = kNanosPerMilli;  // 1 kHz

struct WorldOptions {
  bool lockstep = false;
  // Start pose; default: the walk path's first point heading toward its second, else the
  // centre of the first room's bounding box heading +x.
  std::optional<geom::SE2d> start;
  CartGeometry geometry;
  DriveParams drive;
  SlipModel slip;
  int drive_slave_id = 1;
  // More drives on the bus (docs/modbus-drive.md "Several drives"): spare axes with their own
  // registers and watchdog whose motors turn no wheel.
  std::vector<int> spare_drive_ids;
  // Scripted motion (benchmark mode): the true pose follows the script, the encoders and the
  // drive's actual-speed registers report the wheel motion it implies, and drive commands are
  // answered but move nothing. The start pose is the script's at t = 0.
  std::shared_ptr<const MotionScript> script;
  std::uint64_t seed = 1;
  std::int64_t physics_tick_ns = kDefaultPhysicsTickNs;
  // Truth history: one sample every `truth_period_ns`, kept for `truth_history_s` (older
  // samples are forgotten; the truth log file, when open, keeps everything).
  std::int64_t truth_period_ns = 5 * kNanosPerMilli;
  double truth_history_s = 600.0;
  // Bumper contact clears once the cart has backed this far from the obstacle.
  double bumper_release_clearance_m = 0.005;
};

// The true state at one instant.
struct TruthSample {
  std::int64_t t_ns = 0;
  geom::SE2d cart;      // T_world_cart on the floor
  geom::SE3d camera;    // T_world_camera
  double left_rpm = 0;  // motor speeds as the drive applies them (right mirrored)
  double right_rpm = 0;
  double left_wheel_rad = 0;  // accumulated wheel rotation, forward positive
  double right_wheel_rad = 0;
};

// What the camera fault state says about a frame captured now.
enum class FrameFate { kDeliver, kDrop, kBlack, kGarbage, kStalled };
const char* FrameFateName(FrameFate f);

struct CameraFaults {
  std::int64_t stall_until_ns = 0;  // no frames before this time
  double drop_rate = 0;             // fraction of frames lost
  double black_rate = 0;            // fraction of frames delivered black
  double garbage_rate = 0;          // fraction delivered garbled (size, geometry or stamp)
};

struct DiskState {
  bool full = false;
};

class World {
 public:
  // Validates nothing about the scene (LoadScene did); fails when the start pose is not free of
  // walls and obstacles.
  static Result<std::unique_ptr<World>> Create(scene::Scene scene, WorldOptions options);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // --- time ---
  Clock& clock() { return *clock_; }
  // Non-null in lockstep mode.
  ManualClock* manual_clock() { return manual_.get(); }
  bool lockstep() const { return options_.lockstep; }
  // Real time, before the world has moved: simulator time 0 becomes now (soi-sim calls it after
  // rendering ahead). A no-op in lockstep or once time has passed.
  void RestartClock();
  // Runs physics ticks until simulator time `t_ns` (whole ticks; a remainder waits for the
  // next call). In lockstep also moves the clock, tick by tick. Applies scheduled faults at
  // their time. Returns the time reached.
  std::int64_t AdvanceTo(std::int64_t t_ns);
  std::int64_t Step(std::int64_t dt_ns) { return AdvanceTo(now_ns() + dt_ns); }
  // Simulator time the physics has reached.
  std::int64_t now_ns() const;

  // --- faults ---
  // Applies now, or schedules for `at` (a time already past applies now). Power loss calls the
  // power-loss handler.
  Status Inject(const FaultCommand& fault);
  Status Inject(std::string_view text);  // ParseFaultCommand, then Inject
  std::size_t pending_faults() const;
  // Called on `failure power loss` (from the thread that applied it). soi-sim installs one that
  // SIGKILLs the registered carts and exits at once; the default only records it.
  void SetPowerLossHandler(std::function<void(const std::vector<int>& pids)> handler);
  void RegisterCartProcess(int pid);
  std::vector<int> cart_processes() const;
  bool power_lost() const;

  // --- truth ---
  TruthSample Truth() const;  // now
  // Interpolated between the neighbouring samples; kNotFound outside [oldest kept, now].
  Result<TruthSample> TruthAt(std::int64_t t_ns) const;
  // Streams every truth sample to a file: ".csv" as CSV with a header, else JSON lines.
  Status OpenTruthLog(const std::string& path);
  void CloseTruthLog();

  // --- devices (simulator side) ---
  Zlac8015d& drive() { return drive_; }
  // The drive at a slave id (the cart's or a spare), null when none.
  Zlac8015d* drive_at(int slave_id);
  // Every slave id on the bus, the cart's drive first.
  std::vector<int> drive_slave_ids() const;
  bool scripted() const { return options_.script != nullptr; }
  ModbusDriveServer& modbus() { return *modbus_; }
  std::shared_ptr<SimGpioBank> gpio() { return gpio_; }
  std::shared_ptr<SimGamepadState> gamepad() { return gamepad_; }
  bool drive_answering() const;
  CameraFaults camera_faults() const;
  // The fate of a frame captured at `t_ns`, drawing the drop/black dice from the world's seed.
  FrameFate NextFrameFate(std::int64_t t_ns);
  DiskState disk() const;

  const scene::Scene& scene() const { return scene_; }
  const CartGeometry& geometry() const { return options_.geometry; }
  const WorldOptions& options() const { return options_; }
  std::size_t obstacle_count() const { return obstacle_count_; }

 private:
  World(scene::Scene scene, WorldOptions options);
  void TickLocked(std::int64_t t_ns);
  void ScriptedTickLocked(std::int64_t t_ns, double dt);
  void ApplyLocked(const FaultCommand& f);
  void RecordLocked(bool force);
  void WriteLogLocked(const TruthSample& s);
  TruthSample CurrentLocked() const;

  scene::Scene scene_;
  WorldOptions options_;
  std::unique_ptr<ManualClock> manual_;
  std::unique_ptr<Clock> steady_offset_;
  Clock* clock_ = nullptr;

  mutable std::mutex mu_;
  Zlac8015d drive_;
  std::vector<std::pair<int, std::unique_ptr<Zlac8015d>>> spare_drives_;
  std::unique_ptr<ModbusDriveServer> modbus_;
  std::shared_ptr<SimGpioBank> gpio_;
  std::shared_ptr<SimGamepadState> gamepad_;
  std::unique_ptr<CartPhysics> physics_;
  std::size_t obstacle_count_ = 0;

  std::int64_t now_ns_ = 0;
  double left_rpm_ = 0, right_rpm_ = 0;
  double left_wheel_rad_ = 0, right_wheel_rad_ = 0;
  bool contact_front_ = false, contact_rear_ = false;
  bool fault_front_ = false, fault_rear_ = false;

  std::vector<FaultCommand> schedule_;  // sorted by time
  std::function<void(const std::vector<int>&)> power_loss_handler_;
  std::vector<int> cart_pids_;
  bool power_lost_ = false;
  bool answering_ = true;
  CameraFaults camera_;
  DiskState disk_;
  std::mt19937_64 rng_;
  std::mt19937_64 garbage_rng_;  // its own, so the drop and black dice keep their sequences

  std::deque<TruthSample> history_;
  std::int64_t last_record_ns_ = -1;
  std::ofstream log_;
  bool log_csv_ = false;
};

// Obstacle segments for the cart physics: the floor plan's walls (doorways open) and the edges
// of every obstacle footprint.
std::vector<Segment2> ObstacleSegments(const scene::Scene& scene);

}  // namespace soi::sim
