// soi-cartd in-process (Cartd, its control loop, the Localizer and the capture pipeline's live
// mode) on fake devices chosen by config through the backend registry: the API's requests
// answered by the dispatcher, control authority, teleop reaching the wheels, a GPIO e-stop
// stopping them, and the intrinsics rule. Timing goals are the hil tests' (simulator time);
// here a wait only bounds how long a test may take to see a state.
#include <gtest/gtest.h>

#include <chrono>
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
           "data_dir: " + (dir_ / "data").string() + "\n" +
           "control_hz: 100\n"
           "drive: {type: fake}\n"
           "gpio: {type: fake}\n"
           "camera: " +
           camera + "\n" + "api: {socket: " + (dir_ / "api.sock").string() + "}\n" +
           "preview: {enabled: false}\n"
           "log: {level: warn}\n";
  }

  Status StartWith(const std::string& text) {
    auto config = ParseCartdConfig(text, "cart.yaml", dir_, registry_);
    if (!config.ok()) return config.status();
    auto cartd = Cartd::Create(std::move(*config), registry_);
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
