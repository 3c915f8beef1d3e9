// Unix-domain SOCK_SEQPACKET plumbing shared by servers and clients of the project's local sockets
// (the simulator's control socket, the cart daemon's API): an owning fd, one packet out
// (optionally with a file descriptor attached by SCM_RIGHTS), one packet in.
// Not synchronised: each socket is used by one thread at a time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi {

// Closes its descriptor on destruction.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() { reset(); }
  UniqueFd(UniqueFd&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  UniqueFd& operator=(UniqueFd&& o) noexcept {
    if (this != &o) {
      reset();
      fd_ = std::exchange(o.fd_, -1);
    }
    return *this;
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;

  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  int release() { return std::exchange(fd_, -1); }
  void reset(int fd = -1);

 private:
  int fd_ = -1;
};

// Sends one packet, with `fd` attached when >= 0. MSG_NOSIGNAL: a vanished peer is an error,
// not a SIGPIPE.
Status SendPacket(int sock, std::string_view bytes, int fd = -1);

struct Packet {
  std::vector<std::uint8_t> bytes;
  std::size_t full_size = 0;  // the packet's real length (> bytes.size() when truncated)
  UniqueFd fd;                // an attached descriptor, if any
  bool closed = false;        // the peer closed the connection
};
// Receives one packet of up to `max_bytes` (longer ones are truncated and reported).
Result<Packet> ReceivePacket(int sock, std::size_t max_bytes);

// A listening SOCK_SEQPACKET socket bound at `path`. A stale socket file (nobody answers on it) is
// replaced; a live one, or a path that is not a socket, is refused. `what` names the socket in
// errors ("control socket", "cart API socket").
Result<UniqueFd> ListenSeqPacket(const std::string& path, std::string_view what, int backlog = 16);
// A connection to the SOCK_SEQPACKET socket at `path`.
Result<UniqueFd> ConnectSeqPacket(const std::string& path, std::string_view what);

// One round of a packet server's loop (the simulator's control socket, the cart API): waits up
// to `timeout_ms` on `wake_fd` (an eventfd another thread writes to stop or nudge the loop; it
// is drained here), on `listen_fd` (one pending connection is accepted) and on the clients'
// descriptors. EINTR counts as a timeout; kIoError when poll itself fails.
struct ServerPoll {
  bool woken = false;
  UniqueFd accepted;                 // invalid when no connection came
  std::vector<short> client_events;  // poll revents of each client, in the order given
};
Result<ServerPoll> PollServer(int wake_fd, int listen_fd, const std::vector<int>& clients,
                              int timeout_ms);

// What a client's revents from PollServer mean: a packet (received into *packet, up to
// `max_bytes`), the client gone (hung up, closed, or its socket failed), or nothing yet.
enum class ClientReady { kNothing, kPacket, kGone };
ClientReady ReadClient(int fd, short revents, std::size_t max_bytes, Packet* packet);

// A memfd holding `bytes` (sealed against growth and shrinking), for sending to a client.
Result<UniqueFd> MakeSharedBuffer(const std::string& name, const void* data, std::size_t bytes);

}  // namespace soi
