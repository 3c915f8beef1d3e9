#include "modbus_link.hpp"

#include <modbus/modbus.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <functional>
#include <thread>

#include "soi/common/core/text.hpp"

namespace soi::cart::drive::detail {

namespace {

StatusCode CodeFor(int err) {
  switch (err) {
    case ETIMEDOUT: return StatusCode::kTimeout;
    case EMBBADCRC:
    case EMBBADDATA:
    case EMBBADEXC:
    case EMBBADSLAVE: return StatusCode::kCorrupt;
    case ECONNREFUSED:
    case ECONNRESET:
    case EPIPE:
    case EBADF:
    case ENOTCONN: return StatusCode::kUnavailable;
    default: return StatusCode::kIoError;
  }
}

bool LinkBroken(int err) {
  return err == ECONNRESET || err == EPIPE || err == EBADF || err == ENOTCONN ||
         err == ECONNREFUSED;
}

}  // namespace

void ModbusLink::Deleter::operator()(_modbus* ctx) const {
  modbus_close(ctx);
  modbus_free(ctx);
}

ModbusLink::~ModbusLink() = default;

Status ModbusLink::Open(const ModbusLinkOptions& o, std::string* warning) {
  Close();
  options_ = o;
  where_ = o.tcp ? "tcp:" + o.host + ":" + std::to_string(o.port) : o.device;
  modbus_t* raw =
      o.tcp ? modbus_new_tcp(o.host.c_str(), o.port)
            : modbus_new_rtu(o.device.c_str(), o.baud, o.parity, o.data_bits, o.stop_bits);
  if (raw == nullptr) {
    return InvalidArgument(
        where_ + ": libmodbus refused the settings: " + std::string(modbus_strerror(errno)));
  }
  std::unique_ptr<_modbus, Deleter> ctx(raw);
  if (modbus_set_slave(raw, o.slave_id) != 0) {
    return InvalidArgument(where_ + ": slave id " + std::to_string(o.slave_id) + ": " +
                           modbus_strerror(errno));
  }
  const int ms = o.response_timeout_ms;
  modbus_set_response_timeout(raw, static_cast<std::uint32_t>(ms / 1000),
                              static_cast<std::uint32_t>((ms % 1000) * 1000));
  if (modbus_connect(raw) != 0) {
    const int err = errno;
    return Status(err == ENOENT ? StatusCode::kNotFound : StatusCode::kUnavailable,
                  where_ + ": cannot open: " + modbus_strerror(err));
  }
  if (!o.tcp && o.rs485) {
    if (modbus_rtu_set_serial_mode(raw, MODBUS_RTU_RS485) != 0) {
      const int err = errno;
      // A pty or a plain UART has no RS-485 mode; the adapter may switch direction itself.
      if (err != ENOTTY) {
        return IoError(where_ + ": cannot set RS-485 mode: " + modbus_strerror(err));
      }
      if (warning) {
        *warning = where_ + ": RS-485 mode not supported by this device (ENOTTY); " +
                   "continuing in RS-232 mode";
      }
    }
  }
  ctx_ = std::move(ctx);
  return Status::Ok();
}

void ModbusLink::Close() {
  ctx_.reset();
}

void ModbusLink::Resync() {
  // Let the answer still on its way arrive, then drop it.
  std::this_thread::sleep_for(
      std::chrono::milliseconds(std::max(2, options_.response_timeout_ms / 5)));
  if (ctx_) modbus_flush(ctx_.get());
  stale_ = false;
}

void ModbusLink::DiscardStale() {
  if (stale_ && ctx_) modbus_flush(ctx_.get());
  stale_ = false;
}

void ModbusLink::Flush() {
  if (ctx_) modbus_flush(ctx_.get());
}

Status ModbusLink::Failure(const char* function, std::uint16_t address, int count,
                           std::string_view what, int err) {
  std::string regs = Hex(address, 4);
  if (count > 1) regs += ".." + Hex(static_cast<std::uint16_t>(address + count - 1), 4);
  return Status(CodeFor(err), where_ + ": slave id " + std::to_string(options_.slave_id) + ": " +
                                  function + " " + regs + " (" + std::string(what) +
                                  "): " + modbus_strerror(err));
}

void ModbusLink::Recover(int err) {
  if (!ctx_) return;
  modbus_flush(ctx_.get());
  // A reply that was only late arrives after this flush; the next transaction flushes again
  // first, or it would read that stale reply as its own (libmodbus: "Invalid data").
  stale_ = true;
  if (options_.tcp && LinkBroken(err)) {
    modbus_close(ctx_.get());
    (void)modbus_connect(ctx_.get());  // the next transaction reports if this failed
  }
}

Status ModbusLink::Transact(const std::function<bool()>& op, int retries, const char* function,
                            std::uint16_t address, int count, std::string_view what) {
  if (!ctx_) return FailedPrecondition(where_ + ": not open");
  int err = 0;
  DiscardStale();
  bool desync_retry = false;
  for (int attempt = 0; attempt <= retries + (desync_retry ? 1 : 0); ++attempt) {
    if (op()) return Status::Ok();
    err = errno;
    Recover(err);
    // A reply that does not match the request is a late answer to an earlier one (RTU has no
    // transaction ids), not a failed drive: resynchronise once, whatever the retry budget.
    desync_retry = desync_retry || err == EMBBADDATA;
    if (err == EMBBADDATA) Resync();
  }
  return Failure(function, address, count, what, err);
}

Status ModbusLink::ReadRegisters(std::uint16_t address, int count, std::uint16_t* out, int retries,
                                 std::string_view what) {
  return Transact([&] { return modbus_read_registers(ctx_.get(), address, count, out) == count; },
                  retries, "FC03 read", address, count, what);
}

Status ModbusLink::WriteRegister(std::uint16_t address, std::uint16_t value, int retries,
                                 std::string_view what) {
  return Transact([&] { return modbus_write_register(ctx_.get(), address, value) == 1; }, retries,
                  "FC06 write", address, 1, what);
}

Status ModbusLink::WriteRegisters(std::uint16_t address, int count, const std::uint16_t* values,
                                  int retries, std::string_view what) {
  return Transact(
      [&] { return modbus_write_registers(ctx_.get(), address, count, values) == count; }, retries,
      "FC16 write", address, count, what);
}

}  // namespace soi::cart::drive::detail
