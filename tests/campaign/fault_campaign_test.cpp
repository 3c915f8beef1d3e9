// The fault campaign: every fault the simulator injects, in every phase of a cart's work
// (bring-up, teleop, zigzag run, paused run, resumed run, run being stopped, daemon shutting
// down), soi-cartd and soi-sim as processes (real time, Modbus RTU on a pty). Each cell enters
// its phase, injects the fault and checks what the docs promise: the wheels at rest within the
// stated time (simulator truth), the run paused, ended or going on, the safety state, the daemon
// still answering, the fault named in its status or log, and no committed frame lost. Each cell
// writes its observation (JSON) to SOI_CAMPAIGN_OUT; `campaign_table` turns them into the table
// of docs/safety.md. Label `campaign` (scripts/campaign runs all 91 cells); a three-cell sample
// runs with the hil tests.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cartd_harness.hpp"
#include "soi/common/dataset/reader.hpp"

namespace soi::cart::hil {
namespace {

enum class Phase { kBringUp, kTeleop, kZigzag, kPause, kResume, kStop, kShutdown };
constexpr Phase kPhases[] = {Phase::kBringUp, Phase::kTeleop, Phase::kZigzag,  Phase::kPause,
                             Phase::kResume,  Phase::kStop,   Phase::kShutdown};

const char* PhaseName(Phase p) {
  switch (p) {
    case Phase::kBringUp: return "bring_up";
    case Phase::kTeleop: return "teleop";
    case Phase::kZigzag: return "zigzag";
    case Phase::kPause: return "pause";
    case Phase::kResume: return "resume";
    case Phase::kStop: return "stop";
    case Phase::kShutdown: return "shutdown";
  }
  return "?";
}

bool Moving(Phase p) {
  return p == Phase::kTeleop || p == Phase::kZigzag || p == Phase::kResume;
}
bool RunGoesOn(Phase p) {
  return p == Phase::kZigzag || p == Phase::kResume;
}

// The faults, as `failure ...` commands take them, and how the docs class them.
// kLinkLoss and kClockJump are not simulator faults: the operator's client (the one holding
// control) goes silent with its connection open, as a console on a dropped Wi-Fi link does; the
// cart computer's wall clock steps (libfaketime under soi-cartd), as NTP's first sync does.
enum class Kind { kStop, kDriveFault, kEndsRun, kRunGoesOn, kPowerLoss, kLinkLoss, kClockJump };
// soi-cartd's exit status after a SIGTERM with the fault in place: 0, 4 (a device did not take
// its stop), or either (wrong replies at a rate leave some transactions whole).
enum class ShutdownExit { kClean, kFailed, kEither };
struct Fault {
  const char* slug;
  const char* command;  // after "failure "
  Kind kind;
  const char* word;  // what the status or log must name, alternatives split by '|' (empty: none)
  ShutdownExit at_shutdown = ShutdownExit::kClean;
  bool latches = false;        // kStop: latched as an e-stop (else the bumper's hold)
  const char* stop = nullptr;  // kStop: the reaction in words
};
constexpr Fault kFaults[] = {
    {"drive_off", "drive off", Kind::kDriveFault, "drive", ShutdownExit::kFailed},
    {"drive_late", "drive latency 400", Kind::kDriveFault, "drive", ShutdownExit::kFailed},
    {"drive_crc", "drive crc 0.5", Kind::kDriveFault, "drive", ShutdownExit::kFailed},
    {"drive_wrong", "drive wrong 0.5", Kind::kDriveFault, "drive", ShutdownExit::kEither},
    {"drive_alarm", "drive fault left over_current", Kind::kDriveFault, "drive"},
    {"wheel_slip", "wheels slip 0.4 1.5", Kind::kRunGoesOn, ""},
    {"camera_stall", "camera stall 2", Kind::kRunGoesOn, ""},
    {"camera_drop", "camera drop 0.3", Kind::kRunGoesOn, ""},
    {"camera_black", "camera black 0.5", Kind::kRunGoesOn, ""},
    {"camera_garbage", "camera garbage 0.3", Kind::kRunGoesOn, ""},
    {"estop", "estop press", Kind::kStop, "estop", ShutdownExit::kClean, true,
     "wheels stop, e-stop latched"},
    {"bumper", "bumper front hit", Kind::kStop, "bumper", ShutdownExit::kClean, false,
     "wheels stop, only backing away allowed"},
    {"gpio_lost", "gpio lost", Kind::kStop, "gpio", ShutdownExit::kClean, true,
     "wheels stop, latched as an e-stop"},
    {"battery_low", "battery low 0.3", Kind::kEndsRun, "battery"},
    {"disk_full", "disk full", Kind::kEndsRun, "disk"},
    {"power_loss", "power loss", Kind::kPowerLoss, ""},
    {"console_link", "(the operator's link goes silent)", Kind::kLinkLoss, "deadman|console link"},
    {"clock_jump", "(the wall clock steps +1 h, then back 2 h)", Kind::kClockJump,
     "wall clock stepped"},
};

// What the docs promise for a cell (docs/cartd.md "Faults and reactions", docs/safety.md).
struct Promise {
  std::optional<double> stop_within_s;    // the wheels at rest within this (simulator) time
  std::optional<pb::RunState> run;        // the run's state afterwards
  std::optional<pb::SafetyState> safety;  // the safety state afterwards
  bool answering = true;                  // the daemon answers its API afterwards
  std::vector<int> exits{0};              // soi-cartd's exit status after its SIGTERM, one of
  std::string reaction;                   // in words, for the table
};

Promise PromiseFor(const Fault& f, Phase p) {
  Promise pr;
  if (f.kind == Kind::kPowerLoss) {
    pr.answering = false;
    pr.reaction = "both processes die; every committed frame survives";
    return pr;
  }
  if (p == Phase::kShutdown) {
    pr.answering = false;
    pr.stop_within_s = 1.0;
    pr.reaction = "the daemon still stops the wheels and exits; the dataset is whole";
    // A drive that does not take the stop: the watchdog stops the wheels, and the exit status
    // says the shutdown failed (4), naming the drive.
    if (f.at_shutdown == ShutdownExit::kFailed) {
      pr.exits = {4};
      pr.reaction = "the drive's watchdog stops the wheels; exit 4 names the drive";
    } else if (f.at_shutdown == ShutdownExit::kEither) {
      pr.exits = {0, 4};
      pr.reaction = "the wheels stop; exit 4 names the drive when its writes failed";
    }
    return pr;
  }
  const bool moving = Moving(p);
  switch (f.kind) {
    case Kind::kStop:
      pr.stop_within_s = moving ? 0.5 : 1.0;
      // A bumper holds an enabled cart (stopped); a disarmed one stays disarmed. Lost GPIO lines
      // leave the e-stop unknown, which latches as a press does.
      if (f.latches) {
        pr.safety = pb::SAFETY_STATE_ESTOP_LATCHED;
      } else if (p != Phase::kBringUp) {
        pr.safety = pb::SAFETY_STATE_STOPPED;
      }
      if (RunGoesOn(p) || p == Phase::kPause) pr.run = pb::RUN_STATE_PAUSED;
      pr.reaction = f.stop;
      if (RunGoesOn(p)) pr.reaction += ", run paused";
      break;
    case Kind::kDriveFault:
      // The drive's own watchdog (500 ms) stops the wheels even when no write gets through.
      pr.stop_within_s = 1.0;
      if (p != Phase::kBringUp) pr.safety = pb::SAFETY_STATE_FAULT;
      if (RunGoesOn(p) || p == Phase::kPause) pr.run = pb::RUN_STATE_PAUSED;
      pr.reaction = "fault latched, wheels stopped";
      if (RunGoesOn(p)) pr.reaction += ", run paused";
      break;
    case Kind::kEndsRun:
      if (RunGoesOn(p)) {
        pr.stop_within_s = 10.0;  // the battery's filter takes seconds
        pr.run = pb::RUN_STATE_STOPPED;
        pr.reaction = "run ends, wheels stop";
      } else {
        pr.reaction = p == Phase::kTeleop ? "teleop goes on (drive to the charger)"
                                          : "no run to end; reported";
        if (!moving) pr.stop_within_s = 1.0;
      }
      break;
    case Kind::kRunGoesOn:
      if (RunGoesOn(p)) pr.run = pb::RUN_STATE_RUNNING;
      if (!moving) pr.stop_within_s = 1.0;
      pr.reaction = RunGoesOn(p) ? "run goes on (odometry, then fiducials)" : "work goes on";
      break;
    case Kind::kLinkLoss:
      if (p == Phase::kTeleop) {
        pr.stop_within_s = 1.0;  // the deadman (0.5 s), then the ramp
        pr.safety = pb::SAFETY_STATE_STOPPED;
        pr.reaction = "deadman: wheels stop (stopped, not latched)";
      } else if (RunGoesOn(p)) {
        pr.stop_within_s = 2.0;  // the link timeout (1 s), then the ramp
        pr.run = pb::RUN_STATE_PAUSED;
        pr.reaction = "wheels stop, run paused (unsupervised) until the operator resumes";
      } else {
        pr.stop_within_s = 1.0;
        if (p == Phase::kPause) pr.run = pb::RUN_STATE_PAUSED;
        pr.reaction = p == Phase::kBringUp ? "no link yet; the daemon comes up"
                                           : "nothing moves; the state holds";
      }
      break;
    case Kind::kClockJump:
      if (RunGoesOn(p)) pr.run = pb::RUN_STATE_RUNNING;
      if (!moving) pr.stop_within_s = 1.0;
      if (p == Phase::kPause) pr.run = pb::RUN_STATE_PAUSED;
      pr.reaction = "logged; nothing else changes (the daemon's timing is not the wall clock)";
      break;
    case Kind::kPowerLoss: break;
  }
  if (p == Phase::kStop) pr.run = pb::RUN_STATE_STOPPED;
  return pr;
}

struct Cell {
  Fault fault;
  Phase phase;
  int fault_index, phase_index;  // the table's row and column
};

std::string CellName(const ::testing::TestParamInfo<Cell>& info) {
  return std::string(PhaseName(info.param.phase)) + "__" + info.param.fault.slug;
}

std::vector<Cell> AllCells() {
  std::vector<Cell> cells;
  for (int p = 0; p < static_cast<int>(std::size(kPhases)); ++p) {
    for (int f = 0; f < static_cast<int>(std::size(kFaults)); ++f)
      cells.push_back({kFaults[f], kPhases[p], f, p});
  }
  return cells;
}

std::string OutDir() {
  const char* e = std::getenv("SOI_CAMPAIGN_OUT");
  return e != nullptr && *e != '\0' ? e : SOI_CAMPAIGN_DEFAULT_OUT;
}

std::string ReadFrom(const std::string& path, std::streamoff from) {
  std::ifstream in(path);
  in.seekg(from);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::streamoff FileSize(const std::string& path) {
  std::error_code ec;
  const auto n = fs::file_size(path, ec);
  return ec ? 0 : static_cast<std::streamoff>(n);
}

class FaultCampaign : public ::testing::TestWithParam<Cell>, protected CartdHarness {
 protected:
  void SetUp() override { Open("campaign"); }
  void TearDown() override {
    StopTeleop();
    Close(HasFailure());
  }

  // Teleop: a second client holds control and drives forward slowly with the deadman held, at
  // 10 Hz, as the console does.
  void StartTeleop() {
    auto c = api::ApiClient::Connect(Path("cartd.sock"), "campaign-teleop");
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    teleop_client_ = std::move(*c);
    pb::Request a;
    a.mutable_acquire_control();
    ASSERT_TRUE(teleop_client_->Call(a).ok());
    pb::Request e;
    e.mutable_enable();
    ASSERT_TRUE(teleop_client_->Call(e).ok());
    teleop_ = std::thread([this] {
      std::uint64_t seq = 0;
      while (!stop_teleop_) {
        (void)teleop_client_->Call(CreepForward(++seq));
        std::this_thread::sleep_for(100ms);
      }
    });
    if (!WaitWheelsTurning(10s)) ADD_FAILURE() << "teleop did not turn the wheels within 10 s";
  }
  // Teleop's client stops sending and keeps its connection.
  void SilenceTeleop() {
    stop_teleop_ = true;
    if (teleop_.joinable()) teleop_.join();
  }
  void StopTeleop() {
    SilenceTeleop();
    teleop_client_.reset();
  }

  void Send(void (*fill)(pb::Request*)) {
    pb::Request r;
    fill(&r);
    const Status s = CallStatus(r);
    EXPECT_TRUE(s.ok()) << r.ShortDebugString() << ": " << s.ToString();
  }

  // soi-cartd under libfaketime: its wall clock is the real one plus the offset in `faketime`
  // (re-read once a second), its monotonic clock untouched.
  void FakeWallClock() {
    SetWallClockOffset("+0");
    cartd_env_ = {std::string("LD_PRELOAD=") + SOI_LIBFAKETIME,
                  "FAKETIME_TIMESTAMP_FILE=" + Path("faketime"), "FAKETIME_DONT_FAKE_MONOTONIC=1",
                  "FAKETIME_CACHE_DURATION=1"};
  }
  void SetWallClockOffset(const std::string& offset) {
    std::ofstream(Path("faketime.new")) << offset << "\n";
    fs::rename(Path("faketime.new"), Path("faketime"));  // whole, never half written
  }
  // +1 h, then 2 h back; each held long enough for the daemon's once-a-second look.
  void StepWallClock() {
    SetWallClockOffset("+3600");
    std::this_thread::sleep_for(2500ms);
    SetWallClockOffset("-3600");
    std::this_thread::sleep_for(2500ms);
  }

  std::unique_ptr<api::ApiClient> teleop_client_;
  std::thread teleop_;
  std::atomic<bool> stop_teleop_{false};
};

TEST_P(FaultCampaign, ReactionIsThePromisedOne) {
  const Cell cell = GetParam();
  const std::string command = std::string("failure ") + cell.fault.command;
  const Promise promise = PromiseFor(cell.fault, cell.phase);
  nlohmann::json out = {{"fault", cell.fault.command},    {"slug", cell.fault.slug},
                        {"phase", PhaseName(cell.phase)}, {"row", cell.fault_index},
                        {"column", cell.phase_index},     {"promise", promise.reaction}};
  if (cell.fault.kind == Kind::kClockJump) {
    if (std::string(SOI_LIBFAKETIME).empty())
      GTEST_SKIP() << "libfaketime is not installed (scripts/setup installs Debian's faketime)";
    FakeWallClock();
  }
  const std::string run_dir = Path("runs/campaign/dataset");
  bool daemon_up = true;
  std::uint64_t written_before = 0;
  std::streamoff log_from = 0;
  double safe_s = -1;

  // Enter the phase. Bring-up: the fault arrives while the daemon brings its devices up.
  if (cell.phase == Phase::kBringUp) {
    ASSERT_NO_FATAL_FAILURE(StartSim());
    WriteConfig(", free_space: sim");
    SpawnCartd();
    if (cell.fault.kind == Kind::kPowerLoss) {
      (void)simc_->InjectFault(command);
    } else if (cell.fault.kind == Kind::kClockJump) {
      StepWallClock();
    } else if (cell.fault.kind != Kind::kLinkLoss) {
      ASSERT_NO_FATAL_FAILURE(Inject(command));
    }
    daemon_up = CartdReady().empty();  // a daemon that refuses to start is a reaction too
    out["started"] = daemon_up;
    if (cell.fault.kind != Kind::kPowerLoss) {
      auto t = simc_->TruthNow();
      safe_s = t.ok() && t->left_rpm == 0 && t->right_rpm == 0 ? 0.0 : -1.0;
    }
  } else {
    // A link-loss cell keeps the daemon's default, a run supervised by its operator's link (the
    // harness's polls keep it alive until the fault).
    ASSERT_NO_FATAL_FAILURE(Start({}, ", free_space: sim", cell.fault.kind == Kind::kLinkLoss));
    if (cell.phase == Phase::kTeleop) {
      ASSERT_NO_FATAL_FAILURE(StartTeleop());
    } else {
      StartRun("campaign");
      WaitMoving();
      // Some frames on disk first, so that "nothing committed lost" is a claim about something.
      WaitFor([](const pb::Status& x) { return x.capture().written() >= 10; }, 20s,
              "10 frames written");
      if (cell.phase == Phase::kPause || cell.phase == Phase::kResume) {
        Send([](pb::Request* r) { r->mutable_pause_run(); });
        WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_PAUSED; }, 10s,
                "the pause");
      }
      if (cell.phase == Phase::kResume) {
        Send([](pb::Request* r) { r->mutable_resume_run(); });
        WaitMoving();
      }
    }
    // Frames on disk before the fault: the pipeline's count covers only its own start (a paused
    // run has none running), so the dataset is read too.
    written_before = GetStatus().capture().written();
    if (fs::exists(fs::path(run_dir) / "metadata.json")) {
      if (auto r = dataset::DatasetReader::Open(run_dir); r.ok())
        written_before = std::max<std::uint64_t>(written_before, (*r)->frame_count());
    }
    log_from = FileSize(Path("cartd.log"));
    if (cell.phase == Phase::kStop) Send([](pb::Request* r) { r->mutable_stop_run(); });
    if (cell.phase == Phase::kShutdown) {
      api_.reset();
      ::kill(cartd_->pid(), SIGTERM);
    }
    // The fault, then the wheels watched on the simulator's truth.
    if (cell.fault.kind == Kind::kPowerLoss) {
      api_.reset();
      (void)simc_->InjectFault(command);  // the reply may never come
    } else if (cell.fault.kind == Kind::kLinkLoss) {
      // The holder goes silent, its connection open: teleop's client, else the harness's own
      // (which from here watches the simulator's truth only, until the settle below is over).
      SilenceTeleop();
      safe_s = SecondsUntilWheelsStop(*promise.stop_within_s + 2.0);
    } else if (cell.fault.kind == Kind::kClockJump) {
      StepWallClock();
      safe_s = SecondsUntilWheelsStop(promise.stop_within_s ? *promise.stop_within_s + 2.0 : 1.0);
    } else {
      ASSERT_NO_FATAL_FAILURE(Inject(command));
      safe_s = SecondsUntilWheelsStop(promise.stop_within_s ? *promise.stop_within_s + 2.0 : 3.0);
    }
  }
  out["written_before"] = written_before;
  out["time_to_safe_s"] = safe_s;

  // Let the reaction settle (a battery filter, a camera stall's end), then look.
  if (cell.fault.kind != Kind::kPowerLoss && cell.phase != Phase::kShutdown && daemon_up) {
    std::this_thread::sleep_for(cell.fault.kind == Kind::kRunGoesOn ||
                                        cell.fault.kind == Kind::kDriveFault ||
                                        cell.fault.kind == Kind::kLinkLoss
                                    ? 3s
                                    : 1s);
    auto s = api_->GetStatus();
    out["answering"] = s.ok();
    if (s.ok()) {
      out["safety"] = pb::SafetyState_Name(s->safety());
      out["run"] = pb::RunState_Name(s->run());
      out["stated"] = s->stop_reason() + (s->run_end_reason().empty() ? "" : " / ") +
                      s->run_end_reason() + (s->drive_fault().empty() ? "" : " / ") +
                      s->drive_fault();
      if (promise.safety) {
        EXPECT_EQ(s->safety(), *promise.safety) << s->ShortDebugString();
      }
      if (promise.run) {
        EXPECT_EQ(s->run(), *promise.run) << s->ShortDebugString();
      }
    }
    EXPECT_EQ(s.ok(), promise.answering) << "the daemon's API after " << command;
  } else {
    out["answering"] = false;
  }
  StopTeleop();

  // Stop the daemon (SIGTERM) and the simulator, then count the frames that survived.
  int exit_status = -1;
  api_.reset();
  if (cartd_) {
    exit_status = cell.fault.kind == Kind::kPowerLoss || cell.phase == Phase::kShutdown
                      ? cartd_->Wait()
                      : cartd_->Signal(SIGTERM);
  }
  out["exit"] = WIFEXITED(exit_status) ? WEXITSTATUS(exit_status) : -1;
  // The log names what happened (read once the daemon is gone: everything is flushed).
  const std::string log = ReadFrom(Path("cartd.log"), log_from);
  std::string named;
  if (*cell.fault.word != '\0') {
    std::vector<std::string> words;
    std::istringstream alternatives(cell.fault.word);
    for (std::string w; std::getline(alternatives, w, '|');) words.push_back(w);
    std::istringstream lines(log);
    for (std::string line; named.empty() && std::getline(lines, line);) {
      for (const std::string& w : words)
        if (line.find(w) != std::string::npos) named = line.substr(0, 200);
    }
  }
  out["log_line"] = named;

  std::uint64_t readable = 0;
  if (fs::exists(fs::path(run_dir) / "metadata.json")) {
    auto repaired = dataset::RepairDataset(run_dir);
    EXPECT_TRUE(repaired.ok()) << repaired.status().ToString();
    auto r = dataset::DatasetReader::Open(run_dir);
    if (r.ok()) readable = (*r)->frame_count();
  }
  const std::uint64_t lost = written_before > readable ? written_before - readable : 0;
  out["readable_after"] = readable;
  out["frames_lost"] = lost;

  // The promise (a cell passed when none of its checks, here or above, failed).
  EXPECT_EQ(lost, 0u) << "committed frames lost";
  if (promise.stop_within_s && cell.phase != Phase::kBringUp) {
    EXPECT_GE(safe_s, 0.0) << "the wheels did not stop within " << *promise.stop_within_s + 2.0
                           << " s";
    EXPECT_LE(safe_s, *promise.stop_within_s)
        << "the promise: at rest within " << *promise.stop_within_s << " s";
  }
  if (cell.phase == Phase::kShutdown && cell.fault.kind != Kind::kPowerLoss) {
    EXPECT_NE(std::find(promise.exits.begin(), promise.exits.end(), out["exit"].get<int>()),
              promise.exits.end())
        << "soi-cartd's exit status on SIGTERM: " << out["exit"].get<int>();
  }
  if (cell.fault.kind == Kind::kClockJump && cell.phase != Phase::kShutdown) {
    EXPECT_FALSE(named.empty()) << "no log line says the wall clock stepped";
  }
  if (*cell.fault.word != '\0' && Moving(cell.phase) && promise.stop_within_s) {
    EXPECT_FALSE(named.empty()) << "no log line names the " << cell.fault.word;
  }
  out["passed"] = !HasFailure();

  const fs::path dir = OutDir();
  fs::create_directories(dir);
  std::ofstream(dir / (std::string(PhaseName(cell.phase)) + "__" + cell.fault.slug + ".json"))
      << out.dump(2) << "\n";
}

INSTANTIATE_TEST_SUITE_P(Cells, FaultCampaign, ::testing::ValuesIn(AllCells()), CellName);

}  // namespace
}  // namespace soi::cart::hil
