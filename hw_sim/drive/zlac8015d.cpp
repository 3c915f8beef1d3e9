#include "soi/hw_sim/zlac8015d.hpp"

#include <algorithm>
#include <cmath>

namespace soi::sim {

namespace {
constexpr double kEstopMsPerReference = 50.0;  // quick stop: 1000 rpm in 50 ms
constexpr int64_t kMaxStepNs = 1'000'000;      // integrate in steps of at most 1 ms

double RampRate(uint16_t ms) {
  return ms == 0 ? INFINITY : zlac::kRampReferenceRpm / (ms * 1e-3);
}
}  // namespace

Zlac8015d::Zlac8015d(DriveParams params) : params_(params) {
  bus_v_ = params_.battery_open_circuit_v;
}

namespace {
// The drive's register map: every address it answers, and whether it may be written.
struct RegisterInfo {
  uint16_t address;
  bool writable;
};
constexpr RegisterInfo kRegisters[] = {
    {zlac::kCommOfflineMs, true},     {zlac::kClearPosition, true},
    {zlac::kOperatingMode, true},     {zlac::kControlWord, true},
    {zlac::kAccelTimeLeft, true},     {zlac::kAccelTimeRight, true},
    {zlac::kDecelTimeLeft, true},     {zlac::kDecelTimeRight, true},
    {zlac::kTargetSpeedLeft, true},   {zlac::kTargetSpeedRight, true},
    {zlac::kBusVoltage, false},       {zlac::kMotorTemperature, false},
    {zlac::kFaultLeft, false},        {zlac::kFaultRight, false},
    {zlac::kEncoderLeftHigh, false},  {zlac::kEncoderLeftLow, false},
    {zlac::kEncoderRightHigh, false}, {zlac::kEncoderRightLow, false},
    {zlac::kActualSpeedLeft, false},  {zlac::kActualSpeedRight, false},
    {zlac::kCurrentLeft, false},      {zlac::kCurrentRight, false},
};

const RegisterInfo* FindRegister(uint16_t a) {
  for (const RegisterInfo& r : kRegisters) {
    if (r.address == a) return &r;
  }
  return nullptr;
}
}  // namespace

bool Zlac8015d::Readable(uint16_t a) {
  return FindRegister(a) != nullptr;
}

bool Zlac8015d::Writable(uint16_t a) {
  const RegisterInfo* r = FindRegister(a);
  return r && r->writable;
}

ModbusException Zlac8015d::ValidateWrite(uint16_t a, uint16_t v) const {
  using namespace zlac;
  if (!Writable(a)) return ModbusException::kIllegalDataAddress;
  const auto s = static_cast<int16_t>(v);
  switch (a) {
    case kCommOfflineMs:
      return v <= 32767 ? ModbusException::kNone : ModbusException::kIllegalDataValue;
    case kClearPosition:
      return (v >= 1 && v <= 3) ? ModbusException::kNone : ModbusException::kIllegalDataValue;
    case kOperatingMode:
      return (v >= 1 && v <= 4) ? ModbusException::kNone : ModbusException::kIllegalDataValue;
    case kControlWord:
      return (v >= kCmdEmergencyStop && v <= kCmdEnable) ? ModbusException::kNone
                                                         : ModbusException::kIllegalDataValue;
    case kAccelTimeLeft:
    case kAccelTimeRight:
    case kDecelTimeLeft:
    case kDecelTimeRight:
      return v <= kMaxRampMs ? ModbusException::kNone : ModbusException::kIllegalDataValue;
    case kTargetSpeedLeft:
    case kTargetSpeedRight:
      return std::abs(static_cast<int>(s)) <= kMaxSpeedRpm ? ModbusException::kNone
                                                           : ModbusException::kIllegalDataValue;
    default: return ModbusException::kIllegalDataAddress;
  }
}

void Zlac8015d::ApplyWrite(uint16_t a, uint16_t v) {
  using namespace zlac;
  switch (a) {
    case kCommOfflineMs: comm_offline_ms_ = v; break;
    case kClearPosition:
      if (v & 1) ch_[0].encoder = 0;
      if (v & 2) ch_[1].encoder = 0;
      break;
    case kOperatingMode: mode_ = v; break;
    case kControlWord:
      switch (v) {
        case kCmdEmergencyStop:
          estopped_ = true;
          enabled_ = false;
          break;
        case kCmdClearAlarm:
          // Clears latched faults whose cause is gone; under-voltage re-raises in Advance.
          ch_[0].fault = ch_[1].fault = 0;
          estopped_ = false;
          break;
        case kCmdDisable: enabled_ = false; break;
        case kCmdEnable:
          // An alarm or e-stop must be cleared first (as on the real drive).
          if (!estopped_ && ch_[0].fault == 0 && ch_[1].fault == 0) enabled_ = true;
          break;
        default: break;
      }
      break;
    case kAccelTimeLeft: ch_[0].accel_ms = v; break;
    case kAccelTimeRight: ch_[1].accel_ms = v; break;
    case kDecelTimeLeft: ch_[0].decel_ms = v; break;
    case kDecelTimeRight: ch_[1].decel_ms = v; break;
    case kTargetSpeedLeft: ch_[0].target_rpm = static_cast<int16_t>(v); break;
    case kTargetSpeedRight: ch_[1].target_rpm = static_cast<int16_t>(v); break;
    default: break;
  }
}

uint16_t Zlac8015d::ReadRegister(uint16_t a) const {
  using namespace zlac;
  auto s16 = [](double x) {
    return static_cast<uint16_t>(static_cast<int16_t>(std::clamp(std::lround(x), -32768L, 32767L)));
  };
  // The drive's counter is a wrapping int32; via int64 the conversion is modular, not UB.
  auto enc = [&](int i) {
    return static_cast<uint32_t>(static_cast<int64_t>(std::floor(ch_[i].encoder)));
  };
  switch (a) {
    case kCommOfflineMs: return comm_offline_ms_;
    case kClearPosition: return 0;
    case kOperatingMode: return mode_;
    case kControlWord: return estopped_ ? kCmdEmergencyStop : (enabled_ ? kCmdEnable : kCmdDisable);
    case kAccelTimeLeft: return ch_[0].accel_ms;
    case kAccelTimeRight: return ch_[1].accel_ms;
    case kDecelTimeLeft: return ch_[0].decel_ms;
    case kDecelTimeRight: return ch_[1].decel_ms;
    case kTargetSpeedLeft: return static_cast<uint16_t>(ch_[0].target_rpm);
    case kTargetSpeedRight: return static_cast<uint16_t>(ch_[1].target_rpm);
    case kBusVoltage:
      return static_cast<uint16_t>(std::clamp(std::lround(bus_v_ * 100.0), 0L, 65535L));
    case kMotorTemperature: return static_cast<uint16_t>((30 << 8) | 30);
    case kFaultLeft: return ch_[0].fault;
    case kFaultRight: return ch_[1].fault;
    case kEncoderLeftHigh: return static_cast<uint16_t>(enc(0) >> 16);
    case kEncoderLeftLow: return static_cast<uint16_t>(enc(0) & 0xFFFF);
    case kEncoderRightHigh: return static_cast<uint16_t>(enc(1) >> 16);
    case kEncoderRightLow: return static_cast<uint16_t>(enc(1) & 0xFFFF);
    case kActualSpeedLeft:
      return s16((speed_feedback_ ? (*speed_feedback_)[0] : ch_[0].actual_rpm) * 10.0);
    case kActualSpeedRight:
      return s16((speed_feedback_ ? (*speed_feedback_)[1] : ch_[1].actual_rpm) * 10.0);
    case kCurrentLeft: return s16(ch_[0].current_a * 10.0);
    case kCurrentRight: return s16(ch_[1].current_a * 10.0);
    default: return 0;
  }
}

void Zlac8015d::NoteRequest(int64_t now_ns) {
  AdvanceLocked(now_ns);
  last_request_ns_ = now_ns;
  watchdog_tripped_ = false;
}

ModbusException Zlac8015d::ReadHolding(int64_t now_ns, uint16_t address, std::span<uint16_t> out) {
  std::lock_guard lock(mu_);
  NoteRequest(now_ns);
  for (size_t i = 0; i < out.size(); ++i) {
    if (!Readable(static_cast<uint16_t>(address + i))) return ModbusException::kIllegalDataAddress;
  }
  for (size_t i = 0; i < out.size(); ++i) out[i] = ReadRegister(static_cast<uint16_t>(address + i));
  return ModbusException::kNone;
}

ModbusException Zlac8015d::WriteSingle(int64_t now_ns, uint16_t address, uint16_t value) {
  const uint16_t v[1] = {value};
  return WriteMultiple(now_ns, address, v);
}

ModbusException Zlac8015d::WriteMultiple(int64_t now_ns, uint16_t address,
                                         std::span<const uint16_t> values) {
  std::lock_guard lock(mu_);
  NoteRequest(now_ns);
  // Addresses first (exception 02 wins over 03, as the protocol orders its checks).
  for (size_t i = 0; i < values.size(); ++i) {
    if (!Writable(static_cast<uint16_t>(address + i))) return ModbusException::kIllegalDataAddress;
  }
  for (size_t i = 0; i < values.size(); ++i) {
    const ModbusException e = ValidateWrite(static_cast<uint16_t>(address + i), values[i]);
    if (e != ModbusException::kNone) return e;
  }
  const bool was_commanding = Commanding();
  for (size_t i = 0; i < values.size(); ++i)
    ApplyWrite(static_cast<uint16_t>(address + i), values[i]);
  if (was_commanding && !Commanding()) last_stop_command_ns_ = now_ns;
  return ModbusException::kNone;
}

bool Zlac8015d::Running() const {
  return enabled_ && !estopped_ && mode_ == 3 && ch_[0].fault == 0 && ch_[1].fault == 0;
}

bool Zlac8015d::Commanding() const {
  return Running() && (ch_[0].target_rpm != 0 || ch_[1].target_rpm != 0);
}

int64_t Zlac8015d::last_stop_command_ns() const {
  std::lock_guard lock(mu_);
  return last_stop_command_ns_;
}

void Zlac8015d::Advance(int64_t now_ns) {
  std::lock_guard lock(mu_);
  AdvanceLocked(now_ns);
}

void Zlac8015d::AdvanceLocked(int64_t now_ns) {
  if (!started_) {
    started_ = true;
    now_ns_ = now_ns;
    last_request_ns_ = now_ns;
    return;
  }
  while (now_ns_ < now_ns) {
    const int64_t step = std::min(kMaxStepNs, now_ns - now_ns_);
    const double dt = step * 1e-9;
    now_ns_ += step;
    // Communication watchdog: no request for comm_offline_ms_ -> both wheels ramp to stop.
    if (comm_offline_ms_ > 0 && !watchdog_tripped_ &&
        now_ns_ - last_request_ns_ >= int64_t{comm_offline_ms_} * 1'000'000) {
      watchdog_tripped_ = true;
      ch_[0].target_rpm = ch_[1].target_rpm = 0;
    }
    const bool run = Running();
    double total_current = 0;
    for (Channel& c : ch_) {
      const double goal = run ? c.target_rpm : 0.0;
      const bool speeding_up =
          std::abs(goal) > std::abs(c.actual_rpm) && (goal * c.actual_rpm >= 0.0);
      double rate = speeding_up ? RampRate(c.accel_ms) : RampRate(c.decel_ms);
      if (estopped_) rate = zlac::kRampReferenceRpm / (kEstopMsPerReference * 1e-3);
      const double before = c.actual_rpm;
      const double delta = goal - c.actual_rpm;
      const double max_step = rate * dt;
      c.actual_rpm =
          std::abs(delta) <= max_step ? goal : c.actual_rpm + std::copysign(max_step, delta);
      c.accel_rpm_s = (c.actual_rpm - before) / dt;
      c.current_a = std::min(params_.peak_current_a,
                             (enabled_ ? params_.idle_current_a : 0.0) +
                                 params_.current_per_rpm_a * std::abs(c.actual_rpm) +
                                 params_.current_per_accel_a * std::abs(c.accel_rpm_s));
      total_current += c.current_a;
      if (encoders_follow_motor_)
        c.encoder += c.actual_rpm / 60.0 * dt * params_.counts_per_revolution;
    }
    soc_ = std::max(0.0, soc_ - total_current * dt / 3600.0 / params_.battery_capacity_ah);
    const double v_oc =
        params_.battery_empty_v + (params_.battery_open_circuit_v - params_.battery_empty_v) * soc_;
    // The drive measures the bus through a filter, so a current spike does not trip it.
    const double instant_v = v_oc - params_.battery_internal_ohm * total_current;
    const double a = params_.bus_filter_s > 0 ? std::min(1.0, dt / params_.bus_filter_s) : 1.0;
    bus_v_ += a * (instant_v - bus_v_);
    if (bus_v_ < params_.under_voltage_v) {
      ch_[0].fault |= zlac::kFaultUnderVoltage;
      ch_[1].fault |= zlac::kFaultUnderVoltage;
    }
    if (ch_[0].fault || ch_[1].fault) enabled_ = false;
  }
}

WheelOutput Zlac8015d::output(Wheel w) const {
  std::lock_guard lock(mu_);
  return {ch_[static_cast<int>(w)].actual_rpm, Running()};
}

void Zlac8015d::AddWheelRevolutions(Wheel w, double revolutions) {
  std::lock_guard lock(mu_);
  ch_[static_cast<int>(w)].encoder += revolutions * params_.counts_per_revolution;
}

void Zlac8015d::SetSpeedFeedback(std::optional<std::array<double, 2>> rpm) {
  std::lock_guard lock(mu_);
  speed_feedback_ = rpm;
}

void Zlac8015d::SetEncodersFollowMotor(bool follow) {
  std::lock_guard lock(mu_);
  encoders_follow_motor_ = follow;
}

void Zlac8015d::RaiseFault(Wheel w, uint16_t bits) {
  std::lock_guard lock(mu_);
  ch_[static_cast<int>(w)].fault |= bits;
  enabled_ = false;
}

void Zlac8015d::SetBatteryStateOfCharge(double soc) {
  std::lock_guard lock(mu_);
  soc_ = std::clamp(soc, 0.0, 1.0);
}

double Zlac8015d::battery_state_of_charge() const {
  std::lock_guard lock(mu_);
  return soc_;
}

double Zlac8015d::bus_voltage() const {
  std::lock_guard lock(mu_);
  return bus_v_;
}

bool Zlac8015d::watchdog_tripped() const {
  std::lock_guard lock(mu_);
  return watchdog_tripped_;
}

}  // namespace soi::sim
