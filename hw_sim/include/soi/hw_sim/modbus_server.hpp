// Puts simulated drives on real wires: Modbus RTU over a pseudo-terminal (a stable symlink that
// a client opens like /dev/ttyUSB0) and Modbus TCP on loopback. Requests are decoded and
// answered by libmodbus, the same library the cart's client uses, so framing, CRCs and
// exception responses are the protocol's own.
//
// RTU layout: the client's pty <-> a bus relay thread <-> one pty per drive, each served by a
// libmodbus RTU server bound to that drive's slave id. The relay is the RS-485 bus: it routes
// each request frame by slave id (a frame for an absent or dead drive gets no answer, as on a
// real bus), paces bytes at the configured baud rate when wire timing is on, and injects CRC
// errors at a rate.
//
// Thread-safe: fault setters may be called from any thread while serving.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/hw_sim/zlac8015d.hpp"

namespace soi::sim {

struct RtuOptions {
  std::string link_path;  // symlink created to the client's pty (replaced if it exists)
  int baud = 115200;
  bool wire_timing = false;  // pace bytes at `baud` (10 bits a byte, 8N1)
};

class ModbusDriveServer {
 public:
  // Every request is stamped with `clock`'s time (the drive's watchdog runs on it): the
  // simulator's clock, which may be a lockstep ManualClock. It must outlive the server.
  explicit ModbusDriveServer(const Clock& clock);
  ~ModbusDriveServer();
  ModbusDriveServer(const ModbusDriveServer&) = delete;
  ModbusDriveServer& operator=(const ModbusDriveServer&) = delete;

  // Adds a drive at a slave id (1..247). Call before Start*. The drive must outlive the server.
  Status AddDrive(int slave_id, Zlac8015d* drive);

  Status StartRtu(const RtuOptions& options);
  // Binds `address:port` (port 0 picks a free one; see tcp_port()).
  Status StartTcp(const std::string& address, int port);
  void Stop();

  int tcp_port() const { return tcp_port_; }
  const std::string& rtu_client_device() const { return client_slave_name_; }

  // --- fault injection ---
  void SetAnswering(int slave_id, bool answering);  // false: the drive is dead / not answering
  void SetCrcErrorRate(double probability, uint64_t seed);  // per frame, both directions
  // Per reply (RTU): a well-formed frame with a good CRC that answers the wrong question: another
  // slave's address, another function code, fewer registers than asked, or another address
  // echoed. A master that checks only the CRC takes it.
  void SetWrongReplyRate(double probability, uint64_t seed);
  void SetExtraLatencyMs(int ms);  // delay before each answer

  struct Counters {
    uint64_t requests = 0;
    uint64_t exceptions = 0;
    uint64_t dropped_not_answering = 0;
    uint64_t corrupted_frames = 0;
    uint64_t wrong_replies = 0;
  };
  Counters counters() const;

 private:
  struct RtuDrive;
  // Decodes one request in `query` (as libmodbus received it on `ctx`) and answers it.
  void HandleRequest(void* ctx, Zlac8015d& drive, const uint8_t* query, int length);
  void RelayLoop();
  void RtuServeLoop(RtuDrive* d);
  void TcpLoop();
  // A draw of the generator when it falls below `probability` (the frame is hit), else none.
  std::optional<uint64_t> Roll(double probability);
  bool MaybeCorrupt(std::vector<uint8_t>& frame);
  bool MaybeWrong(std::vector<uint8_t>& frame);
  void Pace(size_t bytes) const;

  const Clock& clock_;
  std::map<int, Zlac8015d*> drives_;
  std::map<int, std::atomic<bool>> answering_;
  std::atomic<bool> stop_{false};
  std::atomic<double> crc_error_rate_{0.0};
  std::atomic<double> wrong_reply_rate_{0.0};
  std::atomic<uint64_t> rng_state_{0x9E3779B97F4A7C15ull};
  std::atomic<int> extra_latency_ms_{0};

  // RTU
  RtuOptions rtu_;
  int client_master_ = -1, client_slave_keep_ = -1;
  std::string client_slave_name_;
  std::vector<std::unique_ptr<RtuDrive>> rtu_drives_;
  std::thread relay_thread_;

  // TCP
  void* tcp_ctx_ = nullptr;
  int tcp_listen_ = -1;
  int tcp_port_ = 0;
  std::thread tcp_thread_;

  mutable std::atomic<uint64_t> n_requests_{0}, n_exceptions_{0}, n_dropped_{0}, n_corrupted_{0},
      n_wrong_{0};
};

}  // namespace soi::sim
