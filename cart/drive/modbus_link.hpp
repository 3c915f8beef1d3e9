// A libmodbus master context (RTU or TCP) with the error reporting the drive backends need:
// every failed transaction becomes a Status naming the device, slave id, function, register
// range and libmodbus' error text. Private to cart/drive.
//
// Thread-safety: bound to one thread (libmodbus contexts are not thread-safe).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"

struct _modbus;

namespace soi::cart::drive::detail {

struct ModbusLinkOptions {
  bool tcp = false;
  std::string device;  // RTU serial device
  int baud = 115200;
  char parity = 'N';  // 'N', 'E' or 'O'
  int data_bits = 8;
  int stop_bits = 1;
  bool rs485 = false;
  std::string host;  // TCP
  int port = 502;
  int slave_id = 1;
  int response_timeout_ms = 50;
};

class ModbusLink {
 public:
  ModbusLink() = default;
  ~ModbusLink();
  ModbusLink(const ModbusLink&) = delete;
  ModbusLink& operator=(const ModbusLink&) = delete;

  // Creates the context and connects. `warning` receives a non-fatal problem (RS-485 mode
  // refused by a device that is no RS-485 adapter, e.g. a pty answering ENOTTY).
  Status Open(const ModbusLinkOptions& options, std::string* warning);
  void Close();
  bool is_open() const { return ctx_ != nullptr; }

  // One transaction each, tried 1 + retries times. `what` names the registers in messages.
  Status ReadRegisters(std::uint16_t address, int count, std::uint16_t* out, int retries,
                       std::string_view what);
  Status WriteRegister(std::uint16_t address, std::uint16_t value, int retries,
                       std::string_view what);
  Status WriteRegisters(std::uint16_t address, int count, const std::uint16_t* values, int retries,
                        std::string_view what);

  // Drops bytes already received (late answers to requests that timed out).
  void Flush();

  // "/dev/ttyUSB0" or "tcp:127.0.0.1:502".
  const std::string& where() const { return where_; }

 private:
  Status Failure(const char* function, std::uint16_t address, int count, std::string_view what,
                 int err);
  // One transaction `op` (true on success) with the retry and resynchronisation policy.
  Status Transact(const std::function<bool()>& op, int retries, const char* function,
                  std::uint16_t address, int count, std::string_view what);
  // After a failure: drops stale bytes and, when the TCP link broke, reconnects.
  void Recover(int err);
  // Before a transaction that follows a failure: drops a late reply that arrived since.
  void DiscardStale();
  // After a mismatched reply: waits briefly for the late one and drops it.
  void Resync();

  struct Deleter {
    void operator()(_modbus* ctx) const;
  };
  std::unique_ptr<_modbus, Deleter> ctx_;
  ModbusLinkOptions options_;
  std::string where_;
  bool stale_ = false;  // a failure happened; a late reply may still be on the line
};

}  // namespace soi::cart::drive::detail
