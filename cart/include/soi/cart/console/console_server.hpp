// The cart console's server: the browser's side of the control API (proto/soi/v1/cart.proto)
// over HTTP + WebSocket (Boost.Beast), with the static page, token login and session cookies,
// and the live preview as MJPEG (docs/console.md).
//
//   GET  /                 index.html (session)     GET /<file>      an embedded asset (session)
//   GET  /login            login.html               GET /login?token=T, POST /login (token=T)
//   POST /logout                                    GET /healthz     "ok" (no session)
//   GET  /ws               WebSocket: Request / ServerMessage in protobuf JSON (session, Origin)
//   GET  /preview.mjpeg    multipart/x-mixed-replace JPEG stream    GET /preview.jpg  the newest
//
// Every WebSocket connection gets an api::ApiSession, so the rate limit, Hello, Subscribe and
// dispatch behave as on the Unix socket.
//
// Thread-safety: the server runs one io thread of its own; the handler's methods are called on
// that thread only. Publish*, Stop and the counters may be called from any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "soi/cart/api/api_handler.hpp"
#include "soi/cart/console/console_options.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/v1/cart.pb.h"

namespace soi::cart::console {

class ConsoleServer {
 public:
  // Reads or creates the token, loads the TLS files, binds and starts the io thread.
  static Result<std::unique_ptr<ConsoleServer>> Start(const ConsoleOptions& options,
                                                      api::ApiHandler& handler, Clock& clock);
  ~ConsoleServer();
  ConsoleServer(const ConsoleServer&) = delete;
  ConsoleServer& operator=(const ConsoleServer&) = delete;

  // Sent to every WebSocket client that subscribed to events (logs).
  void PublishEvent(const v1::cart::Event& event);
  void PublishLog(const v1::cart::LogLine& line);
  // The newest preview JPEG. Never blocks: each viewer gets the newest frame when its previous
  // one is out; slow viewers skip frames.
  void PublishPreview(std::shared_ptr<const std::string> jpeg);
  // Closes every connection (ClientGone for each WebSocket client) and joins the io thread.
  void Stop();

  int port() const;
  bool tls() const;
  std::string url() const;        // "http://127.0.0.1:8080/"
  std::string login_url() const;  // url() + "login?token=<token>"
  bool token_created() const;     // the token file was made by this start: print login_url()

  int clients() const;                        // open WebSocket connections
  int viewers() const;                        // open preview streams
  std::uint64_t dropped_messages() const;     // WebSocket messages dropped for slow clients
  std::uint64_t preview_frames_sent() const;  // JPEGs written to preview streams

  struct Impl;

 private:
  explicit ConsoleServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace soi::cart::console
