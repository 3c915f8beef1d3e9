#include "soi/hw_sim/fault_command.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <vector>

#include "soi/hw_sim/zlac8015d.hpp"

namespace soi::sim {

namespace {

struct FaultBitName {
  std::string_view name;
  std::uint16_t bits;
};
constexpr FaultBitName kFaultBitNames[] = {
    {"over_voltage", zlac::kFaultOverVoltage},
    {"under_voltage", zlac::kFaultUnderVoltage},
    {"over_current", zlac::kFaultOverCurrent},
    {"overload", zlac::kFaultOverload},
    {"encoder", zlac::kFaultEncoder},
    {"speed", zlac::kFaultSpeed},
    {"hall", zlac::kFaultHall},
    {"over_temperature", zlac::kFaultOverTemperature},
};

class Words {
 public:
  explicit Words(std::string_view line) : line_(line) {
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      if (j > i) words_.push_back(line.substr(i, j - i));
      i = j;
    }
  }
  size_t size() const { return words_.size(); }
  // Word n (from 0), empty when past the end.
  std::string_view at(size_t n) const { return n < words_.size() ? words_[n] : std::string_view(); }

  Status Expected(size_t n, std::string_view what) const {
    std::string got = n < words_.size()
                          ? "word " + std::to_string(n + 1) + " '" + std::string(words_[n]) + "'"
                          : "end of line after word " + std::to_string(n);
    return ParseError("'" + std::string(line_) + "': " + got + ": expected " + std::string(what));
  }

  Result<double> Number(size_t n, double lo, double hi, std::string_view what) const {
    const std::string_view w = at(n);
    double v = 0;
    const auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
    if (w.empty() || ec != std::errc() || p != w.data() + w.size() || !std::isfinite(v) || v < lo ||
        v > hi) {
      return Expected(n, what);
    }
    return v;
  }

 private:
  std::string_view line_;
  std::vector<std::string_view> words_;
};

// Number formatting that parses back exactly (shortest round-trip form).
std::string Num(double v) {
  char buf[32];
  const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, p) : std::string("nan");
}

}  // namespace

std::string_view FaultKindName(FaultKind k) {
  switch (k) {
    case FaultKind::kDriveOff: return "drive off";
    case FaultKind::kDriveOn: return "drive on";
    case FaultKind::kDriveCrc: return "drive crc";
    case FaultKind::kDriveWrong: return "drive wrong";
    case FaultKind::kDriveLatency: return "drive latency";
    case FaultKind::kDriveFaultBits: return "drive fault";
    case FaultKind::kWheelSlip: return "wheels slip";
    case FaultKind::kCameraStall: return "camera stall";
    case FaultKind::kCameraDrop: return "camera drop";
    case FaultKind::kCameraBlack: return "camera black";
    case FaultKind::kCameraGarbage: return "camera garbage";
    case FaultKind::kCameraOk: return "camera ok";
    case FaultKind::kEstopPress: return "estop press";
    case FaultKind::kEstopRelease: return "estop release";
    case FaultKind::kBumperHit: return "bumper hit";
    case FaultKind::kBumperRelease: return "bumper release";
    case FaultKind::kGpioLost: return "gpio lost";
    case FaultKind::kGpioOk: return "gpio ok";
    case FaultKind::kBatteryLow: return "battery low";
    case FaultKind::kDiskFull: return "disk full";
    case FaultKind::kPowerLoss: return "power loss";
  }
  return "?";
}

Result<FaultCommand> ParseFaultCommand(std::string_view line) {
  Words w(line);
  FaultCommand c;
  size_t end = w.size();
  // Trailing "at T".
  if (end >= 2 && w.at(end - 2) == "at") {
    SOI_ASSIGN_OR_RETURN(double t, w.Number(end - 1, 0.0, 1e9, "a time in seconds >= 0"));
    c.at_s = t;
    end -= 2;
  }
  if (w.at(0) != "failure") return w.Expected(0, "'failure'");
  const std::string_view comp = w.at(1), type = w.at(2);
  size_t next = 3;  // first word after the type
  auto number = [&](double lo, double hi, std::string_view what) -> Result<double> {
    if (next >= end) return w.Expected(end, what);
    return w.Number(next++, lo, hi, what);
  };
  // Optional trailing "id N": which drive on the bus.
  auto drive_id = [&]() -> Status {
    if (next >= end) return Status::Ok();
    if (w.at(next) != "id") return w.Expected(next, "'id' or the end of the command");
    ++next;
    SOI_ASSIGN_OR_RETURN(double id, number(1, 247, "a slave id 1..247"));
    if (id != std::floor(id)) return w.Expected(next - 1, "a slave id 1..247");
    c.drive_id = static_cast<int>(id);
    return Status::Ok();
  };
  if (comp == "drive") {
    // "dead" reads as "off": the drive stops answering.
    if (type == "off" || type == "on" || type == "dead") {
      c.kind = type == "on" ? FaultKind::kDriveOn : FaultKind::kDriveOff;
      SOI_RETURN_IF_ERROR(drive_id());
    } else if (type == "crc" || type == "wrong") {
      c.kind = type == "crc" ? FaultKind::kDriveCrc : FaultKind::kDriveWrong;
      SOI_ASSIGN_OR_RETURN(c.value, number(0, 1, "a rate in [0, 1]"));
    } else if (type == "latency") {
      c.kind = FaultKind::kDriveLatency;
      SOI_ASSIGN_OR_RETURN(c.value, number(0, 60000, "a latency in ms, 0..60000"));
    } else if (type == "fault") {
      c.kind = FaultKind::kDriveFaultBits;
      const std::string_view side = w.at(next);
      if (side == "left" || side == "both") c.left = true;
      if (side == "right" || side == "both") c.right = true;
      if (!c.left && !c.right) return w.Expected(next, "left, right or both");
      ++next;
      const std::string_view bits = w.at(next);
      for (const auto& fb : kFaultBitNames) {
        if (bits == fb.name) c.fault_bits = fb.bits;
      }
      if (c.fault_bits == 0) {
        SOI_ASSIGN_OR_RETURN(double b, number(1, 65535, "fault bits 1..65535 or a fault name"));
        if (b != std::floor(b)) return w.Expected(next - 1, "fault bits 1..65535 or a fault name");
        c.fault_bits = static_cast<std::uint16_t>(b);
      } else {
        ++next;
      }
      SOI_RETURN_IF_ERROR(drive_id());
    } else {
      return w.Expected(2, "off, on, dead, crc, wrong, latency or fault");
    }
  } else if (comp == "wheels") {
    if (type != "slip") return w.Expected(2, "slip");
    c.kind = FaultKind::kWheelSlip;
    SOI_ASSIGN_OR_RETURN(c.value, number(0, 1, "a slip fraction in [0, 1]"));
    SOI_ASSIGN_OR_RETURN(c.duration_s, number(0, 1e6, "a duration in seconds"));
  } else if (comp == "camera") {
    if (type == "stall") {
      c.kind = FaultKind::kCameraStall;
      SOI_ASSIGN_OR_RETURN(c.value, number(0, 1e6, "a duration in seconds"));
    } else if (type == "drop" || type == "black" || type == "garbage") {
      c.kind = type == "drop"    ? FaultKind::kCameraDrop
               : type == "black" ? FaultKind::kCameraBlack
                                 : FaultKind::kCameraGarbage;
      SOI_ASSIGN_OR_RETURN(c.value, number(0, 1, "a rate in [0, 1]"));
    } else if (type == "ok") {
      c.kind = FaultKind::kCameraOk;
    } else {
      return w.Expected(2, "stall, drop, black, garbage or ok");
    }
  } else if (comp == "estop") {
    if (type == "press") {
      c.kind = FaultKind::kEstopPress;
    } else if (type == "release") {
      c.kind = FaultKind::kEstopRelease;
    } else {
      return w.Expected(2, "press or release");
    }
  } else if (comp == "bumper") {
    if (type != "front" && type != "rear") return w.Expected(2, "front or rear");
    c.front = type == "front";
    const std::string_view action = w.at(next);
    if (action == "hit") {
      c.kind = FaultKind::kBumperHit;
    } else if (action == "release") {
      c.kind = FaultKind::kBumperRelease;
    } else {
      return w.Expected(next, "hit or release");
    }
    ++next;
  } else if (comp == "gpio") {
    if (type == "lost") {
      c.kind = FaultKind::kGpioLost;
    } else if (type == "ok") {
      c.kind = FaultKind::kGpioOk;
    } else {
      return w.Expected(2, "lost or ok");
    }
  } else if (comp == "battery") {
    if (type != "low") return w.Expected(2, "low");
    c.kind = FaultKind::kBatteryLow;
    c.value = 0.05;
    if (next < end) {
      SOI_ASSIGN_OR_RETURN(c.value, number(0, 1, "a state of charge in [0, 1]"));
    }
  } else if (comp == "disk") {
    if (type != "full") return w.Expected(2, "full");
    c.kind = FaultKind::kDiskFull;
  } else if (comp == "power") {
    if (type != "loss") return w.Expected(2, "loss");
    c.kind = FaultKind::kPowerLoss;
  } else {
    return w.Expected(
        1, "a component: drive, wheels, camera, estop, bumper, gpio, battery, disk, power");
  }
  if (next < end) return w.Expected(next, "the end of the command (or 'at T')");
  return c;
}

std::string FaultCommand::ToString() const {
  std::ostringstream s;
  s << "failure ";
  switch (kind) {
    case FaultKind::kDriveOff:
    case FaultKind::kDriveOn:
      s << FaultKindName(kind);
      if (drive_id) s << " id " << *drive_id;
      break;
    case FaultKind::kDriveCrc: s << "drive crc " << Num(value); break;
    case FaultKind::kDriveWrong: s << "drive wrong " << Num(value); break;
    case FaultKind::kDriveLatency: s << "drive latency " << Num(value); break;
    case FaultKind::kDriveFaultBits:
      s << "drive fault "
        << (left && right ? "both"
            : left        ? "left"
                          : "right")
        << " " << fault_bits;
      if (drive_id) s << " id " << *drive_id;
      break;
    case FaultKind::kWheelSlip: s << "wheels slip " << Num(value) << " " << Num(duration_s); break;
    case FaultKind::kCameraStall: s << "camera stall " << Num(value); break;
    case FaultKind::kCameraDrop: s << "camera drop " << Num(value); break;
    case FaultKind::kCameraBlack: s << "camera black " << Num(value); break;
    case FaultKind::kCameraGarbage: s << "camera garbage " << Num(value); break;
    case FaultKind::kBumperHit: s << "bumper " << (front ? "front" : "rear") << " hit"; break;
    case FaultKind::kBumperRelease:
      s << "bumper " << (front ? "front" : "rear") << " release";
      break;
    case FaultKind::kBatteryLow: s << "battery low " << Num(value); break;
    default: s << FaultKindName(kind); break;
  }
  if (at_s) s << " at " << Num(*at_s);
  return s.str();
}

}  // namespace soi::sim
