#include "soi/hw_sim/modbus_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>

namespace soi::sim {

namespace {

constexpr uint16_t kMapStart = 0x2000;
constexpr uint16_t kMapSize = 0x100;

// A pseudo-terminal pair in raw mode. The slave end is kept open by the simulator so the master
// never sees a hang-up while no client has the device open.
struct Pty {
  int master = -1;
  int slave = -1;
  std::string slave_name;
};

Result<Pty> OpenRawPty() {
  Pty p;
  p.master = posix_openpt(O_RDWR | O_NOCTTY);
  if (p.master < 0) return ErrnoStatus("posix_openpt", errno);
  char name[128];
  if (grantpt(p.master) != 0 || unlockpt(p.master) != 0 ||
      ptsname_r(p.master, name, sizeof name) != 0) {
    const int e = errno;
    close(p.master);
    return ErrnoStatus("preparing pseudo-terminal", e);
  }
  p.slave_name = name;
  p.slave = open(name, O_RDWR | O_NOCTTY);
  if (p.slave < 0) {
    const int e = errno;
    close(p.master);
    return ErrnoStatus("opening " + p.slave_name, e);
  }
  termios t{};
  tcgetattr(p.slave, &t);
  cfmakeraw(&t);
  tcsetattr(p.slave, TCSANOW, &t);
  return p;
}

// Length of the RTU request frame at the front of `buf` from its function code, 0 when more
// bytes are needed, -1 when the function code does not say (then an idle gap ends the frame).
int RtuRequestLength(const std::vector<uint8_t>& buf) {
  if (buf.size() < 2) return 0;
  switch (buf[1]) {
    case 0x01:
    case 0x02:
    case 0x03:
    case 0x04:
    case 0x05:
    case 0x06: return 8;
    case 0x0F:
    case 0x10:
      if (buf.size() < 7) return 0;
      return 9 + buf[6];
    case 0x11: return 4;
    default: return -1;
  }
}

// A scratch holding-register table spanning the drive's address range, for modbus_reply to
// format answers from.
modbus_mapping_t* NewHoldingMap() {
  return modbus_mapping_new_start_address(0, 0, 0, 0, kMapStart, kMapSize, 0, 0);
}

void WriteAll(int fd, const uint8_t* data, size_t n) {
  while (n > 0) {
    const ssize_t w = write(fd, data, n);
    if (w < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return;  // the peer went away; the bus simply loses the frame
    }
    data += w;
    n -= static_cast<size_t>(w);
  }
}

// Modbus RTU's CRC-16 (reflected polynomial 0xA001, start 0xFFFF; low byte first on the wire).
// libmodbus computes it inside and does not export it.
uint16_t Crc16(const uint8_t* p, size_t n) {
  uint16_t crc = 0xFFFF;
  for (size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int b = 0; b < 8; ++b)
      crc = (crc & 1) ? static_cast<uint16_t>((crc >> 1) ^ 0xA001) : crc >> 1;
  }
  return crc;
}

bool CrcGood(const std::vector<uint8_t>& f) {
  if (f.size() < 4) return false;
  const uint16_t crc = Crc16(f.data(), f.size() - 2);
  return f[f.size() - 2] == (crc & 0xFF) && f[f.size() - 1] == (crc >> 8);
}

void PutCrc(std::vector<uint8_t>& f) {
  const uint16_t crc = Crc16(f.data(), f.size() - 2);
  f[f.size() - 2] = static_cast<uint8_t>(crc & 0xFF);
  f[f.size() - 1] = static_cast<uint8_t>(crc >> 8);
}

}  // namespace

struct ModbusDriveServer::RtuDrive {
  int id = 0;
  Zlac8015d* drive = nullptr;
  Pty pty;
  std::thread thread;
};

ModbusDriveServer::ModbusDriveServer(const Clock& clock) : clock_(clock) {}

ModbusDriveServer::~ModbusDriveServer() {
  Stop();
}

Status ModbusDriveServer::AddDrive(int slave_id, Zlac8015d* drive) {
  if (slave_id < 1 || slave_id > 247) {
    return InvalidArgument("slave id " + std::to_string(slave_id) + ": expected 1..247");
  }
  if (drives_.count(slave_id))
    return InvalidArgument("slave id " + std::to_string(slave_id) + " is taken");
  drives_[slave_id] = drive;
  answering_[slave_id] = true;
  return Status::Ok();
}

void ModbusDriveServer::SetAnswering(int slave_id, bool answering) {
  auto it = answering_.find(slave_id);
  if (it != answering_.end()) it->second = answering;
}

void ModbusDriveServer::SetCrcErrorRate(double probability, uint64_t seed) {
  rng_state_ = seed ? seed : 1;
  crc_error_rate_ = std::clamp(probability, 0.0, 1.0);
}

void ModbusDriveServer::SetExtraLatencyMs(int ms) {
  extra_latency_ms_ = std::max(0, ms);
}

ModbusDriveServer::Counters ModbusDriveServer::counters() const {
  return {n_requests_.load(), n_exceptions_.load(), n_dropped_.load(), n_corrupted_.load(),
          n_wrong_.load()};
}

void ModbusDriveServer::SetWrongReplyRate(double probability, uint64_t seed) {
  rng_state_ = seed ? seed : 1;
  wrong_reply_rate_ = std::clamp(probability, 0.0, 1.0);
}

// xorshift64: deterministic for a seed, cheap, good enough to pick frames and bits.
std::optional<uint64_t> ModbusDriveServer::Roll(double probability) {
  uint64_t x = rng_state_.load();
  x ^= x << 13;
  x ^= x >> 7;
  x ^= x << 17;
  rng_state_ = x;
  if (static_cast<double>(x >> 11) * 0x1.0p-53 >= probability) return std::nullopt;
  return x;
}

bool ModbusDriveServer::MaybeCorrupt(std::vector<uint8_t>& frame) {
  const double p = crc_error_rate_.load();
  if (p <= 0.0 || frame.size() < 2) return false;
  const std::optional<uint64_t> hit = Roll(p);
  if (!hit) return false;
  const uint64_t x = *hit;
  // Never the address byte, so the damaged frame still reaches its drive and fails its CRC.
  const size_t i = 1 + (x >> 20) % (frame.size() - 1);
  frame[i] ^= static_cast<uint8_t>(1u << ((x >> 8) & 7));
  ++n_corrupted_;
  return true;
}

bool ModbusDriveServer::MaybeWrong(std::vector<uint8_t>& frame) {
  const double p = wrong_reply_rate_.load();
  // Only a whole, intact reply is rewritten (a read may split a frame; those pass unchanged).
  if (p <= 0.0 || frame.size() < 5 || !CrcGood(frame)) return false;
  const std::optional<uint64_t> hit = Roll(p);
  if (!hit) return false;
  const uint64_t x = *hit;
  const uint8_t fc = frame[1];
  switch ((x >> 20) % 3) {
    case 0: frame[0] = static_cast<uint8_t>(frame[0] % 247 + 1); break;  // another slave
    case 1: frame[1] = static_cast<uint8_t>(fc ^ 0x01); break;           // another function
    default:
      if (fc == 0x03 && frame.size() >= 9 && frame[2] >= 4) {
        // One register fewer than asked, consistently framed.
        frame[2] = static_cast<uint8_t>(frame[2] - 2);
        frame.erase(frame.end() - 4, frame.end() - 2);
      } else if ((fc == 0x06 || fc == 0x10) && frame.size() == 8) {
        frame[3] = static_cast<uint8_t>(frame[3] + 1);  // another register address echoed
      } else {
        frame[0] = static_cast<uint8_t>(frame[0] % 247 + 1);
      }
      break;
  }
  PutCrc(frame);
  ++n_wrong_;
  return true;
}

void ModbusDriveServer::Pace(size_t bytes) const {
  if (!rtu_.wire_timing || rtu_.baud <= 0) return;
  std::this_thread::sleep_for(std::chrono::microseconds(bytes * 10'000'000 / rtu_.baud));
}

void ModbusDriveServer::HandleRequest(void* ctx_ptr, Zlac8015d& drive, const uint8_t* q,
                                      int length) {
  auto* ctx = static_cast<modbus_t*>(ctx_ptr);
  const int hl = modbus_get_header_length(ctx);
  ++n_requests_;
  auto except = [&](int code) {
    ++n_exceptions_;
    modbus_reply_exception(ctx, q, static_cast<unsigned>(code));
  };
  if (length < hl + 5) return except(MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
  const int fc = q[hl];
  const auto u16 = [&](int off) {
    return static_cast<uint16_t>((q[hl + off] << 8) | q[hl + off + 1]);
  };
  const uint16_t address = u16(1);
  const int64_t now = clock_.NowNs();
  ModbusException e = ModbusException::kNone;
  uint16_t regs[125];
  switch (fc) {
    case 0x03: {
      const uint16_t count = u16(3);
      if (count < 1 || count > 125) return except(MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
      e = drive.ReadHolding(now, address, std::span<uint16_t>(regs, count));
      if (e != ModbusException::kNone) break;
      modbus_mapping_t* map = NewHoldingMap();
      if (!map) return except(MODBUS_EXCEPTION_SLAVE_OR_SERVER_FAILURE);
      for (int i = 0; i < count; ++i) map->tab_registers[address - kMapStart + i] = regs[i];
      modbus_reply(ctx, q, length, map);
      modbus_mapping_free(map);
      return;
    }
    case 0x06: e = drive.WriteSingle(now, address, u16(3)); break;
    case 0x10: {
      const uint16_t count = u16(3);
      const int bytes = q[hl + 5];
      if (count < 1 || count > 123 || bytes != 2 * count || length < hl + 6 + bytes) {
        return except(MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
      }
      for (int i = 0; i < count; ++i) {
        regs[i] = static_cast<uint16_t>((q[hl + 6 + 2 * i] << 8) | q[hl + 7 + 2 * i]);
      }
      e = drive.WriteMultiple(now, address, std::span<const uint16_t>(regs, count));
      break;
    }
    default: return except(MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
  }
  if (e != ModbusException::kNone) return except(static_cast<int>(e));
  // Writes succeeded: libmodbus formats the normal echo response (it also stores the values
  // in a scratch mapping, which the drive model does not read).
  modbus_mapping_t* map = NewHoldingMap();
  if (!map) return except(MODBUS_EXCEPTION_SLAVE_OR_SERVER_FAILURE);
  modbus_reply(ctx, q, length, map);
  modbus_mapping_free(map);
}

Status ModbusDriveServer::StartRtu(const RtuOptions& options) {
  if (drives_.empty()) return FailedPrecondition("StartRtu: no drive added");
  if (client_master_ >= 0) return FailedPrecondition("StartRtu: already serving RTU");
  rtu_ = options;
  SOI_ASSIGN_OR_RETURN(Pty client, OpenRawPty());
  client_master_ = client.master;
  client_slave_keep_ = client.slave;
  client_slave_name_ = client.slave_name;
  if (!rtu_.link_path.empty()) {
    std::error_code ec;
    std::filesystem::remove(rtu_.link_path, ec);
    std::filesystem::create_symlink(client_slave_name_, rtu_.link_path, ec);
    if (ec) return IoError("creating symlink " + rtu_.link_path + ": " + ec.message());
  }
  stop_ = false;
  for (auto& [id, drive] : drives_) {
    auto d = std::make_unique<RtuDrive>();
    d->id = id;
    d->drive = drive;
    SOI_ASSIGN_OR_RETURN(d->pty, OpenRawPty());
    rtu_drives_.push_back(std::move(d));
  }
  for (auto& d : rtu_drives_) d->thread = std::thread([this, p = d.get()] { RtuServeLoop(p); });
  relay_thread_ = std::thread([this] { RelayLoop(); });
  return Status::Ok();
}

void ModbusDriveServer::RtuServeLoop(RtuDrive* d) {
  modbus_t* ctx = modbus_new_rtu(d->pty.slave_name.c_str(), rtu_.baud, 'N', 8, 1);
  if (!ctx) return;
  modbus_set_slave(ctx, d->id);
  if (modbus_connect(ctx) != 0) {
    modbus_free(ctx);
    return;
  }
  modbus_set_indication_timeout(ctx, 0, 100'000);  // wake to check stop_
  // A damaged frame can make libmodbus read fewer or more bytes than were sent; without a
  // flush the rest would misalign every later frame. Protocol recovery flushes the line after
  // any error, and a short byte timeout ends a truncated frame quickly, as the 3.5-character
  // silence does on a real bus.
  modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_PROTOCOL);
  modbus_set_byte_timeout(ctx, 0, 20'000);
  uint8_t query[MODBUS_RTU_MAX_ADU_LENGTH];
  while (!stop_) {
    const int rc = modbus_receive(ctx, query);
    // rc == 0: a frame for another slave; rc < 0: timeout or a bad CRC (which the drive
    // ignores, as a real one does: the master times out).
    if (rc > 0) HandleRequest(ctx, *d->drive, query, rc);
  }
  modbus_close(ctx);
  modbus_free(ctx);
}

void ModbusDriveServer::RelayLoop() {
  std::vector<pollfd> fds;
  fds.push_back({client_master_, POLLIN, 0});
  for (auto& d : rtu_drives_) fds.push_back({d->pty.master, POLLIN, 0});
  std::vector<uint8_t> pending;  // bytes from the client not yet framed
  auto last_byte = std::chrono::steady_clock::now();
  uint8_t buf[512];

  auto route = [&](std::vector<uint8_t> frame) {
    const int id = frame[0];
    MaybeCorrupt(frame);
    Pace(frame.size());
    for (auto& d : rtu_drives_) {
      if (id != 0 && d->id != id) continue;
      if (!answering_[d->id]) {
        ++n_dropped_;
        continue;
      }
      WriteAll(d->pty.master, frame.data(), frame.size());
    }
  };

  while (!stop_) {
    const int n = poll(fds.data(), fds.size(), pending.empty() ? 100 : 2);
    if (n < 0 && errno != EINTR) break;
    if (fds[0].revents & POLLIN) {
      const ssize_t r = read(client_master_, buf, sizeof buf);
      if (r > 0) {
        pending.insert(pending.end(), buf, buf + r);
        last_byte = std::chrono::steady_clock::now();
      }
    }
    // Frame the client's bytes: by function code where it tells the length, else by an idle
    // gap (Modbus RTU's 3.5 character times; 2 ms covers it at 19200 baud and up).
    while (!pending.empty()) {
      int len = RtuRequestLength(pending);
      const bool idle = std::chrono::steady_clock::now() - last_byte > std::chrono::milliseconds(2);
      if (len == 0 && !idle) break;
      if (len <= 0 || static_cast<size_t>(len) > pending.size()) {
        if (!idle) break;
        len = static_cast<int>(pending.size());
      }
      route(std::vector<uint8_t>(pending.begin(), pending.begin() + len));
      pending.erase(pending.begin(), pending.begin() + len);
    }
    for (size_t i = 1; i < fds.size(); ++i) {
      if (!(fds[i].revents & POLLIN)) continue;
      const ssize_t r = read(fds[i].fd, buf, sizeof buf);
      if (r <= 0) continue;
      std::vector<uint8_t> answer(buf, buf + r);
      if (const int ms = extra_latency_ms_.load(); ms > 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(ms));
      }
      MaybeWrong(answer);
      MaybeCorrupt(answer);
      Pace(answer.size());
      WriteAll(client_master_, answer.data(), answer.size());
    }
  }
}

Status ModbusDriveServer::StartTcp(const std::string& address, int port) {
  if (drives_.empty()) return FailedPrecondition("StartTcp: no drive added");
  if (tcp_ctx_) return FailedPrecondition("StartTcp: already serving TCP");
  modbus_t* ctx = modbus_new_tcp(address.c_str(), port);
  if (!ctx) return InvalidArgument("Modbus TCP address " + address + ":" + std::to_string(port));
  tcp_listen_ = modbus_tcp_listen(ctx, 4);
  if (tcp_listen_ < 0) {
    const int e = errno;
    modbus_free(ctx);
    return ErrnoStatus("listening on " + address + ":" + std::to_string(port), e);
  }
  sockaddr_in sa{};
  socklen_t sl = sizeof sa;
  getsockname(tcp_listen_, reinterpret_cast<sockaddr*>(&sa), &sl);
  tcp_port_ = ntohs(sa.sin_port);
  tcp_ctx_ = ctx;
  stop_ = false;
  tcp_thread_ = std::thread([this] { TcpLoop(); });
  return Status::Ok();
}

void ModbusDriveServer::TcpLoop() {
  auto* ctx = static_cast<modbus_t*>(tcp_ctx_);
  std::vector<int> clients;
  uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
  while (!stop_) {
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(tcp_listen_, &rd);
    int max_fd = tcp_listen_;
    for (int c : clients) {
      FD_SET(c, &rd);
      max_fd = std::max(max_fd, c);
    }
    timeval tv{0, 100'000};
    if (select(max_fd + 1, &rd, nullptr, nullptr, &tv) <= 0) continue;
    if (FD_ISSET(tcp_listen_, &rd)) {
      const int c = accept(tcp_listen_, nullptr, nullptr);
      if (c >= 0) clients.push_back(c);
    }
    for (auto it = clients.begin(); it != clients.end();) {
      if (!FD_ISSET(*it, &rd)) {
        ++it;
        continue;
      }
      modbus_set_socket(ctx, *it);
      const int rc = modbus_receive(ctx, query);
      if (rc < 0) {
        close(*it);
        it = clients.erase(it);
        continue;
      }
      if (rc > 0) {
        // The MBAP unit id routes to a drive; a lone drive also answers 0 and 255, as
        // single-unit TCP devices do.
        const int unit = query[6];
        auto d = drives_.find(unit);
        if (d == drives_.end() && drives_.size() == 1 && (unit == 0 || unit == 255))
          d = drives_.begin();
        if (d == drives_.end()) {
          ++n_exceptions_;
          modbus_reply_exception(ctx, query, MODBUS_EXCEPTION_GATEWAY_TARGET);
        } else if (!answering_[d->first]) {
          ++n_dropped_;
        } else {
          if (const int ms = extra_latency_ms_.load(); ms > 0) {
            std::this_thread::sleep_for(std::chrono::milliseconds(ms));
          }
          HandleRequest(ctx, *d->second, query, rc);
        }
      }
      ++it;
    }
  }
  for (int c : clients) close(c);
}

void ModbusDriveServer::Stop() {
  stop_ = true;
  if (relay_thread_.joinable()) relay_thread_.join();
  for (auto& d : rtu_drives_) {
    if (d->thread.joinable()) d->thread.join();
    close(d->pty.master);
    close(d->pty.slave);
  }
  rtu_drives_.clear();
  if (client_master_ >= 0) {
    close(client_master_);
    close(client_slave_keep_);
    client_master_ = client_slave_keep_ = -1;
    if (!rtu_.link_path.empty()) {
      std::error_code ec;
      std::filesystem::remove(rtu_.link_path, ec);
    }
  }
  if (tcp_thread_.joinable()) tcp_thread_.join();
  if (tcp_ctx_) {
    close(tcp_listen_);
    modbus_free(static_cast<modbus_t*>(tcp_ctx_));
    tcp_ctx_ = nullptr;
    tcp_listen_ = -1;
  }
}

}  // namespace soi::sim
