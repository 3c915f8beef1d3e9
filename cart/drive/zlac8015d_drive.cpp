#include "soi/cart/drive/zlac8015d_drive.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "modbus_link.hpp"
#include "soi/common/core/log.hpp"
#include "soi/common/core/text.hpp"

namespace soi::cart::drive {

namespace {

// The drive's holding registers (docs/modbus-drive.md). The cart keeps its own copy: it must
// not depend on the simulator.
constexpr std::uint16_t kRegWatchdog = 0x2000;
constexpr std::uint16_t kRegMode = 0x200D;  // followed by the control word 0x200E
constexpr std::uint16_t kRegControl = 0x200E;
constexpr std::uint16_t kRegAccelLeft = 0x2080;   // accel L, accel R, decel L, decel R
constexpr std::uint16_t kRegTargetLeft = 0x2088;  // target L, target R
constexpr std::uint16_t kRegBusVoltage = 0x20A1;
// faults L/R, encoder L (hi, lo), encoder R (hi, lo), speed L/R, current L/R
constexpr std::uint16_t kRegFeedback = 0x20A5;
constexpr int kFeedbackCount = 10;

constexpr std::uint16_t kModeVelocity = 3;
constexpr std::uint16_t kCmdEmergencyStop = 0x05;
constexpr std::uint16_t kCmdClearAlarm = 0x06;
constexpr std::uint16_t kCmdDisable = 0x07;
constexpr std::uint16_t kCmdEnable = 0x08;
constexpr int kMaxRpm = 3000;  // velocity-mode command range
constexpr int kMaxRegisterMs = 32767;
constexpr int kStoppedDeciRpm = 5;  // |speed| <= 0.5 rpm counts as stopped
constexpr std::int64_t kStopPollNs = 20 * kNanosPerMilli;

std::string FaultText(std::uint16_t bits) {
  static constexpr std::pair<std::uint16_t, const char*> kNames[] = {
      {0x0001, "over-voltage"}, {0x0002, "under-voltage"},   {0x0004, "over-current"},
      {0x0008, "overload"},     {0x0020, "encoder"},         {0x0040, "speed"},
      {0x0200, "Hall"},         {0x0400, "over-temperature"}};
  std::string out = Hex(bits, 4);
  std::string names;
  std::uint16_t known = 0;
  for (const auto& [bit, name] : kNames) {
    if (bits & bit) {
      names += (names.empty() ? "" : ", ") + std::string(name);
      known |= bit;
    }
  }
  if (bits & ~known) names += (names.empty() ? "" : ", ") + std::string("unknown bits");
  return names.empty() ? out : out + " (" + names + ")";
}

std::uint16_t U16(std::int16_t v) {
  return static_cast<std::uint16_t>(v);
}

}  // namespace

Zlac8015dDrive::Zlac8015dDrive(Zlac8015dOptions options, Clock& clock)
    : options_(std::move(options)), clock_(clock), link_(std::make_unique<detail::ModbusLink>()) {}

Zlac8015dDrive::~Zlac8015dDrive() {
  if (active() && link_->is_open()) {
    // Destroyed while driving: leave the wheels stopped and disabled (best effort).
    WriteZero();
    (void)link_->WriteRegister(kRegControl, kCmdDisable, 0, "control word: disable");
  }
}

std::string Zlac8015dDrive::name() const {
  const std::string where = options_.transport == ModbusTransport::kTcp
                                ? "tcp:" + options_.host + ":" + std::to_string(options_.port)
                                : options_.device;
  return "zlac8015d:" + where + "@" + std::to_string(options_.slave_id);
}

Status Zlac8015dDrive::Transact(Status s) {
  ++counters_.transactions;
  if (!s.ok()) {
    ++counters_.failures;
    Latch(s);
  }
  return s;
}

void Zlac8015dDrive::Latch(const Status& s) {
  if (latched_.ok()) {
    latched_ = s;
    // Every latched message names the device already.
    GetLogger("cart.drive")->error("fault latched, stopping both wheels: {}", s.ToString());
  }
  enabled_ = false;
  zero_pending_ = true;
  WriteZero();
}

bool Zlac8015dDrive::WriteZero() {
  if (!link_->is_open()) return false;
  // Answers to requests that timed out may have arrived since; they would pair with this one.
  link_->Flush();
  const std::uint16_t zero[2] = {0, 0};
  ++counters_.transactions;
  // No retries: the next call tries again while zero_pending_ stays set.
  const Status s = link_->WriteRegisters(kRegTargetLeft, 2, zero, 0, "target speed L/R: stop");
  if (!s.ok()) {
    ++counters_.failures;
    return false;
  }
  zero_pending_ = false;
  last_left_rpm_ = last_right_rpm_ = 0;
  return true;
}

Status Zlac8015dDrive::WriteTargets(std::int16_t left_rpm, std::int16_t right_rpm) {
  const std::uint16_t v[2] = {U16(left_rpm), U16(right_rpm)};
  SOI_RETURN_IF_ERROR(Transact(
      link_->WriteRegisters(kRegTargetLeft, 2, v, options_.write_retries, "target speed L/R")));
  last_left_rpm_ = left_rpm;
  last_right_rpm_ = right_rpm;
  return Status::Ok();
}

Status Zlac8015dDrive::OnConfigure() {
  const Zlac8015dOptions& o = options_;
  const hal::MotorDriveConfig& d = o.drive;
  auto bad = [&](const std::string& field, const std::string& expected, const std::string& got) {
    return InvalidArgument(name() + ": option " + field + ": expected " + expected + ", got " +
                           got);
  };
  if (o.slave_id < 1 || o.slave_id > 247)
    return bad("slave_id", "1..247", std::to_string(o.slave_id));
  if (o.response_timeout_ms < 1)
    return bad("response_timeout_ms", ">= 1", std::to_string(o.response_timeout_ms));
  if (o.read_retries < 0 || o.write_retries < 0)
    return bad("read_retries/write_retries", ">= 0", "a negative count");
  if (o.status_read_period < 1)
    return bad("status_read_period", ">= 1", std::to_string(o.status_read_period));
  if (!(d.wheel_diameter_m > 0))
    return bad("wheel_diameter_m", "> 0", std::to_string(d.wheel_diameter_m));
  if (!(d.track_width_m > 0)) return bad("track_width_m", "> 0", std::to_string(d.track_width_m));
  if (d.counts_per_revolution < 1)
    return bad("counts_per_revolution", ">= 1", std::to_string(d.counts_per_revolution));
  if (d.watchdog_ms < 0 || d.watchdog_ms > kMaxRegisterMs)
    return bad("watchdog_ms", "0..32767", std::to_string(d.watchdog_ms));
  if (d.accel_ms < 0 || d.accel_ms > kMaxRegisterMs)
    return bad("accel_ms", "0..32767", std::to_string(d.accel_ms));
  if (d.decel_ms < 0 || d.decel_ms > kMaxRegisterMs)
    return bad("decel_ms", "0..32767", std::to_string(d.decel_ms));
  if (!(d.max_wheel_rad_s > 0) || !std::isfinite(d.max_wheel_rad_s))
    return bad("max_wheel_rad_s", "a finite number > 0", std::to_string(d.max_wheel_rad_s));

  warnings_.clear();
  latched_ = Status::Ok();
  zero_pending_ = false;
  counters_ = {};
  detail::ModbusLinkOptions lo;
  lo.tcp = o.transport == ModbusTransport::kTcp;
  lo.device = o.device;
  lo.baud = o.baud;
  lo.parity = o.parity;
  lo.data_bits = o.data_bits;
  lo.stop_bits = o.stop_bits;
  lo.rs485 = o.rs485;
  lo.host = o.host;
  lo.port = o.port;
  lo.slave_id = o.slave_id;
  lo.response_timeout_ms = o.response_timeout_ms;
  std::string warning;
  SOI_RETURN_IF_ERROR(link_->Open(lo, &warning));
  if (!warning.empty()) {
    warnings_.push_back(warning);
    GetLogger("cart.drive")->warn("{}", warning);
  }
  // Is a drive answering at this id? Mode and control word exist on every ZLAC8015D.
  std::uint16_t mc[2] = {0, 0};
  Status s = link_->ReadRegisters(kRegMode, 2, mc, o.read_retries, "operating mode, control word");
  if (s.ok()) {
    std::uint16_t v = 0;
    s = link_->ReadRegisters(kRegBusVoltage, 1, &v, o.read_retries, "bus voltage");
    bus_voltage_ = v * 0.01;
  }
  if (!s.ok()) {
    link_->Close();
    return s.WithContext("no ZLAC8015D-class drive answering");
  }
  return Status::Ok();
}

Status Zlac8015dDrive::Bringup(bool reset_origin) {
  const hal::MotorDriveConfig& d = options_.drive;
  const int retries = options_.write_retries;
  if (d.watchdog_ms == 0) {
    const std::string w = name() +
                          ": watchdog_ms is 0: the drive's communication watchdog is "
                          "off, the wheels keep turning if the daemon dies";
    if (std::find(warnings_.begin(), warnings_.end(), w) == warnings_.end()) warnings_.push_back(w);
    GetLogger("cart.drive")->warn("{}", w);
  }
  SOI_RETURN_IF_ERROR(Transact(link_->WriteRegister(
      kRegWatchdog, static_cast<std::uint16_t>(d.watchdog_ms), retries, "communication watchdog")));
  const std::uint16_t ramps[4] = {
      static_cast<std::uint16_t>(d.accel_ms), static_cast<std::uint16_t>(d.accel_ms),
      static_cast<std::uint16_t>(d.decel_ms), static_cast<std::uint16_t>(d.decel_ms)};
  SOI_RETURN_IF_ERROR(
      Transact(link_->WriteRegisters(kRegAccelLeft, 4, ramps, retries, "accel/decel time L/R")));
  SOI_RETURN_IF_ERROR(
      Transact(link_->WriteRegister(kRegMode, kModeVelocity, retries, "operating mode: velocity")));
  SOI_RETURN_IF_ERROR(WriteTargets(0, 0));
  SOI_RETURN_IF_ERROR(Transact(
      link_->WriteRegister(kRegControl, kCmdClearAlarm, retries, "control word: clear alarm")));
  SOI_RETURN_IF_ERROR(
      Transact(link_->WriteRegister(kRegControl, kCmdEnable, retries, "control word: enable")));

  // The drive must now be enabled, in velocity mode and free of alarms.
  std::uint16_t mc[2] = {0, 0};
  SOI_RETURN_IF_ERROR(Transact(link_->ReadRegisters(kRegMode, 2, mc, options_.read_retries,
                                                    "operating mode, control word")));
  std::uint16_t r[kFeedbackCount] = {};
  SOI_RETURN_IF_ERROR(
      Transact(link_->ReadRegisters(kRegFeedback, kFeedbackCount, r, options_.read_retries,
                                    "fault bits, encoders, speeds, currents")));
  Status problem;
  if (r[0] != 0 || r[1] != 0) {
    problem = IoError(name() + ": drive alarm after clear alarm: left " + FaultText(r[0]) +
                      ", right " + FaultText(r[1]));
  } else if (mc[0] != kModeVelocity) {
    problem = IoError(name() + ": operating mode (0x200D) reads " + std::to_string(mc[0]) +
                      ", expected 3 (velocity)");
  } else if (mc[1] != kCmdEnable) {
    problem = IoError(name() + ": drive did not enable: control word (0x200E) reads " +
                      Hex(mc[1], 4) + ", expected 0x0008");
  }
  if (!problem.ok()) {
    Latch(problem);
    return problem;
  }
  enabled_ = true;
  cycles_since_status_ = 0;
  if (reset_origin) {
    left_enc_.Reset(Int32FromWords(r[2], r[3]));
    right_enc_.Reset(Int32FromWords(r[4], r[5]));
  }
  return Status::Ok();
}

Status Zlac8015dDrive::OnActivate() {
  latched_ = Status::Ok();
  zero_pending_ = false;
  return Bringup(/*reset_origin=*/true);
}

Status Zlac8015dDrive::OnDeactivate() {
  Status first = WriteTargets(0, 0);
  // Wait (bounded) for the wheels to come down their deceleration ramp before disabling:
  // the ramp time from the last target, plus a margin, at most stop_timeout_ms.
  const int peak = std::max(std::abs(int{last_left_rpm_}), std::abs(int{last_right_rpm_}));
  const std::int64_t ramp_ns = static_cast<std::int64_t>(peak / 1000.0 * options_.drive.decel_ms *
                                                         static_cast<double>(kNanosPerMilli));
  const std::int64_t wait_ns = std::min<std::int64_t>(
      ramp_ns + 500 * kNanosPerMilli, std::int64_t{options_.stop_timeout_ms} * kNanosPerMilli);
  const std::int64_t deadline = clock_.NowNs() + wait_ns;
  bool stopped = false;
  while (first.ok()) {
    std::uint16_t r[kFeedbackCount] = {};
    const Status s = Transact(link_->ReadRegisters(kRegFeedback, kFeedbackCount, r,
                                                   options_.read_retries, "speeds while stopping"));
    if (!s.ok()) {
      first = s;
      break;
    }
    if (std::abs(static_cast<std::int16_t>(r[6])) <= kStoppedDeciRpm &&
        std::abs(static_cast<std::int16_t>(r[7])) <= kStoppedDeciRpm) {
      stopped = true;
      break;
    }
    const std::int64_t now = clock_.NowNs();
    if (now >= deadline || !clock_.SleepUntil(std::min(deadline, now + kStopPollNs))) break;
  }
  if (!stopped && first.ok()) {
    GetLogger("cart.drive")
        ->warn("{}: wheels still turning after {} ms; disabling (the drive ramps them down)",
               name(), wait_ns / kNanosPerMilli);
  }
  const Status dis = Transact(link_->WriteRegister(
      kRegControl, kCmdDisable, std::max(1, options_.write_retries), "control word: disable"));
  enabled_ = false;
  return first.ok() ? dis : first;
}

Status Zlac8015dDrive::OnCleanup() {
  link_->Close();
  enabled_ = false;
  return Status::Ok();
}

Status Zlac8015dDrive::Write(const hal::WheelSpeeds& command) {
  SOI_RETURN_IF_ERROR(RequireActive("Write"));
  if (!latched_.ok()) {
    if (zero_pending_) WriteZero();
    return FailedPrecondition(name() + ": Write refused while a fault is latched (ClearFaults " +
                              "first): " + latched_.message());
  }
  if (!std::isfinite(command.left) || !std::isfinite(command.right)) {
    // A NaN from upstream stops the cart; it is the caller's bug, not the drive's fault.
    const Status stop = WriteTargets(0, 0);
    return InvalidArgument(name() + ": Write: non-finite wheel speed (left " +
                           std::to_string(command.left) + ", right " +
                           std::to_string(command.right) + " rad/s); wheels stopped" +
                           (stop.ok() ? "" : " (the stop failed: " + stop.message() + ")"));
  }
  const double max = options_.drive.max_wheel_rad_s;
  return WriteTargets(CommandRpm(command.left, max, kMaxRpm, false),
                      CommandRpm(command.right, max, kMaxRpm, options_.right_mirrored));
}

Status Zlac8015dDrive::ReadStatusRegisters() {
  std::uint16_t v = 0;
  SOI_RETURN_IF_ERROR(
      Transact(link_->ReadRegisters(kRegBusVoltage, 1, &v, options_.read_retries, "bus voltage")));
  bus_voltage_ = v * 0.01;
  std::uint16_t mc[2] = {0, 0};
  SOI_RETURN_IF_ERROR(Transact(link_->ReadRegisters(kRegMode, 2, mc, options_.read_retries,
                                                    "operating mode, control word")));
  if (latched_.ok() && mc[0] != kModeVelocity) {
    Status s = IoError(name() + ": operating mode (0x200D) reads " + std::to_string(mc[0]) +
                       ", expected 3 (velocity)");
    Latch(s);
    return s;
  }
  if (latched_.ok() && mc[1] != kCmdEnable) {
    Status s = IoError(name() + ": drive no longer enabled: control word (0x200E) reads " +
                       Hex(mc[1], 4) + ", expected 0x0008");
    Latch(s);
    return s;
  }
  return Status::Ok();
}

Status Zlac8015dDrive::Read(hal::DriveFeedback* feedback) {
  SOI_RETURN_IF_ERROR(RequireActive("Read"));
  if (zero_pending_) WriteZero();
  std::uint16_t r[kFeedbackCount] = {};
  const std::int64_t before = clock_.NowNs();
  SOI_RETURN_IF_ERROR(
      Transact(link_->ReadRegisters(kRegFeedback, kFeedbackCount, r, options_.read_retries,
                                    "fault bits, encoders, speeds, currents")));
  const std::int64_t after = clock_.NowNs();

  const bool mirrored = options_.right_mirrored;
  const int cpr = options_.drive.counts_per_revolution;
  hal::DriveFeedback fb;
  fb.stamp_ns = before + (after - before) / 2;
  fb.left_faults = r[0];
  fb.right_faults = r[1];
  fb.left_counts = left_enc_.Update(Int32FromWords(r[2], r[3]));
  fb.right_counts = right_enc_.Update(Int32FromWords(r[4], r[5]));
  fb.left_angle_rad = CountsToRadians(fb.left_counts, cpr, false);
  fb.right_angle_rad = CountsToRadians(fb.right_counts, cpr, mirrored);
  fb.speed.left = DeciRpmToRadPerSec(static_cast<std::int16_t>(r[6]), false);
  fb.speed.right = DeciRpmToRadPerSec(static_cast<std::int16_t>(r[7]), mirrored);
  fb.left_current = static_cast<std::int16_t>(r[8]) * 0.1;
  fb.right_current = static_cast<std::int16_t>(r[9]) * 0.1;

  Status result;
  if ((r[0] != 0 || r[1] != 0) && latched_.ok()) {
    result =
        IoError(name() + ": drive alarm: left " + FaultText(r[0]) + ", right " + FaultText(r[1]));
    Latch(result);
  } else if (++cycles_since_status_ >= options_.status_read_period) {
    cycles_since_status_ = 0;
    result = ReadStatusRegisters();
  }
  fb.bus_voltage = bus_voltage_;
  fb.enabled = enabled_ && latched_.ok() && r[0] == 0 && r[1] == 0;
  *feedback = fb;
  return result;
}

Status Zlac8015dDrive::EmergencyStop() {
  if (!link_->is_open()) return FailedPrecondition(name() + ": EmergencyStop while not open");
  // Retried: a repeated stop is never worse than a missed one.
  Status s = Transact(link_->WriteRegister(kRegControl, kCmdEmergencyStop,
                                           std::max(1, options_.write_retries),
                                           "control word: emergency stop"));
  Latch(s.ok() ? FailedPrecondition(name() + ": emergency stop (ClearFaults re-arms)") : s);
  return s;
}

Status Zlac8015dDrive::ClearFaults() {
  SOI_RETURN_IF_ERROR(RequireActive("ClearFaults"));
  link_->Flush();  // late answers from before must not pair with the bring-up's requests
  if (zero_pending_ && !WriteZero()) {
    return Unavailable(name() + ": ClearFaults: the drive still does not take the stop; fault " +
                       "stays latched: " + latched_.message());
  }
  const Status previous = latched_;
  latched_ = Status::Ok();
  // The full bring-up again: a drive that lost power in between is back at factory settings
  // (watchdog off).
  Status s = Bringup(/*reset_origin=*/false);
  if (s.ok() && !previous.ok()) {
    GetLogger("cart.drive")->info("{}: fault cleared: {}", name(), previous.message());
  }
  return s;
}

}  // namespace soi::cart::drive
