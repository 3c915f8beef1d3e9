#include "soi/common/core/packet_socket.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace soi {

void UniqueFd::reset(int fd) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
}

Status SendPacket(int sock, std::string_view bytes, int fd) {
  iovec iov{const_cast<char*>(bytes.data()), bytes.size()};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
  if (fd >= 0) {
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    cmsghdr* c = CMSG_FIRSTHDR(&msg);
    c->cmsg_level = SOL_SOCKET;
    c->cmsg_type = SCM_RIGHTS;
    c->cmsg_len = CMSG_LEN(sizeof(int));
    std::memcpy(CMSG_DATA(c), &fd, sizeof(int));
  }
  for (;;) {
    const ssize_t n = ::sendmsg(sock, &msg, MSG_NOSIGNAL);
    if (n >= 0) return Status::Ok();
    if (errno != EINTR) return ErrnoStatus("sending a control packet", errno);
  }
}

Result<Packet> ReceivePacket(int sock, std::size_t max_bytes) {
  Packet p;
  p.bytes.resize(max_bytes);
  iovec iov{p.bytes.data(), p.bytes.size()};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int) * 4)] = {};
  msg.msg_control = control;
  msg.msg_controllen = sizeof(control);
  ssize_t n = 0;
  do {
    n = ::recvmsg(sock, &msg, MSG_TRUNC | MSG_CMSG_CLOEXEC);
  } while (n < 0 && errno == EINTR);
  if (n < 0) return ErrnoStatus("receiving a control packet", errno);
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_RIGHTS) continue;
    const std::size_t count = (c->cmsg_len - CMSG_LEN(0)) / sizeof(int);
    for (std::size_t i = 0; i < count; ++i) {
      int fd = -1;
      std::memcpy(&fd, CMSG_DATA(c) + i * sizeof(int), sizeof(int));
      // Keep the first; close any extra so none leaks.
      if (!p.fd.valid()) {
        p.fd.reset(fd);
      } else {
        ::close(fd);
      }
    }
  }
  if (n == 0 && (msg.msg_flags & MSG_TRUNC) == 0) {
    // SOCK_SEQPACKET: a zero-length read is the peer's orderly shutdown.
    p.closed = true;
    p.bytes.clear();
    return p;
  }
  p.full_size = static_cast<std::size_t>(n);
  p.bytes.resize(std::min(p.full_size, max_bytes));
  return p;
}

Result<ServerPoll> PollServer(int wake_fd, int listen_fd, const std::vector<int>& clients,
                              int timeout_ms) {
  std::vector<pollfd> fds;
  fds.reserve(clients.size() + 2);
  fds.push_back({wake_fd, POLLIN, 0});
  fds.push_back({listen_fd, POLLIN, 0});
  for (int c : clients) fds.push_back({c, POLLIN, 0});
  ServerPoll out;
  out.client_events.assign(clients.size(), 0);
  const int n = ::poll(fds.data(), fds.size(), timeout_ms);
  if (n < 0) {
    if (errno == EINTR) return out;
    return ErrnoStatus("poll", errno);
  }
  if (fds[0].revents != 0) {
    out.woken = true;
    std::uint64_t v = 0;
    [[maybe_unused]] const ssize_t r = ::read(wake_fd, &v, sizeof(v));
  }
  if (fds[1].revents & POLLIN)
    out.accepted.reset(::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC));
  for (std::size_t i = 0; i < clients.size(); ++i) out.client_events[i] = fds[i + 2].revents;
  return out;
}

ClientReady ReadClient(int fd, short revents, std::size_t max_bytes, Packet* packet) {
  if (revents & POLLIN) {
    Result<Packet> p = ReceivePacket(fd, max_bytes);
    if (!p.ok() || p->closed) return ClientReady::kGone;
    *packet = std::move(*p);
    return ClientReady::kPacket;
  }
  if (revents & (POLLHUP | POLLERR | POLLNVAL)) return ClientReady::kGone;
  return ClientReady::kNothing;
}

Result<UniqueFd> MakeSharedBuffer(const std::string& name, const void* data, std::size_t bytes) {
  UniqueFd fd(::memfd_create(name.c_str(), MFD_CLOEXEC | MFD_ALLOW_SEALING));
  if (!fd.valid()) return ErrnoStatus("memfd_create " + name, errno);
  if (::ftruncate(fd.get(), static_cast<off_t>(bytes)) != 0)
    return ErrnoStatus("sizing shared buffer " + name, errno);
  const char* p = static_cast<const char*>(data);
  std::size_t done = 0;
  while (done < bytes) {
    const ssize_t n = ::pwrite(fd.get(), p + done, bytes - done, static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return ErrnoStatus("writing shared buffer " + name, errno);
    done += static_cast<std::size_t>(n);
  }
  ::fcntl(fd.get(), F_ADD_SEALS, F_SEAL_GROW | F_SEAL_SHRINK | F_SEAL_SEAL);
  return fd;
}

namespace {

Result<sockaddr_un> SocketAddress(const std::string& path, std::string_view what) {
  sockaddr_un addr{};
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return InvalidArgument(std::string(what) + " path '" + path + "': expected 1.." +
                           std::to_string(sizeof(addr.sun_path) - 1) + " characters");
  }
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}

}  // namespace

Result<UniqueFd> ListenSeqPacket(const std::string& path, std::string_view what, int backlog) {
  SOI_ASSIGN_OR_RETURN(const sockaddr_un addr, SocketAddress(path, what));
  const auto* sa = reinterpret_cast<const sockaddr*>(&addr);
  const std::string name = std::string(what) + " '" + path + "'";
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode))
      return FailedPrecondition(name + " exists and is not a socket; not replacing it");
    // A live server answers connect(); a stale file left by a crashed one does not.
    UniqueFd probe(::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0));
    if (probe.valid() && ::connect(probe.get(), sa, sizeof(addr)) == 0)
      return FailedPrecondition(name + " is in use by another process");
    ::unlink(path.c_str());
  }
  UniqueFd fd(::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0));
  if (!fd.valid()) return ErrnoStatus(std::string(what), errno);
  if (::bind(fd.get(), sa, sizeof(addr)) != 0) return ErrnoStatus("binding " + name, errno);
  if (::listen(fd.get(), backlog) != 0) {
    const int err = errno;
    ::unlink(path.c_str());
    return ErrnoStatus("listening on " + name, err);
  }
  return fd;
}

Result<UniqueFd> ConnectSeqPacket(const std::string& path, std::string_view what) {
  SOI_ASSIGN_OR_RETURN(const sockaddr_un addr, SocketAddress(path, what));
  UniqueFd fd(::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0));
  if (!fd.valid()) return ErrnoStatus(std::string(what), errno);
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0)
    return ErrnoStatus("connecting to " + std::string(what) + " '" + path + "'", errno);
  return fd;
}

}  // namespace soi
