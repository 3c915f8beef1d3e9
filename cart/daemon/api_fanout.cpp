#include "soi/cart/daemon/api_fanout.hpp"

#include <string>
#include <utility>

namespace soi::cart::daemon {

namespace pb = ::soi::v1::cart;

void SerializedHandler::HandleRequest(const api::ClientInfo& client, const pb::Request& request,
                                      pb::Reply* reply) {
  std::lock_guard lock(mu_);
  inner_.HandleRequest(client, request, reply);
}

pb::Status SerializedHandler::CurrentStatus() {
  std::lock_guard lock(mu_);
  return inner_.CurrentStatus();
}

pb::HelloReply SerializedHandler::Describe() {
  std::lock_guard lock(mu_);
  return inner_.Describe();
}

void SerializedHandler::ClientGone(const api::ClientInfo& client) {
  std::lock_guard lock(mu_);
  inner_.ClientGone(client);
}

LogLineSink::LogLineSink(std::function<std::int64_t()> now_ns,
                         std::function<void(const pb::LogLine&)> publish)
    : now_ns_(std::move(now_ns)), publish_(std::move(publish)) {}

void LogLineSink::sink_it_(const spdlog::details::log_msg& msg) {
  pb::LogLine line;
  line.set_time_ns(now_ns_());
  const auto level = spdlog::level::to_string_view(msg.level);
  line.set_level(std::string(level.data(), level.size()));
  std::string text(msg.logger_name.data(), msg.logger_name.size());
  text += ": ";
  text.append(msg.payload.data(), msg.payload.size());
  line.set_text(std::move(text));
  publish_(line);
}

}  // namespace soi::cart::daemon
