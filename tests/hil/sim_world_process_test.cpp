// soi-sim as a process: a libmodbus master drives it over TCP and the pty while a control client
// steps lockstep time, reads the true pose, injects faults and watches them take effect; signals
// end it cleanly, power loss does not.
#include <gtest/gtest.h>
#include <modbus/modbus.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "sim_process.hpp"
#include "soi/hw_sim/sim_client.hpp"

namespace soi::sim {
namespace {

namespace pb = ::soi::v1::sim;
constexpr std::int64_t kMs = 1'000'000;

// Register addresses (docs/modbus-drive.md).
constexpr int kMode = 0x200D, kControl = 0x200E, kAccelLeft = 0x2080, kTargetLeft = 0x2088,
              kBusVoltage = 0x20A1, kEncoderLeft = 0x20A7;

using hil::SimProcess;
using hil::TempPath;

struct ModbusDeleter {
  void operator()(modbus_t* c) const {
    modbus_close(c);
    modbus_free(c);
  }
};
using ModbusPtr = std::unique_ptr<modbus_t, ModbusDeleter>;

ModbusPtr Connect(modbus_t* raw) {
  ModbusPtr ctx(raw);
  EXPECT_TRUE(ctx);
  modbus_set_slave(ctx.get(), 1);
  modbus_set_response_timeout(ctx.get(), 0, 300'000);
  EXPECT_EQ(modbus_connect(ctx.get()), 0) << modbus_strerror(errno);
  return ctx;
}

// Velocity mode, instant ramps, enabled, then the given speeds.
void EnableAndDrive(modbus_t* m, int left, int right) {
  ASSERT_EQ(modbus_write_register(m, kMode, 3), 1);
  const uint16_t ramps[4] = {0, 0, 0, 0};
  ASSERT_EQ(modbus_write_registers(m, kAccelLeft, 4, ramps), 4);
  ASSERT_EQ(modbus_write_register(m, kControl, 0x08), 1);
  const uint16_t v[2] = {static_cast<uint16_t>(static_cast<int16_t>(left)),
                         static_cast<uint16_t>(static_cast<int16_t>(right))};
  ASSERT_EQ(modbus_write_registers(m, kTargetLeft, 2, v), 2);
}

std::unique_ptr<SimClient> Client(const std::string& sock) {
  auto c = SimClient::Connect(sock, "sim_world_process_test");
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? std::move(c).value() : nullptr;
}

// soi-sim in lockstep on gallery, with a control client and a Modbus master on the transport
// the parameter names ("tcp" or "rtu").
class SimProcessTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    ASSERT_TRUE(sim.WaitReady());
    client = Client(sock);
    ASSERT_TRUE(client);
    m = GetParam() == "tcp" ? Connect(modbus_new_tcp("127.0.0.1", sim.tcp_port()))
                            : Connect(modbus_new_rtu(pty.c_str(), 115200, 'N', 8, 1));
  }
  const std::string sock = TempPath("soi-sim-ctl"), pty = TempPath("soi-sim-pty");
  SimProcess sim{{"--scene", "gallery", "--lockstep", "--control", sock, "--modbus-pty", pty,
                  "--modbus-tcp", "127.0.0.1:0"}};
  std::unique_ptr<SimClient> client;
  ModbusPtr m;
};

TEST_P(SimProcessTest, LockstepModbusMovesTheTruePose) {
  EXPECT_TRUE(client->hello().lockstep);
  EXPECT_EQ(client->hello().scene_name, "gallery");
  auto start = client->TruthNow();
  ASSERT_TRUE(start.ok());
  EnableAndDrive(m.get(), 60, -60);
  auto t0 = client->Now();
  ASSERT_TRUE(t0.ok());
  // Lockstep: real time passing moves nothing.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(client->Now().value(), *t0);
  auto reached = client->StepBy(1000 * kMs);
  ASSERT_TRUE(reached.ok()) << reached.status().ToString();
  EXPECT_EQ(*reached, *t0 + 1000 * kMs);
  auto end = client->TruthNow();
  ASSERT_TRUE(end.ok());
  const double moved = std::hypot(end->cart.x - start->cart.x, end->cart.y - start->cart.y);
  EXPECT_NEAR(moved, std::numbers::pi * 0.165, 1e-6);
  EXPECT_NEAR(end->cart.theta, start->cart.theta, 1e-9);
  auto mid = client->TruthAt(*t0 + 500 * kMs);
  ASSERT_TRUE(mid.ok());
  EXPECT_NEAR(std::hypot(mid->cart.x - start->cart.x, mid->cart.y - start->cart.y), moved / 2,
              1e-6);
  uint16_t enc[2];
  ASSERT_EQ(modbus_read_registers(m.get(), kEncoderLeft, 2, enc), 2);
  EXPECT_NEAR(static_cast<int32_t>(static_cast<uint32_t>(enc[0]) << 16 | enc[1]), 4096, 1);
}

TEST_P(SimProcessTest, InjectedFaultsShowOnTheWireAndTheSocket) {
  uint16_t v[1];
  ASSERT_TRUE(client->StepBy(200 * kMs).ok());
  ASSERT_EQ(modbus_read_registers(m.get(), kBusVoltage, 1, v), 1);
  const double full = v[0] / 100.0;

  // A dead drive times out; back on, it answers.
  ASSERT_TRUE(client->InjectFault("failure drive off").ok());
  EXPECT_EQ(modbus_read_registers(m.get(), kBusVoltage, 1, v), -1);
  EXPECT_EQ(errno, ETIMEDOUT);
  ASSERT_TRUE(client->InjectFault("failure drive on").ok());
  modbus_flush(m.get());
  ASSERT_EQ(modbus_read_registers(m.get(), kBusVoltage, 1, v), 1);

  // Battery low shows in 0x20A1 once time has passed the bus filter.
  ASSERT_TRUE(client->InjectFault("failure battery low 0.1").ok());
  ASSERT_TRUE(client->StepBy(300 * kMs).ok());
  ASSERT_EQ(modbus_read_registers(m.get(), kBusVoltage, 1, v), 1);
  EXPECT_LT(v[0] / 100.0, full - 4.0);

  // An e-stop press arrives as an event, stamped with simulator time, before the step reply.
  ASSERT_TRUE(client->SubscribeGpio().ok());
  ASSERT_TRUE(client->InjectFault("failure estop press at 0.7").ok());
  ASSERT_TRUE(client->StepTo(800 * kMs).ok());
  auto events = client->TakeEvents(std::chrono::milliseconds(0));
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 1u);
  EXPECT_EQ((*events)[0].gpio().line(), pb::INPUT_LINE_ESTOP);
  EXPECT_TRUE((*events)[0].gpio().active());
  EXPECT_EQ((*events)[0].gpio().stamp_ns(), 700 * kMs);
  auto gpio = client->GetGpio();
  ASSERT_TRUE(gpio.ok());
  EXPECT_TRUE(gpio->inputs(0));

  // Disk full is a flag the cart's disk watch reads.
  EXPECT_FALSE(client->DiskFull().value());
  ASSERT_TRUE(client->InjectFault("failure disk full").ok());
  EXPECT_TRUE(client->DiskFull().value());

  // Bad fault text: an error naming the word, and the simulator keeps serving.
  const Status bad = client->InjectFault("failure drive crc 2");
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("word 4"), std::string::npos) << bad.message();
  EXPECT_TRUE(client->Now().ok());
}

INSTANTIATE_TEST_SUITE_P(Transports, SimProcessTest, ::testing::Values("tcp", "rtu"));

TEST(SimProcess, CrcErrorsAndLatencyOnTheWire) {
  const std::string pty = TempPath("soi-sim-pty"), sock = TempPath("soi-sim-ctl");
  SimProcess sim({"--scene", "gallery", "--modbus-pty", pty, "--modbus-tcp", "127.0.0.1:0",
                  "--control", sock, "--fault", "failure drive crc 1"});
  ASSERT_TRUE(sim.WaitReady());
  ModbusPtr m = Connect(modbus_new_rtu(pty.c_str(), 115200, 'N', 8, 1));
  uint16_t v[1];
  int failures = 0;
  for (int i = 0; i < 3; ++i) failures += modbus_read_registers(m.get(), kBusVoltage, 1, v) < 0;
  EXPECT_EQ(failures, 3);
  auto client = Client(sock);
  ASSERT_TRUE(client);
  ASSERT_TRUE(client->InjectFault("failure drive crc 0").ok());
  // A clean line again: the pty answers (no damaged frame left the bus misaligned).
  modbus_flush(m.get());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(modbus_read_registers(m.get(), kBusVoltage, 1, v), 1) << modbus_strerror(errno);
  }
  ASSERT_TRUE(client->InjectFault("failure drive latency 150").ok());
  ModbusPtr tcp = Connect(modbus_new_tcp("127.0.0.1", sim.tcp_port()));
  modbus_set_response_timeout(tcp.get(), 1, 0);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(modbus_read_registers(tcp.get(), kBusVoltage, 1, v), 1) << modbus_strerror(errno);
  // A lower bound only: the answer waited at least the injected latency.
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(150));
  // Stepping is for lockstep runs only.
  EXPECT_EQ(client->StepBy(kMs).status().code(), StatusCode::kFailedPrecondition);
}

TEST(SimProcess, MalformedAndOversizedPacketsGetErrorsAndServingGoesOn) {
  const std::string sock = TempPath("soi-sim-ctl");
  SimProcess sim({"--scene", "gallery", "--lockstep", "--control", sock});
  ASSERT_TRUE(sim.WaitReady());
  auto client = Client(sock);
  ASSERT_TRUE(client);
  auto r = client->CallRaw(std::string("\xff\xff\xff\xff garbage", 12));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->error().code(), pb::ERROR_CODE_MALFORMED);
  r = client->CallRaw(std::string(std::size_t{200} * 1024, '\x08'));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->error().code(), pb::ERROR_CODE_TOO_LARGE);
  pb::ClientMessage hello;
  hello.mutable_hello()->set_protocol_version(static_cast<pb::ProtocolVersion>(99));
  auto h = client->Call(hello);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h->error().code(), pb::ERROR_CODE_UNSUPPORTED);
  EXPECT_EQ(client->Now().value(), 0);
}

TEST(SimProcess, RenderAtReturnsAnImageOfTheScene) {
  const std::string sock = TempPath("soi-sim-ctl");
  SimProcess sim({"--scene", "gallery", "--lockstep", "--control", sock});
  ASSERT_TRUE(sim.WaitReady());
  auto client = Client(sock);
  ASSERT_TRUE(client);
  camera::CameraSpec spec;
  spec.model = "pinhole_radtan";
  spec.width = 64;
  spec.height = 48;
  spec.parameters = {{"fx", 40}, {"fy", 40}, {"cx", 31.5}, {"cy", 23.5}};
  auto truth = client->TruthNow();
  ASSERT_TRUE(truth.ok());
  // A pinhole looking along the cart's heading (camera z forward, y down).
  const geom::Mat3d R_cart_cam = (geom::Mat3d() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
  const geom::SE3d pose =
      geom::LiftToSE3(truth->cart, 1.2) * geom::SE3d(R_cart_cam, geom::Vec3d::Zero());
  auto img = client->RenderAt(spec, pose);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_EQ(img->width(), 64);
  EXPECT_EQ(img->height(), 48);
  double sum = 0;
  for (int y = 0; y < img->height(); ++y)
    for (int x = 0; x < img->width() * 3; ++x) sum += img->row(y)[x];
  EXPECT_GT(sum / (64 * 48 * 3), 5.0);  // lit walls, not a black frame
  spec.model = "no_such_model";
  EXPECT_FALSE(client->RenderAt(spec, pose).ok());
}

TEST(SimProcess, SigtermExitsCleanlyRemovingLinkAndSocket) {
  const std::string sock = TempPath("soi-sim-ctl"), pty = TempPath("soi-sim-pty");
  const std::string log = TempPath("soi-sim-truth") + ".csv";
  SimProcess sim(
      {"--scene", "gallery", "--control", sock, "--modbus-pty", pty, "--truth-log", log});
  ASSERT_TRUE(sim.WaitReady());
  EXPECT_TRUE(std::filesystem::exists(sock));
  EXPECT_TRUE(std::filesystem::is_symlink(pty));
  {
    auto client = Client(sock);
    ASSERT_TRUE(client);
    EXPECT_FALSE(client->hello().lockstep);
    // Real time moves on its own.
    const std::int64_t a = client->Now().value();
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    EXPECT_GT(client->Now().value(), a);
  }
  // A second simulator on the same socket is refused.
  SimProcess second({"--scene", "gallery", "--control", sock});
  const int second_status = second.Wait();
  EXPECT_TRUE(WIFEXITED(second_status));
  EXPECT_EQ(WEXITSTATUS(second_status), 2);

  ASSERT_EQ(kill(sim.pid(), SIGTERM), 0);
  const int status = sim.Wait();
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_FALSE(std::filesystem::exists(sock));
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(pty)));
  std::ifstream in(log);
  std::string header, row;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t_s,x,y,theta", 0), 0u);
  EXPECT_TRUE(static_cast<bool>(std::getline(in, row)));
  std::filesystem::remove(log);
}

TEST(SimProcess, PowerLossKillsTheRegisteredCartAndTheSimulator) {
  const std::string sock = TempPath("soi-sim-ctl");
  SimProcess sim({"--scene", "gallery", "--lockstep", "--control", sock});
  ASSERT_TRUE(sim.WaitReady());
  const pid_t cart = fork();
  if (cart == 0) {
    for (;;) pause();
  }
  auto client = Client(sock);
  ASSERT_TRUE(client);
  ASSERT_TRUE(client->RegisterCart(cart).ok());
  EXPECT_EQ(client->RegisterCart(-3).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(client->InjectFault("failure power loss at 0.5").ok());
  // The step never completes: the simulator is gone.
  EXPECT_FALSE(client->StepTo(1000 * kMs).ok());
  int cart_status = 0;
  waitpid(cart, &cart_status, 0);
  EXPECT_TRUE(WIFSIGNALED(cart_status));
  EXPECT_EQ(WTERMSIG(cart_status), SIGKILL);
  const int status = sim.Wait();
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGKILL);
}

TEST(SimProcess, BadArgumentsAreClearErrors) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--scene", "no_such_scene"},
        std::vector<std::string>{"--scene", "gallery", "--fault", "failure wheels wobble"},
        std::vector<std::string>{"--scene", "gallery", "--start", "1,2"},
        std::vector<std::string>{"--scene", "gallery", "--modbus-tcp", "127.0.0.1:99999"}}) {
    SimProcess sim(args);
    EXPECT_FALSE(sim.WaitReady());
    const int status = sim.Wait();
    EXPECT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 2) << args.back();
  }
}

TEST(SimProcess, TwoDrivesOnTheBusAnswerAtTheirIdsAndFailApart) {
  const std::string sock = TempPath("soi-sim-ctl"), pty = TempPath("soi-sim-pty");
  SimProcess sim({"--scene", "gallery", "--lockstep", "--control", sock, "--modbus-pty", pty,
                  "--modbus-tcp", "127.0.0.1:0", "--drive-ids", "1,2"});
  ASSERT_TRUE(sim.WaitReady());
  auto client = Client(sock);
  ASSERT_TRUE(client);
  EXPECT_EQ(client->hello().drive_slave_id, 1);
  EXPECT_EQ(client->hello().drive_slave_ids, (std::vector<int>{1, 2}));
  ModbusPtr tcp = Connect(modbus_new_tcp("127.0.0.1", sim.tcp_port()));
  ModbusPtr rtu = Connect(modbus_new_rtu(pty.c_str(), 115200, 'N', 8, 1));
  for (modbus_t* m : {tcp.get(), rtu.get()}) {
    uint16_t v[1];
    for (int id : {1, 2}) {
      modbus_set_slave(m, id);
      EXPECT_EQ(modbus_read_registers(m, kBusVoltage, 1, v), 1)
          << "id " << id << ": " << modbus_strerror(errno);
    }
    // Each drive keeps its own registers: a mode written at id 2 is not id 1's.
    modbus_set_slave(m, 2);
    ASSERT_EQ(modbus_write_register(m, kMode, 1), 1);
    EXPECT_EQ(modbus_read_registers(m, kMode, 1, v), 1);
    EXPECT_EQ(v[0], 1);
    modbus_set_slave(m, 1);
    EXPECT_EQ(modbus_read_registers(m, kMode, 1, v), 1);
    EXPECT_EQ(v[0], 3);
    modbus_set_slave(m, 2);
    ASSERT_EQ(modbus_write_register(m, kMode, 3), 1);
  }
  // A dead spare: id 2 times out, id 1 goes on answering; and back.
  ASSERT_TRUE(client->InjectFault("failure drive dead id 2").ok());
  EXPECT_EQ(client->InjectFault("failure drive off id 3").code(), StatusCode::kNotFound);
  for (modbus_t* m : {tcp.get(), rtu.get()}) {
    uint16_t v[1];
    modbus_set_slave(m, 2);
    EXPECT_EQ(modbus_read_registers(m, kBusVoltage, 1, v), -1);
    EXPECT_EQ(errno, ETIMEDOUT);
    modbus_flush(m);
    modbus_set_slave(m, 1);
    EXPECT_EQ(modbus_read_registers(m, kBusVoltage, 1, v), 1) << modbus_strerror(errno);
  }
  ASSERT_TRUE(client->InjectFault("failure drive on id 2").ok());
  uint16_t v[1];
  modbus_set_slave(tcp.get(), 2);
  EXPECT_EQ(modbus_read_registers(tcp.get(), kBusVoltage, 1, v), 1) << modbus_strerror(errno);
}

}  // namespace
}  // namespace soi::sim
