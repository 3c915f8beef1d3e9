// soi-cartd's core: the devices the config names, the safety supervisor, the live pose, the
// automated zigzag run, the capture pipeline and the control API, joined by one control loop.
//
// Threads:
//   control loop (control_hz): GPIO events, drive feedback, gamepad, API commands (posted to
//     it as tasks), the run's path follower, the supervisor's decision, the drive write. Every
//     device but the camera is bound to this thread, and so is the supervisor.
//   capture pipeline (cart_capture): camera, analyzer (the Localizer), encoders, writer, while
//     an automated run is capturing; otherwise (capture.live, default on) the pipeline's live
//     mode: camera and analyzer only, so the live pose and the preview work while the operator
//     drives by hand. A run's start replaces the live pipeline by the recording one; its end or
//     pause brings the live one back.
//   preview encoder (capture::PreviewEncoder, `preview:`): fed by either pipeline's analyzer
//     thread; runs the preview sink (SetPreviewSink) on its own thread.
//   API server (cart_api) and console server (cart_console, when configured): decode requests
//     and post them to the control loop, waiting for the reply; both call the ApiHandler
//     methods through one SerializedHandler, so they run one at a time.
//   main: waits for SIGTERM/SIGINT and calls Shutdown().
//
// Shutdown order (SIGTERM): the run ends (progress saved), the wheels ramp to zero, the drive is
// disabled, the capture pipeline drains, commits and fsyncs the dataset, the devices are
// deactivated, the API socket closes.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "soi/cart/api/api_server.hpp"
#include "soi/cart/capture/pipeline.hpp"
#include "soi/cart/console/console_server.hpp"
#include "soi/cart/daemon/api_fanout.hpp"
#include "soi/cart/daemon/backends.hpp"
#include "soi/cart/daemon/config.hpp"
#include "soi/cart/daemon/control_authority.hpp"
#include "soi/cart/daemon/localizer.hpp"
#include "soi/cart/daemon/lockstep_clock.hpp"
#include "soi/cart/daemon/odometry_history.hpp"
#include "soi/cart/daemon/run_controller.hpp"
#include "soi/cart/daemon/systemd.hpp"
#include "soi/cart/safety/supervisor.hpp"
#include "soi/common/fiducial/survey.hpp"
#include "soi/common/hal/camera_source.hpp"
#include "soi/common/hal/gamepad.hpp"
#include "soi/common/hal/gpio_lines.hpp"
#include "soi/common/hal/motor_drive.hpp"

namespace soi::cart::daemon {

class Cartd final : public api::ApiHandler {
 public:
  // Loads the scene, makes the clock and the devices (nothing is opened yet) with the backends
  // the config names, from `backends` (kept by reference: it must outlive the daemon).
  // `clock`, when given, replaces the config's (it must outlive the daemon): a ManualClock steps
  // the control loop in lockstep, so a test measures latencies in deterministic time.
  static Result<std::unique_ptr<Cartd>> Create(
      CartdConfig config, const BackendRegistry& backends = BackendRegistry::Builtin(),
      Clock* clock = nullptr);
  ~Cartd() override;

  // Configures and activates the devices (a device that cannot open names itself and why),
  // starts the control loop and the API server.
  Status Start();
  // The ordered stop (see the file comment). Idempotent; returns the first error.
  Status Shutdown();

  // ApiHandler (the API server's thread).
  void HandleRequest(const api::ClientInfo& client, const v1::cart::Request& request,
                     v1::cart::Reply* reply) override;
  v1::cart::Status CurrentStatus() override;
  v1::cart::HelloReply Describe() override;
  void ClientGone(const api::ClientInfo& client) override;

  // Where the preview's JPEGs go (the console server's PublishPreview); an empty function
  // disconnects. Thread-safe; callable before or after Start. The sink runs on the preview
  // encoder's thread, never on the control loop; it must not block for long (the encoder skips
  // frames meanwhile, the capture does not wait). No effect with `preview: {enabled: false}`.
  void SetPreviewSink(capture::PreviewSink sink);
  // The newest preview JPEG (null before the first, or without a preview). Thread-safe.
  std::shared_ptr<const std::string> LatestPreview() const;
  // The preview encoder's counters; nullopt without a preview. Thread-safe.
  std::optional<capture::PreviewCounters> PreviewStats() const;
  // The floor plan and fiducial map as the GetMap request answers it. Immutable after Create.
  const v1::cart::MapView& map_view() const { return map_view_; }

  Clock& clock() { return *clock_; }
  const CartdConfig& config() const { return config_; }

 private:
  Cartd(CartdConfig config, const BackendRegistry& backends)
      : config_(std::move(config)), backends_(&backends) {}
  Status MakeDevices();
  void ControlLoop();
  // One control cycle: RunPostedTasks, ReadInputs, Decide, WriteOutputs.
  struct CycleInputs {
    std::vector<hal::GpioEvent> events;  // this cycle's GPIO changes (both looks)
    bool estop_edge = false;             // an e-stop press among the first look's
  };
  void Cycle(std::int64_t now_ns, double dt_s);
  void RunPostedTasks();
  CycleInputs ReadInputs();
  void PollGpio(std::vector<hal::GpioEvent>* events);
  void ReopenGpio(std::int64_t now_ns);
  void WatchWallClock();
  safety::CycleOutput Decide(std::int64_t now_ns, double dt_s, CycleInputs* in);
  void WriteOutputs(std::int64_t now_ns, const safety::CycleOutput& out, const CycleInputs& in);
  // Queues `task` for the control thread's next cycle, without waiting.
  void Post(std::function<void()> task);
  // Runs `task` on the control thread and waits (up to 2 s) for it.
  Status OnControl(std::function<Status()> task);
  void Publish(v1::cart::EventKind kind, const std::string& what, const std::string& detail);
  void OnSafetyEvent(const safety::SafetyEvent& e);

  // Control thread.
  Status StartRun(const v1::cart::StartRun& request);
  Status StartCapture();
  void StopCapture(const std::string& why);
  // The live (non-recording) pipeline, when capture.live is on and no run records.
  void StartLive();
  void StopLive();
  void EndRun(bool done, const std::string& reason);
  // A safety stop pauses the run (capture stopped, progress kept); ResumeRun continues it.
  void PauseRun(const std::string& reason);
  Status ResumeRun();
  // `written_ns`: when the cycle's drive write (or e-stop) returned; `reached_drive`: whether
  // the drive acknowledged one (only then does a latency end).
  void MeasureLatency(const safety::CycleOutput& out, const std::vector<hal::GpioEvent>& events,
                      bool reached_drive, std::int64_t written_ns);
  motion::PoseEstimate PoseForRun() const;

  // The API's requests (HandleRequest dispatches through FindRoute).
  struct RequestContext {
    const api::ClientInfo& client;
    const v1::cart::Request& request;
    v1::cart::Reply* reply = nullptr;
    bool denied = false;  // refused because another client holds control
  };
  struct Route;
  static const Route* FindRoute(v1::cart::Request::CommandCase command);
  Status OnGetStatus(RequestContext& r);
  Status OnAcquireControl(RequestContext& r);
  Status OnReleaseControl(RequestContext& r);
  Status OnDrive(RequestContext& r);
  Status OnEnable(RequestContext& r);
  Status OnDisable(RequestContext& r);
  Status OnEstop(RequestContext& r);
  Status OnRearm(RequestContext& r);
  Status OnStartRun(RequestContext& r);
  Status OnPauseRun(RequestContext& r);
  Status OnResumeRun(RequestContext& r);
  Status OnStopRun(RequestContext& r);
  Status OnSetExposure(RequestContext& r);
  Status OnGetEvents(RequestContext& r);
  Status OnGetPlan(RequestContext& r);
  Status OnGetMap(RequestContext& r);
  Status OnGetCoverage(RequestContext& r);
  hal::WheelSpeeds TeleopWheels(double v, double w) const;
  void UpdateStatus(std::int64_t now_ns);

  CartdConfig config_;
  const BackendRegistry* backends_;
  std::unique_ptr<Clock> owned_clock_;
  Clock* clock_ = nullptr;
  LockstepClock* lockstep_ = nullptr;  // clock: lockstep (owned_clock_), else null
  std::uint64_t lockstep_floor_ = 0;   // taken_end of the pipelines stopped so far (control thread)
  scene::Scene scene_;
  fiducial::FiducialSurvey fiducial_map_;  // what the cart tracks against (config `fiducials:`)
  std::unique_ptr<camera::CameraModel> camera_model_;
  dataset::Metadata metadata_;

  std::unique_ptr<hal::MotorDrive> drive_;
  std::unique_ptr<hal::GpioLines> gpio_;
  std::unique_ptr<hal::CameraSource> camera_;
  std::unique_ptr<hal::Gamepad> gamepad_;
  hal::FrameFormat camera_format_;

  OdometryHistory odometry_;
  std::unique_ptr<Localizer> localizer_;
  std::unique_ptr<safety::SafetySupervisor> supervisor_;
  std::unique_ptr<RunController> run_;
  std::unique_ptr<capture::CapturePipeline> pipeline_;
  std::unique_ptr<capture::CapturePipeline> live_;  // control thread (main before Start ends)
  std::int64_t live_retry_ns_ = 0;
  std::int64_t gpio_retry_ns_ = 0;  // the next attempt to reopen a lost GPIO backend
  std::int64_t wall_check_steady_ns_ = 0, wall_check_wall_ns_ = 0;  // WatchWallClock's last look
  std::atomic<bool> live_stopped_{false};  // set by the live pipeline's on_stop
  std::atomic<bool> shutting_down_{false};
  // Created in Start; the pointer is then fixed until Shutdown's end.
  mutable std::mutex preview_mu_;
  capture::PreviewSink preview_sink_;
  std::unique_ptr<capture::PreviewEncoder> preview_;
  v1::cart::MapView map_view_;
  // Both servers call the handler through this (each from its own thread).
  std::unique_ptr<SerializedHandler> serialized_;
  std::unique_ptr<api::ApiServer> api_;
  std::unique_ptr<console::ConsoleServer> console_;  // when the config has `console:`
  spdlog::sink_ptr log_lines_;                       // log records to both servers' subscribers
  SystemdNotifier systemd_;

  // Control-thread state.
  bool waiting_for_fix_ = false;
  std::int64_t fix_deadline_ns_ = 0;
  std::uint64_t coverage_written_ = 0;
  std::uint64_t gamepad_sequence_ = 0;
  hal::DriveFeedback feedback_;
  hal::WheelSpeeds last_command_;
  std::optional<std::int64_t> estop_edge_ns_;
  std::int64_t last_teleop_ns_ = 0;
  bool was_moving_ = false;
  double last_estop_latency_ms_ = 0;
  double last_deadman_stop_ms_ = 0;
  std::uint64_t rate_captured_ = 0;  // frame rate: captured count and time of the last sample
  std::int64_t rate_ns_ = 0;
  double frame_rate_hz_ = 0;

  std::thread control_thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> capture_stopped_{false};  // set by the pipeline's on_stop
  std::atomic<bool> started_{false};
  bool shut_down_ = false;

  std::mutex tasks_mu_;
  std::deque<std::function<void()>> tasks_;

  ControlAuthority authority_;

  mutable std::mutex status_mu_;
  v1::cart::Status status_;
  std::uint64_t event_sequence_ = 0;
  std::deque<v1::cart::Event> recent_events_;
};

}  // namespace soi::cart::daemon
