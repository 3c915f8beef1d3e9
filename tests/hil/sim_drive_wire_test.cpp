// The simulated drive on real wires: a libmodbus master (what the cart uses) over Modbus TCP on
// loopback and Modbus RTU on the pseudo-terminal, and mbpoll, a third-party master, as a peer.
#include <gtest/gtest.h>
#include <modbus/modbus.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "soi/hw_sim/modbus_server.hpp"
#include "temp_path.hpp"

namespace soi::sim {
namespace {

using namespace zlac;

struct ModbusDeleter {
  void operator()(modbus_t* c) const {
    modbus_close(c);
    modbus_free(c);
  }
};
using ModbusPtr = std::unique_ptr<modbus_t, ModbusDeleter>;

using hil::TempPath;

class WireTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    ASSERT_TRUE(server_.AddDrive(1, &drive_).ok());
    if (GetParam() == "tcp") {
      ASSERT_TRUE(server_.StartTcp("127.0.0.1", 0).ok());
      ctx_.reset(modbus_new_tcp("127.0.0.1", server_.tcp_port()));
    } else {
      link_ = TempPath("soi-drive-pty");
      const Status s = server_.StartRtu({link_, 115200, false});
      ASSERT_TRUE(s.ok()) << s.ToString();
      ctx_.reset(modbus_new_rtu(link_.c_str(), 115200, 'N', 8, 1));
    }
    ASSERT_TRUE(ctx_);
    modbus_set_slave(ctx_.get(), 1);
    modbus_set_response_timeout(ctx_.get(), 0, 300'000);
    ASSERT_EQ(modbus_connect(ctx_.get()), 0) << modbus_strerror(errno);
  }
  void TearDown() override {
    ctx_.reset();
    server_.Stop();
  }

  Zlac8015d drive_;
  ModbusDriveServer server_{SteadyClock::Instance()};
  ModbusPtr ctx_;
  std::string link_;
};

TEST_P(WireTest, ReadsEveryRegisterBlock) {
  uint16_t v[16];
  ASSERT_EQ(modbus_read_registers(ctx_.get(), kTargetSpeedLeft, 2, v), 2);
  ASSERT_EQ(modbus_read_registers(ctx_.get(), kBusVoltage, 1, v), 1);
  EXPECT_NEAR(v[0] / 100.0, 25.2, 0.1);
  // Faults, encoders, speeds and currents in one block (0x20A5..0x20AE).
  ASSERT_EQ(modbus_read_registers(ctx_.get(), kFaultLeft, 10, v), 10);
}

TEST_P(WireTest, WritesSingleAndMultiple) {
  ASSERT_EQ(modbus_write_register(ctx_.get(), kCommOfflineMs, 500), 1);
  const uint16_t speeds[2] = {120, static_cast<uint16_t>(int16_t{-120})};
  ASSERT_EQ(modbus_write_registers(ctx_.get(), kTargetSpeedLeft, 2, speeds), 2);
  uint16_t v[2];
  ASSERT_EQ(modbus_read_registers(ctx_.get(), kTargetSpeedLeft, 2, v), 2);
  EXPECT_EQ(static_cast<int16_t>(v[0]), 120);
  EXPECT_EQ(static_cast<int16_t>(v[1]), -120);
  ASSERT_EQ(modbus_read_registers(ctx_.get(), kCommOfflineMs, 1, v), 1);
  EXPECT_EQ(v[0], 500);
}

TEST_P(WireTest, ExceptionsOnTheWire) {
  uint16_t v[2];
  EXPECT_EQ(modbus_read_registers(ctx_.get(), 0x0000, 1, v), -1);
  EXPECT_EQ(errno, EMBXILADD);
  EXPECT_EQ(modbus_write_register(ctx_.get(), kBusVoltage, 1), -1);
  EXPECT_EQ(errno, EMBXILADD);
  EXPECT_EQ(modbus_write_register(ctx_.get(), kOperatingMode, 77), -1);
  EXPECT_EQ(errno, EMBXILVAL);
  uint8_t coils[1];
  EXPECT_EQ(modbus_read_bits(ctx_.get(), 0, 1, coils), -1);  // FC01: the drive has no coils
  EXPECT_EQ(errno, EMBXILFUN);
}

TEST_P(WireTest, DeadDriveTimesOutThenRecovers) {
  server_.SetAnswering(1, false);
  uint16_t v[1];
  EXPECT_EQ(modbus_read_registers(ctx_.get(), kBusVoltage, 1, v), -1);
  EXPECT_EQ(errno, ETIMEDOUT);
  server_.SetAnswering(1, true);
  modbus_flush(ctx_.get());
  EXPECT_EQ(modbus_read_registers(ctx_.get(), kBusVoltage, 1, v), 1);
  EXPECT_GE(server_.counters().dropped_not_answering, 1u);
}

INSTANTIATE_TEST_SUITE_P(Transports, WireTest, ::testing::Values("tcp", "rtu"));

TEST(WireRtu, CrcErrorsAreDetectedByTheMaster) {
  Zlac8015d drive;
  ModbusDriveServer server(SteadyClock::Instance());
  ASSERT_TRUE(server.AddDrive(1, &drive).ok());
  const std::string link = TempPath("soi-drive-crc");
  ASSERT_TRUE(server.StartRtu({link, 115200, false}).ok());
  server.SetCrcErrorRate(1.0, 42);
  ModbusPtr ctx(modbus_new_rtu(link.c_str(), 115200, 'N', 8, 1));
  modbus_set_slave(ctx.get(), 1);
  modbus_set_response_timeout(ctx.get(), 0, 200'000);
  ASSERT_EQ(modbus_connect(ctx.get()), 0);
  uint16_t v[16];
  int failures = 0;
  // Mixed requests, so damaged function codes and lengths of every kind reach the drive.
  for (int i = 0; i < 12; ++i) {
    const bool ok = (i % 2 == 0) ? modbus_read_registers(ctx.get(), kFaultLeft, 10, v) == 10
                                 : modbus_write_register(ctx.get(), kAccelTimeLeft, 400) == 1;
    failures += !ok;
  }
  EXPECT_EQ(failures, 12);
  EXPECT_GE(server.counters().corrupted_frames, 12u);
  // Once the line is clean again, every request is answered: no damaged frame left the bus
  // misaligned.
  server.SetCrcErrorRate(0.0, 1);
  modbus_flush(ctx.get());
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(modbus_read_registers(ctx.get(), kBusVoltage, 1, v), 1) << "request " << i;
  }
}

TEST(WireRtu, SecondDriveOnTheBusAnswersItsOwnId) {
  Zlac8015d front, rear;
  ModbusDriveServer server(SteadyClock::Instance());
  ASSERT_TRUE(server.AddDrive(1, &front).ok());
  ASSERT_TRUE(server.AddDrive(2, &rear).ok());
  const std::string link = TempPath("soi-drive-bus");
  ASSERT_TRUE(server.StartRtu({link, 115200, false}).ok());
  ModbusPtr ctx(modbus_new_rtu(link.c_str(), 115200, 'N', 8, 1));
  modbus_set_response_timeout(ctx.get(), 0, 300'000);
  ASSERT_EQ(modbus_connect(ctx.get()), 0);
  modbus_set_slave(ctx.get(), 2);
  ASSERT_EQ(modbus_write_register(ctx.get(), kAccelTimeLeft, 777), 1);
  modbus_set_slave(ctx.get(), 1);
  uint16_t v[1];
  ASSERT_EQ(modbus_read_registers(ctx.get(), kAccelTimeLeft, 1, v), 1);
  EXPECT_EQ(v[0], 500);  // drive 1 untouched
  modbus_set_slave(ctx.get(), 2);
  ASSERT_EQ(modbus_read_registers(ctx.get(), kAccelTimeLeft, 1, v), 1);
  EXPECT_EQ(v[0], 777);
}

// mbpoll is a third-party Modbus master (Debian package mbpoll). -0: PDU (zero-based)
// addressing, -1: poll once.
std::string RunCommand(const std::string& cmd, int* status) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return out;
  std::array<char, 256> buf{};
  while (fgets(buf.data(), buf.size(), p)) out += buf.data();
  *status = pclose(p);
  return out;
}

class MbpollPeer : public WireTest {
 protected:
  std::string Target() const {
    return GetParam() == "tcp" ? "-m tcp -p " + std::to_string(server_.tcp_port()) + " 127.0.0.1"
                               : "-m rtu -b 115200 -P none " + link_;
  }
};

TEST_P(MbpollPeer, ReadsAndWritesTheDrive) {
  if (std::system("command -v mbpoll > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "mbpoll is not installed (scripts/debian-packages.txt lists it)";
  }
  ctx_.reset();  // one master on the pty at a time
  int st = 0;
  // Write both target speeds in one FC16, then read them back. mbpoll's -t 4 is unsigned
  // 16-bit, so -150 rpm goes as its two's complement 65386.
  std::string out = RunCommand("mbpoll -0 -1 -a 1 -t 4 -r " + std::to_string(kTargetSpeedLeft) +
                                   " " + Target() + " 150 65386",
                               &st);
  ASSERT_EQ(st, 0) << out;
  out = RunCommand(
      "mbpoll -0 -1 -a 1 -t 4 -c 2 -r " + std::to_string(kTargetSpeedLeft) + " " + Target(), &st);
  ASSERT_EQ(st, 0) << out;
  EXPECT_NE(out.find("[8328]: \t150"), std::string::npos) << out;
  EXPECT_NE(out.find("[8329]: \t65386"), std::string::npos) << out;
  EXPECT_EQ(static_cast<int16_t>(drive_.output(Wheel::kRight).speed_rpm), 0);  // not enabled
  uint16_t raw = 0;
  ASSERT_EQ(drive_.ReadHolding(0, kTargetSpeedRight, std::span<uint16_t>(&raw, 1)),
            ModbusException::kNone);
  EXPECT_EQ(static_cast<int16_t>(raw), -150);
  // An address the drive lacks: mbpoll reports the exception.
  out = RunCommand("mbpoll -0 -1 -a 1 -t 4 -r 1 " + Target(), &st);
  EXPECT_NE(out.find("Illegal data address"), std::string::npos) << out;
}

INSTANTIATE_TEST_SUITE_P(Transports, MbpollPeer, ::testing::Values("tcp", "rtu"));

}  // namespace
}  // namespace soi::sim
