// What the daemon needs to serve its control API on more than one transport (the Unix socket
// for native clients, the browser console over WebSocket):
//   SerializedHandler  one handler behind several servers, each calling from its own thread;
//   LogLineSink        log records as API LogLine messages, for every server's subscribers.
#pragma once

#include <spdlog/sinks/base_sink.h>

#include <functional>
#include <mutex>

#include "soi/cart/api/api_handler.hpp"
#include "soi/v1/cart.pb.h"

namespace soi::cart::daemon {

// Forwards to `inner`, one call at a time (each server calls from its own thread; the handler
// was written for one caller). Thread-safe.
class SerializedHandler final : public api::ApiHandler {
 public:
  explicit SerializedHandler(api::ApiHandler& inner) : inner_(inner) {}
  void HandleRequest(const api::ClientInfo& client, const v1::cart::Request& request,
                     v1::cart::Reply* reply) override;
  v1::cart::Status CurrentStatus() override;
  v1::cart::HelloReply Describe() override;
  void ClientGone(const api::ClientInfo& client) override;

 private:
  std::mutex mu_;
  api::ApiHandler& inner_;
};

// A spdlog sink handing each record to `publish` as a LogLine stamped on the daemon's clock
// (the sink's level, set_level, chooses which). `publish` must not log: it runs inside the
// logger. Thread-safe.
class LogLineSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  LogLineSink(std::function<std::int64_t()> now_ns,
              std::function<void(const v1::cart::LogLine&)> publish);

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override;
  void flush_() override {}

 private:
  std::function<std::int64_t()> now_ns_;
  std::function<void(const v1::cart::LogLine&)> publish_;
};

}  // namespace soi::cart::daemon
