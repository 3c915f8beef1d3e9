// soi-cartd as a process against soi-sim (real time) over Modbus RTU on a pty, for the hil tests
// and the fault campaign: start both, drive the daemon through its API, inject faults, and watch
// the simulator's truth (wheels at rest, the drive's stop command).
//
// The daemon's clock is the simulator's (clock: sim), so its stamps compare with the truth; with
// lockstep_ set, the simulator runs in lockstep and the daemon moves its time (clock: lockstep).
#pragma once

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "sim_process.hpp"
#include "soi/cart/api/api_client.hpp"
#include "soi/hw_sim/sim_client.hpp"

namespace soi::cart::hil {

namespace pb = ::soi::v1::cart;
using sim::hil::ChildProcess;
using sim::hil::SimProcess;
using sim::hil::TempPath;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

class CartdHarness {
 public:
  // A fresh folder for the processes' sockets, logs, config and runs.
  void Open(const std::string& tag) {
    dir_ = TempPath(tag);
    fs::create_directories(dir_);
  }
  // Stops both processes; the folder stays when `keep` (a failure to look at).
  void Close(bool keep) {
    api_.reset();
    cartd_.reset();
    simc_.reset();
    sim_.reset();
    if (!keep) fs::remove_all(dir_);
  }

  std::string Path(const std::string& name) const { return (fs::path(dir_) / name).string(); }

  void StartSim(const std::vector<std::string>& faults = {}) {
    std::vector<std::string> args{
        "--scene", SOI_SCENES_DIR "/office.yaml", "--modbus-pty", Path("drive"), "--control",
        Path("sim.sock"), "--camera-size", "512x512", "--camera-rate", "10",
        // The nominal camera exactly, as these tests were sized for: with a typical assembly
        // (and 0.3 px of model sigma) the frames with two or more tags fell to 88-89 %, below
        // ZigzagRunOfOfficeMatchesTruth's 90 % (the demo measures the assembled, calibrated
        // cart).
        "--camera-assembly", "ideal", "--seed", "7", "--log-level", "warn"};
    if (lockstep_) args.push_back("--lockstep");
    for (const std::string& f : faults) {
      args.push_back("--fault");
      args.push_back(f);
    }
    sim_ = std::make_unique<SimProcess>(args, Path("sim.log"));
    ASSERT_TRUE(sim_->WaitReady()) << "soi-sim did not start; see " << Path("sim.log");
    auto c = sim::SimClient::Connect(Path("sim.sock"), "cartd-hil");
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    simc_ = std::move(*c);
  }

  // `console_link`: a run needs its operator's link (the daemon's default); the harness's tests
  // turn it off so that they need not keep polling, the campaign's link-loss cells keep it.
  void WriteConfig(const std::string& extra_capture = "", bool console_link = false) {
    std::ofstream f(Path("cart.yaml"));
    f << "format_version: 1\n"
      << "name: hil-cart\n"
      << "scene: " << SOI_SCENES_DIR << "/office.yaml\n"
      << "fiducials: {map: " << SOI_SCENES_DIR << "/office-survey.yaml}\n"
      << "data_dir: " << Path("runs") << "\n"
      << "clock: " << (lockstep_ ? "lockstep" : "sim") << "\n"
      << "sim: {socket: " << Path("sim.sock") << "}\n"
      << "drive: {type: zlac8015d, transport: rtu, device: " << Path("drive")
      << ", baud: 115200, slave_id: 1, watchdog_ms: 500, response_timeout_ms: 250}\n"
      << "gpio: {type: sim, socket: " << Path("sim.sock")
      << "}\n"
      // The daemon's plumbing under test, not its calibration: the simulator's true camera as
      // a labelled oracle (the demo measures the calibrated cart, docs/cartd.md "Figures").
      // The oracle is the exact camera: no model error to add to the bearings.
      << "camera: {type: sim, pixel_format: gray8, intrinsics: oracle, model_sigma_px: 0}\n"
      << "api: {socket: " << Path("cartd.sock") << "}\n"
      << "capture: {jpeg_quality: 90, encoder_threads: 1, disk_reserve_mb: 16" << extra_capture
      << "}\n"
      << "safety: {run_requires_console_link: " << (console_link ? "true" : "false") << "}\n"
      << "zigzag: {row_spacing_m: 0.5, speed_m_s: 0.3}\n"
      << extra_config_;
  }

  // Starts soi-cartd on cart.yaml (its stderr to cartd.log) without waiting for it.
  void SpawnCartd() {
    cartd_ = std::make_unique<ChildProcess>(SOI_CARTD_EXE,
                                            std::vector<std::string>{"--config", Path("cart.yaml")},
                                            Path("cartd.log"), cartd_env_);
  }
  // Waits up to 30 s for "soi-cartd: ready" and connects to its API; what went wrong, or empty.
  std::string CartdReady() {
    if (!cartd_->WaitForLine("soi-cartd: ready", {}, 30s))
      return "soi-cartd did not start; see " + Path("cartd.log");
    auto c = api::ApiClient::Connect(Path("cartd.sock"), "hil");
    if (!c.ok()) return c.status().ToString();
    api_ = std::move(*c);
    return "";
  }
  void StartCartd() {
    SpawnCartd();
    const std::string not_ready = CartdReady();
    ASSERT_TRUE(not_ready.empty()) << not_ready;
  }

  void Start(const std::vector<std::string>& faults = {}, const std::string& extra_capture = "",
             bool console_link = false) {
    StartSim(faults);
    WriteConfig(extra_capture, console_link);
    StartCartd();
  }

  pb::Reply Call(pb::Request req) {
    auto r = api_->Call(std::move(req));
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return r.ok() ? *r : pb::Reply{};
  }
  Status CallStatus(pb::Request req) { return api_->Call(std::move(req)).status(); }

  pb::Status GetStatus() {
    auto s = api_->GetStatus();
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? *s : pb::Status{};
  }

  // A teleop command as the console sends it at 10 Hz: forward at 0.1 m/s, the deadman held.
  static pb::Request CreepForward(std::uint64_t sequence) {
    pb::Request d;
    d.mutable_drive()->set_sequence(sequence);
    d.mutable_drive()->set_deadman(true);
    d.mutable_drive()->set_linear_m_s(0.1);
    return d;
  }

  // Whether a wheel turns (the simulator's truth) within `timeout`.
  bool WaitWheelsTurning(std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto t = simc_->TruthNow();
      if (t.ok() && (t->left_rpm != 0 || t->right_rpm != 0)) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }

  // After a pause: enable, resume the run, and wait until the wheels turn again.
  void EnableAndResume() {
    pb::Request en;
    en.mutable_enable();
    EXPECT_TRUE(CallStatus(en).ok());
    pb::Request resume;
    resume.mutable_resume_run();
    EXPECT_TRUE(CallStatus(resume).ok());
    WaitMoving();
  }

  void AcquireAndEnable() {
    pb::Request a;
    a.mutable_acquire_control();
    Call(a);
    pb::Request e;
    e.mutable_enable();
    Call(e);
  }

  void StartRun(const std::string& name, bool resume = false) {
    AcquireAndEnable();
    pb::Request r;
    r.mutable_start_run()->set_run_name(name);
    r.mutable_start_run()->set_resume(resume);
    Call(r);
  }

  // Polls the status until `pred` holds; the last status seen.
  pb::Status WaitFor(const std::function<bool(const pb::Status&)>& pred,
                     std::chrono::seconds timeout, const char* what) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    pb::Status s;
    while (std::chrono::steady_clock::now() < deadline) {
      s = GetStatus();
      if (pred(s)) return s;
      std::this_thread::sleep_for(100ms);
    }
    ADD_FAILURE() << "timed out waiting for " << what << "; last status: " << s.ShortDebugString();
    return s;
  }

  // The run under way and the wheels turning (a run holds them at zero until its first fix).
  pb::Status WaitMoving() {
    pb::Status s = WaitFor(
        [](const pb::Status& x) {
          return x.safety() == pb::SAFETY_STATE_MOVING && x.run() == pb::RUN_STATE_RUNNING;
        },
        40s, "the run moving");
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    while (std::chrono::steady_clock::now() < deadline) {
      auto t = simc_->TruthNow();
      if (!t.ok()) break;
      if (t->left_rpm != 0 || t->right_rpm != 0) return s;
      std::this_thread::sleep_for(10ms);
    }
    ADD_FAILURE() << "the wheels did not turn within 10 s of the run moving";
    return s;
  }

  // Simulator seconds until both wheels are at rest (truth), from now; -1 after `timeout_s`.
  double SecondsUntilWheelsStop(double timeout_s) {
    const auto t0 = simc_->Now();
    EXPECT_TRUE(t0.ok());
    for (;;) {
      auto t = simc_->TruthNow();
      if (!t.ok()) return -1;
      if (t->left_rpm == 0 && t->right_rpm == 0) return static_cast<double>(t->t_ns - *t0) * 1e-9;
      if (static_cast<double>(t->t_ns - *t0) * 1e-9 > timeout_s) return -1;
      std::this_thread::sleep_for(5ms);
    }
  }

  void Inject(const std::string& fault) {
    const Status s = simc_->InjectFault(fault);
    ASSERT_TRUE(s.ok()) << fault << ": " << s.ToString();
  }

  const std::string& dir() const { return dir_; }

 protected:
  std::string dir_;
  std::unique_ptr<SimProcess> sim_;
  std::unique_ptr<sim::SimClient> simc_;
  std::unique_ptr<ChildProcess> cartd_;
  std::vector<std::string> cartd_env_;  // added to soi-cartd's environment (SpawnCartd)
  std::string extra_config_;            // more top-level sections of cart.yaml (WriteConfig)
  bool lockstep_ = false;  // soi-sim --lockstep, clock: lockstep (StartSim, WriteConfig)
  std::unique_ptr<api::ApiClient> api_;
};

}  // namespace soi::cart::hil
