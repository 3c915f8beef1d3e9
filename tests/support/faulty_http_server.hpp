// A loopback HTTP/1.1 server for the HTTP reader's failure tests: it serves one file's bytes and
// answers each request as the test's script says (the right 206, a 503, the whole file, a body
// cut short, a stall, a wrong Content-Range...). nginx never misbehaves on cue; a real network
// and a broken proxy do, and the reader must say what it saw.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace soi::testing {

class FaultyHttpServer {
 public:
  struct Request {
    int number = 0;  // 0-based, over all connections
    std::string method, path;
    bool has_range = false;
    std::uint64_t first = 0, last = 0;  // the Range asked for
    std::string if_match;
  };
  // What to answer. `kind` picks the defect; the rest fills in the right reply by default.
  enum class Kind { kGood, kStatus, kWholeFile, kTruncate, kStall, kWrongRange, kNoRanges };
  struct Reply {
    Kind kind = Kind::kGood;
    int status = 503;     // kStatus
    double stall_s = 30;  // kStall: headers sent, then nothing for this long
  };
  using Script = std::function<Reply(const Request&)>;

  FaultyHttpServer(std::string content, Script script)
      : content_(std::move(content)), script_(std::move(script)) {
    listen_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    ::listen(listen_, 64);
    socklen_t len = sizeof(a);
    ::getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { Accept(); });
  }
  ~FaultyHttpServer() {
    stop_ = true;
    thread_.join();
    for (std::thread& t : clients_) t.join();
    ::close(listen_);
  }
  std::string url(const std::string& path = "/sea.soi") const {
    return "http://127.0.0.1:" + std::to_string(port_) + path;
  }
  int requests() const { return requests_.load(); }
  std::vector<Request> log() const {
    std::lock_guard lock(mutex_);
    return log_;
  }

 private:
  void Accept() {
    while (!stop_) {
      pollfd p{listen_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const int fd = ::accept4(listen_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0) continue;
      clients_.emplace_back([this, fd] { Serve(fd); });
    }
  }
  // Reads one request's head; false when the peer closed or the server stops.
  bool ReadHead(int fd, std::string* buf, std::string* head) {
    while (!stop_) {
      const std::size_t end = buf->find("\r\n\r\n");
      if (end != std::string::npos) {
        *head = buf->substr(0, end);
        buf->erase(0, end + 4);
        return true;
      }
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char c[4096];
      const ssize_t n = ::read(fd, c, sizeof(c));
      if (n <= 0) return false;
      buf->append(c, static_cast<std::size_t>(n));
    }
    return false;
  }
  static std::string Header(const std::string& head, const std::string& name) {
    std::size_t at = 0;
    while ((at = head.find("\r\n", at)) != std::string::npos) {
      at += 2;
      if (head.compare(at, name.size(), name) == 0 && head[at + name.size()] == ':') {
        const std::size_t end = head.find("\r\n", at);
        std::string v = head.substr(at + name.size() + 1, end - at - name.size() - 1);
        v.erase(0, v.find_first_not_of(' '));
        return v;
      }
    }
    return "";
  }
  void Send(int fd, const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return;
      off += static_cast<std::size_t>(n);
    }
  }
  void Serve(int fd) {
    std::string buf, head;
    while (ReadHead(fd, &buf, &head)) {
      Request r;
      r.number = requests_++;
      r.method = head.substr(0, head.find(' '));
      const std::size_t p0 = head.find(' ') + 1;
      r.path = head.substr(p0, head.find(' ', p0) - p0);
      r.if_match = Header(head, "If-Match");
      const std::string range = Header(head, "Range");
      if (range.rfind("bytes=", 0) == 0) {
        r.has_range = true;
        r.first = std::stoull(range.substr(6));
        r.last = std::stoull(range.substr(range.find('-') + 1));
      }
      {
        std::lock_guard lock(mutex_);
        log_.push_back(r);
      }
      const Reply reply = script_(r);
      const std::string size = std::to_string(content_.size());
      const std::string etag = "\"test-etag\"";
      const bool ranges = reply.kind != Kind::kNoRanges;
      std::string common = "ETag: " + etag + "\r\n" + (ranges ? "Accept-Ranges: bytes\r\n" : "") +
                           "Connection: keep-alive\r\n";
      if (reply.kind == Kind::kStatus) {
        Send(fd, "HTTP/1.1 " + std::to_string(reply.status) + " Test\r\n" + common +
                     "Content-Length: 0\r\n\r\n");
        continue;
      }
      if (r.method == "HEAD") {
        Send(fd, "HTTP/1.1 200 OK\r\n" + common + "Content-Length: " + size + "\r\n\r\n");
        continue;
      }
      if (!r.has_range || reply.kind == Kind::kWholeFile || reply.kind == Kind::kNoRanges) {
        Send(fd,
             "HTTP/1.1 200 OK\r\n" + common + "Content-Length: " + size + "\r\n\r\n" + content_);
        continue;
      }
      const std::uint64_t last = std::min<std::uint64_t>(r.last, content_.size() - 1);
      std::string body = content_.substr(r.first, last - r.first + 1);
      std::string cr = "bytes " + std::to_string(r.first) + "-" + std::to_string(last) + "/" + size;
      if (reply.kind == Kind::kWrongRange) {
        cr = "bytes 0-" + std::to_string(body.size() - 1) + "/" + size;
      }
      const std::string h = "HTTP/1.1 206 Partial Content\r\n" + common + "Content-Range: " + cr +
                            "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n";
      if (reply.kind == Kind::kTruncate) {
        Send(fd, h + body.substr(0, body.size() / 2));
        break;  // close the connection mid-body
      }
      if (reply.kind == Kind::kStall) {
        Send(fd, h);
        const auto until =
            std::chrono::steady_clock::now() + std::chrono::duration<double>(reply.stall_s);
        while (!stop_ && std::chrono::steady_clock::now() < until)
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
        break;
      }
      Send(fd, h + body);
    }
    ::close(fd);
  }

  std::string content_;
  Script script_;
  int listen_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> requests_{0};
  std::thread thread_;
  std::vector<std::thread> clients_;  // joined at destruction
  mutable std::mutex mutex_;
  std::vector<Request> log_;
};

}  // namespace soi::testing
