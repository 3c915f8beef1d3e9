#include <span>
#include <string_view>

#include "soi/cart/drive/zlac8015d_drive.hpp"

namespace soi::cart::drive {

Zlac8015dOptions ParseZlac8015dOptions(const config::Node& n) {
  Zlac8015dOptions o;
  if (!n.ExpectMap({"type",
                    "transport",
                    "device",
                    "baud",
                    "parity",
                    "data_bits",
                    "stop_bits",
                    "rs485",
                    "host",
                    "port",
                    "slave_id",
                    "response_timeout_ms",
                    "read_retries",
                    "write_retries",
                    "right_mirrored",
                    "status_read_period",
                    "stop_timeout_ms",
                    "wheel_diameter_m",
                    "track_width_m",
                    "counts_per_revolution",
                    "watchdog_ms",
                    "accel_ms",
                    "decel_ms",
                    "max_wheel_rad_s"})) {
    return o;
  }
  if (n.Has("type") && n.String("type") != "zlac8015d") {
    n["type"].ErrorExpected("'zlac8015d' (this section is read by the zlac8015d backend)");
  }
  o.transport = n.Enum<ModbusTransport>(
      "transport", {{"rtu", ModbusTransport::kRtu}, {"tcp", ModbusTransport::kTcp}},
      ModbusTransport::kRtu);
  const bool rtu = o.transport == ModbusTransport::kRtu;
  // Settings of the other transport are a likely mistake (a half-edited config), not noise.
  static constexpr std::string_view kTcpOnly[] = {"host", "port"};
  static constexpr std::string_view kRtuOnly[] = {"device",    "baud",      "parity",
                                                  "data_bits", "stop_bits", "rs485"};
  for (std::string_view key : rtu ? std::span<const std::string_view>(kTcpOnly)
                                  : std::span<const std::string_view>(kRtuOnly)) {
    if (n.Has(key)) {
      n[key].Error(std::string("applies to transport ") + (rtu ? "tcp" : "rtu") +
                   " only, this section has transport " + (rtu ? "rtu" : "tcp"));
    }
  }
  if (rtu) {
    o.device = n.String("device");
    o.baud = static_cast<int>(n.Integer("baud", 300, 4'000'000, o.baud));
    o.parity = n.Enum<char>("parity", {{"none", 'N'}, {"even", 'E'}, {"odd", 'O'}}, 'N');
    o.data_bits = static_cast<int>(n.Integer("data_bits", 5, 8, o.data_bits));
    o.stop_bits = static_cast<int>(n.Integer("stop_bits", 1, 2, o.stop_bits));
    o.rs485 = n.Bool("rs485", o.rs485);
  } else {
    o.host = n.String("host");
    o.port = static_cast<int>(n.Integer("port", 1, 65535, o.port));
  }
  o.slave_id = static_cast<int>(n.Integer("slave_id", 1, 247, o.slave_id));
  o.response_timeout_ms =
      static_cast<int>(n.Integer("response_timeout_ms", 1, 10'000, o.response_timeout_ms));
  o.read_retries = static_cast<int>(n.Integer("read_retries", 0, 10, o.read_retries));
  o.write_retries = static_cast<int>(n.Integer("write_retries", 0, 10, o.write_retries));
  o.right_mirrored = n.Bool("right_mirrored", o.right_mirrored);
  o.status_read_period =
      static_cast<int>(n.Integer("status_read_period", 1, 10'000, o.status_read_period));
  o.stop_timeout_ms = static_cast<int>(n.Integer("stop_timeout_ms", 0, 60'000, o.stop_timeout_ms));

  hal::MotorDriveConfig& d = o.drive;
  d.wheel_diameter_m =
      n.Number("wheel_diameter_m", config::NumberSpec::Positive("metres"), d.wheel_diameter_m);
  d.track_width_m =
      n.Number("track_width_m", config::NumberSpec::Positive("metres"), d.track_width_m);
  d.counts_per_revolution = static_cast<int>(
      n.Integer("counts_per_revolution", 1, std::int64_t{1} << 30, d.counts_per_revolution));
  d.watchdog_ms = static_cast<int>(n.Integer("watchdog_ms", 0, 32767, d.watchdog_ms));
  d.accel_ms = static_cast<int>(n.Integer("accel_ms", 0, 32767, d.accel_ms));
  d.decel_ms = static_cast<int>(n.Integer("decel_ms", 0, 32767, d.decel_ms));
  d.max_wheel_rad_s =
      n.Number("max_wheel_rad_s", config::NumberSpec::Positive("rad/s"), d.max_wheel_rad_s);
  return o;
}

}  // namespace soi::cart::drive
