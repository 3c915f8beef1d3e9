// soi-cartd in-process (Cartd, its control loop, the Localizer and the capture pipeline) on fake
// devices chosen by config through the backend registry: the API's requests answered by the
// dispatcher, control authority, teleop reaching the wheels, a GPIO e-stop stopping them, the
// intrinsics rule. CartdLockstep runs the control loop on a ManualClock that moves only while the
// loop sleeps, so the safety goals (e-stop edge to stop at the drive <= 50 ms, deadman expiry to
// stop <= 550 ms after the last command) are asserted in deterministic time on any load; the
// other tests' waits only bound how long a test may take to see a state.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "cartd_fake_devices.hpp"
#include "soi/cart/api/api_session.hpp"
#include "soi/cart/daemon/cartd.hpp"
#include "temp_path.hpp"

#ifndef SOI_SCENES_DIR
#define SOI_SCENES_DIR "scenes"
#endif

namespace soi::cart::daemon {
namespace {

namespace fs = std::filesystem;
namespace pb = ::soi::v1::cart;
using testing::FakeDevices;
using testing::WithFakes;

template <class Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds limit = std::chrono::milliseconds(5000)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return pred();
}

class CartdInProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = sim::hil::TempPath("soi-cartd-inprocess");
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (cartd_) {
      EXPECT_TRUE(cartd_->Shutdown().ok());
    }
    cartd_.reset();
    fs::remove_all(dir_);
  }

  std::string Config(const std::string& camera = "{type: fake}") const {
    return "format_version: 1\n"
           "name: bench-cart\n"
           "scene: " +
           (fs::path(SOI_SCENES_DIR) / "office.yaml").string() + "\n" +
           "fiducials: {map: " + (fs::path(SOI_SCENES_DIR) / "office-survey.yaml").string() +
           "}\n" + "data_dir: " + (dir_ / "data").string() + "\n" +
           "control_hz: 100\n"
           "drive: {type: fake}\n"
           "gpio: {type: fake}\n"
           "camera: " +
           camera + "\n" + "api: {socket: " + (dir_ / "api.sock").string() + "}\n" +
           "preview: {enabled: false}\n"
           "capture: {live: false}\n"
           "log: {level: warn}\n";
  }

  Status StartWith(const std::string& text, Clock* clock = nullptr) {
    auto config = ParseCartdConfig(text, "cart.yaml", dir_, registry_);
    if (!config.ok()) return config.status();
    auto cartd = Cartd::Create(std::move(*config), registry_, clock);
    if (!cartd.ok()) return cartd.status();
    cartd_ = std::move(*cartd);
    return cartd_->Start();
  }

  pb::Reply Ask(const api::ClientInfo& client, const pb::Request& request) {
    pb::Reply reply;
    cartd_->HandleRequest(client, request, &reply);
    return reply;
  }
  pb::Reply Ask(const api::ClientInfo& client, void (*fill)(pb::Request*)) {
    pb::Request r;
    fill(&r);
    return Ask(client, r);
  }
  pb::Status CartStatus() {
    pb::Request r;
    r.mutable_get_status();
    return Ask(operator_, r).status();
  }

  fs::path dir_;
  FakeDevices fakes_;
  BackendRegistry registry_ = WithFakes(&fakes_);
  std::unique_ptr<Cartd> cartd_;
  api::ClientInfo operator_{api::NextClientId(), "operator", true};
  api::ClientInfo watcher_{api::NextClientId(), "watcher", true};
};

TEST_F(CartdInProcess, TeleopReachesTheWheelsAndAGpioEstopStopsThem) {
  // GIVEN the daemon on fake devices, the operator holding control with the drive enabled
  ASSERT_TRUE(StartWith(Config()).ok());
  ASSERT_NE(fakes_.drive, nullptr);
  EXPECT_EQ(Ask(operator_, [](pb::Request* r) { r->mutable_acquire_control(); }).error().code(),
            pb::ERROR_CODE_NONE);
  EXPECT_EQ(Ask(operator_, [](pb::Request* r) { r->mutable_enable(); }).error().code(),
            pb::ERROR_CODE_NONE);
  // WHEN it drives forward with the deadman held (commands faster than the 0.5 s timeout)
  std::uint64_t sequence = 0;
  auto drive = [&] {
    pb::Request r;
    r.mutable_drive()->set_sequence(++sequence);
    r.mutable_drive()->set_deadman(true);
    r.mutable_drive()->set_linear_m_s(0.2);
    return Ask(operator_, r);
  };
  EXPECT_EQ(drive().error().code(), pb::ERROR_CODE_NONE);
  // THEN both wheels turn forward
  EXPECT_TRUE(WaitFor([&] {
    (void)drive();
    const hal::WheelSpeeds w = fakes_.drive->last();
    return w.left > 0 && w.right > 0;
  })) << "last command "
      << fakes_.drive->last().left << ", " << fakes_.drive->last().right;
  EXPECT_TRUE(WaitFor([&] { return CartStatus().safety() == pb::SAFETY_STATE_MOVING; }));

  // WHEN the e-stop line is pressed
  fakes_.gpio->Set(hal::InputLine::kEstop, true);
  // THEN the drive's quick stop fires, the wheels are commanded to zero and the state latches,
  // and further drive commands are refused
  EXPECT_TRUE(WaitFor([&] { return fakes_.drive->estops() > 0; }));
  EXPECT_TRUE(WaitFor([&] { return CartStatus().safety() == pb::SAFETY_STATE_ESTOP_LATCHED; }));
  EXPECT_EQ(fakes_.drive->last().left, 0);
  EXPECT_EQ(fakes_.drive->last().right, 0);
  EXPECT_NE(drive().error().code(), pb::ERROR_CODE_NONE);
}

TEST_F(CartdInProcess, OneClientHoldsControlOthersAreDeniedUnlessTheyForce) {
  ASSERT_TRUE(StartWith(Config()).ok());
  EXPECT_EQ(Ask(operator_, [](pb::Request* r) { r->mutable_acquire_control(); }).error().code(),
            pb::ERROR_CODE_NONE);
  // The status is the control loop's snapshot: it shows the holder from the next cycle on.
  EXPECT_TRUE(WaitFor([&] { return CartStatus().control_holder() == "operator"; }));
  // Another client may watch, not take control, nor enable.
  const pb::Reply denied = Ask(watcher_, [](pb::Request* r) { r->mutable_acquire_control(); });
  EXPECT_EQ(denied.error().code(), pb::ERROR_CODE_PERMISSION_DENIED);
  EXPECT_NE(denied.error().message().find("operator"), std::string::npos)
      << denied.error().message();
  EXPECT_EQ(Ask(watcher_, [](pb::Request* r) { r->mutable_enable(); }).error().code(),
            pb::ERROR_CODE_PERMISSION_DENIED);
  // Anyone may e-stop.
  EXPECT_EQ(Ask(watcher_, [](pb::Request* r) { r->mutable_estop(); }).error().code(),
            pb::ERROR_CODE_NONE);
  // Forcing takes it; the first client then needs it back.
  pb::Request force;
  force.mutable_acquire_control()->set_force(true);
  EXPECT_EQ(Ask(watcher_, force).error().code(), pb::ERROR_CODE_NONE);
  EXPECT_TRUE(WaitFor([&] { return CartStatus().control_holder() == "watcher"; }));
  EXPECT_EQ(Ask(operator_, [](pb::Request* r) { r->mutable_rearm(); }).error().code(),
            pb::ERROR_CODE_PERMISSION_DENIED);
  // A client that goes away gives control up.
  cartd_->ClientGone(watcher_);
  EXPECT_TRUE(WaitFor([&] { return CartStatus().control_holder().empty(); }));
  EXPECT_EQ(Ask(operator_, [](pb::Request* r) { r->mutable_enable(); }).error().code(),
            pb::ERROR_CODE_FAILED_PRECONDITION);
}

TEST_F(CartdInProcess, RequestsWithoutAHandlerAreUnsupported) {
  ASSERT_TRUE(StartWith(Config()).ok());
  const pb::Reply r = Ask(operator_, pb::Request());
  EXPECT_EQ(r.error().code(), pb::ERROR_CODE_UNSUPPORTED);
}

TEST_F(CartdInProcess, ACameraThatStatesNoIntrinsicsNeedsCameraModel) {
  registry_ = WithFakes(&fakes_, /*camera_states_intrinsics=*/false);
  const Status refused = StartWith(Config());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("camera.model"), std::string::npos) << refused.message();
  cartd_.reset();
  // With the calibration in the config, it starts.
  const std::string model =
      "{type: fake, model: {model: paraboloid, width: 256, height: 256, "
      "parameters: {focal_radius: 64, cx: 127.5, cy: 127.5}}}";
  const Status started = StartWith(Config(model));
  EXPECT_TRUE(started.ok()) << started.ToString();
}

TEST_F(CartdInProcess, UnknownBackendsAndBadModelsAreNamed) {
  auto unknown = ParseCartdConfig(Config("{type: thermal}"), "cart.yaml", dir_, registry_);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("one of v4l2, libcamera, sim, fake"), std::string::npos)
      << unknown.status().message();
  auto bad =
      ParseCartdConfig(Config("{type: fake, model: {model: paraboloid, width: 256, height: 256, "
                              "parameters: {focal_radius: -1, cx: 127.5, cy: 127.5}}}"),
                       "cart.yaml", dir_, registry_);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("camera.model"), std::string::npos)
      << bad.status().message();
}

}  // namespace
}  // namespace soi::cart::daemon

namespace soi::cart::daemon {
namespace {

// Moves `clock` to the control loop's next wake-up each time it sleeps (a real millisecond apart,
// so API calls from the test interleave with cycles as they would at 10x real time). Time never
// moves while the loop works: what it does in a cycle takes zero time, and a latency is the number
// of periods it waited.
class Lockstep {
 public:
  explicit Lockstep(ManualClock& clock) : clock_(clock), thread_([this] { Run(); }) {}
  ~Lockstep() {
    stop_ = true;
    thread_.join();
  }

 private:
  void Run() {
    while (!stop_) {
      if (clock_.WaitForSleepers(1, std::chrono::milliseconds(10))) {
        const std::optional<std::int64_t> next = clock_.NextDeadline();
        if (next && *next > clock_.NowNs()) clock_.AdvanceTo(*next);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  ManualClock& clock_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class CartdLockstep : public CartdInProcess {
 protected:
  void SetUp() override {
    CartdInProcess::SetUp();
    stepper_ = std::make_unique<Lockstep>(clock_);
    ASSERT_TRUE(StartWith(Config(), &clock_).ok());
    ASSERT_EQ(Ask(operator_, [](pb::Request* r) { r->mutable_acquire_control(); }).error().code(),
              pb::ERROR_CODE_NONE);
    ASSERT_EQ(Ask(operator_, [](pb::Request* r) { r->mutable_enable(); }).error().code(),
              pb::ERROR_CODE_NONE);
  }
  void TearDown() override {
    if (cartd_) {
      EXPECT_TRUE(cartd_->Shutdown().ok());
    }
    cartd_.reset();
    stepper_.reset();
    CartdInProcess::TearDown();
  }
  pb::Reply Drive() {
    pb::Request r;
    r.mutable_drive()->set_sequence(++sequence_);
    r.mutable_drive()->set_deadman(true);
    r.mutable_drive()->set_linear_m_s(0.2);
    return Ask(operator_, r);
  }
  // Drives until the wheels turn.
  void GetMoving() {
    ASSERT_TRUE(WaitFor([&] {
      (void)Drive();
      const hal::WheelSpeeds w = fakes_.drive->last();
      return w.left > 0 && w.right > 0;
    }));
  }
  // The first stop the drive received at or after `t_ns`: a quick stop or a zero-speed write.
  std::optional<testing::FakeDrive::Received> FirstStopFrom(std::int64_t t_ns) const {
    for (const testing::FakeDrive::Received& r : fakes_.drive->received()) {
      if (r.t_ns >= t_ns && (r.quick_stop || (r.command.left == 0 && r.command.right == 0)))
        return r;
    }
    return std::nullopt;
  }

  ManualClock clock_{1'000'000'000};
  std::unique_ptr<Lockstep> stepper_;
  std::uint64_t sequence_ = 0;
};

constexpr std::int64_t kMs = 1'000'000;

TEST_F(CartdLockstep, EstopEdgeToStopAtTheDriveIsWithinFiftyMilliseconds) {
  for (int trial = 0; trial < 5; ++trial) {
    ASSERT_NO_FATAL_FAILURE(GetMoving());
    // The edge lands wherever the loop happens to be; the GPIO stamps it with the clock.
    const std::int64_t edge = clock_.NowNs();
    fakes_.gpio->Set(hal::InputLine::kEstop, true);
    ASSERT_TRUE(WaitFor([&] { return FirstStopFrom(edge).has_value(); }));
    const testing::FakeDrive::Received stop = *FirstStopFrom(edge);
    const double at_drive_ms = static_cast<double>(stop.t_ns - edge) * 1e-6;
    std::printf("e-stop edge to stop at the drive: %.1f ms (deterministic time)\n", at_drive_ms);
    EXPECT_LE(stop.t_ns - edge, 50 * kMs);  // the goal
    EXPECT_TRUE(stop.quick_stop) << "the first stop is the drive's quick stop";
    // The daemon's own figure ends at the same write. It may be 0 (the loop was awake at the
    // edge and no clock time passed) and is the last trial's until the daemon records this one,
    // so wait for the figure itself rather than for a non-zero one.
    EXPECT_TRUE(WaitFor([&] {
      return std::abs(CartStatus().last_estop_latency_ms() - at_drive_ms) < 1e-6;
    })) << "the daemon reports "
        << CartStatus().last_estop_latency_ms() << " ms";
    // Release, re-arm, enable for the next trial.
    fakes_.gpio->Set(hal::InputLine::kEstop, false);
    ASSERT_TRUE(WaitFor([&] {
      return Ask(operator_, [](pb::Request* r) { r->mutable_rearm(); }).error().code() ==
             pb::ERROR_CODE_NONE;
    }));
    ASSERT_TRUE(WaitFor([&] {
      return Ask(operator_, [](pb::Request* r) { r->mutable_enable(); }).error().code() ==
             pb::ERROR_CODE_NONE;
    }));
  }
}

TEST_F(CartdLockstep, DeadmanExpiryStopsTheDriveWithin550MillisecondsOfTheLastCommand) {
  ASSERT_NO_FATAL_FAILURE(GetMoving());
  // The last command: the control loop takes it at some cycle between these two instants.
  const std::int64_t sent = clock_.NowNs();
  ASSERT_EQ(Drive().error().code(), pb::ERROR_CODE_NONE);
  const std::int64_t answered = clock_.NowNs();
  ASSERT_TRUE(WaitFor([&] {
    const hal::WheelSpeeds w = fakes_.drive->last();
    return w.left == 0 && w.right == 0;
  }));
  const auto stop = FirstStopFrom(answered);
  ASSERT_TRUE(stop.has_value());
  std::printf("deadman: last command to stop at the drive %.1f..%.1f ms (deterministic time)\n",
              static_cast<double>(stop->t_ns - answered) * 1e-6,
              static_cast<double>(stop->t_ns - sent) * 1e-6);
  EXPECT_LE(stop->t_ns - sent, 550 * kMs);      // the goal, from the earliest the command arrived
  EXPECT_GE(stop->t_ns - answered, 500 * kMs);  // not before the 0.5 s a command stays fresh
  ASSERT_TRUE(WaitFor([&] { return CartStatus().last_deadman_stop_ms() > 0; }));
  const double reported_ms = CartStatus().last_deadman_stop_ms();
  EXPECT_GE(reported_ms, static_cast<double>(stop->t_ns - answered) * 1e-6 - 1e-6);
  EXPECT_LE(reported_ms, static_cast<double>(stop->t_ns - sent) * 1e-6 + 1e-6);
}

}  // namespace
}  // namespace soi::cart::daemon
