#include "soi/proto/sim_link.hpp"

#include <poll.h>
#include <sys/socket.h>

#include <cerrno>

namespace soi::sim {

namespace pb = ::soi::v1::sim;

Status FromError(const pb::Error& e, const char* what) {
  const std::string m = std::string(what) + ": " + e.message();
  switch (e.code()) {
    case pb::ERROR_CODE_NONE: return Status::Ok();
    case pb::ERROR_CODE_INVALID_ARGUMENT:
    case pb::ERROR_CODE_MALFORMED:
    case pb::ERROR_CODE_TOO_LARGE: return InvalidArgument(m);
    case pb::ERROR_CODE_FAILED_PRECONDITION: return FailedPrecondition(m);
    case pb::ERROR_CODE_NOT_FOUND: return NotFound(m);
    case pb::ERROR_CODE_UNSUPPORTED: return Unsupported(m);
    case pb::ERROR_CODE_UNAVAILABLE: return Unavailable(m);
    default: return Internal(m);
  }
}

Result<std::unique_ptr<SimLink>> SimLink::Connect(const std::string& path,
                                                  const std::string& client_name,
                                                  std::chrono::milliseconds reply_timeout) {
  return ConnectAs<SimLink>(path, client_name, reply_timeout);
}

Status SimLink::SayHello(const std::string& client_name) {
  pb::ClientMessage m;
  m.mutable_hello()->set_protocol_version(pb::PROTOCOL_VERSION_CURRENT);
  m.mutable_hello()->set_client_name(client_name);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "hello"));
  hello_ = {r.hello().scene_name(),
            r.hello().lockstep(),
            r.hello().physics_tick_ns(),
            r.hello().drive_slave_id(),
            {r.hello().drive_slave_ids().begin(), r.hello().drive_slave_ids().end()}};
  return Status::Ok();
}

Result<bool> SimLink::ReadOne(int timeout_ms, pb::ServerMessage* m, UniqueFd* fd) {
  pollfd p{fd_.get(), POLLIN, 0};
  int n = 0;
  do {
    n = ::poll(&p, 1, timeout_ms);
  } while (n < 0 && errno == EINTR);
  if (n < 0) return ErrnoStatus("waiting for the simulator", errno);
  if (n == 0) return false;
  SOI_ASSIGN_OR_RETURN(Packet pkt, ReceivePacket(fd_.get(), kMaxReplyBytes));
  if (pkt.closed) return Unavailable("the simulator closed the control connection");
  if (pkt.full_size > pkt.bytes.size())
    return Corrupt("simulator packet of " + std::to_string(pkt.full_size) + " bytes: too long");
  if (!m->ParseFromArray(pkt.bytes.data(), static_cast<int>(pkt.bytes.size()))) {
    return Corrupt("simulator packet of " + std::to_string(pkt.bytes.size()) +
                   " bytes is not a soi.v1.sim.ServerMessage");
  }
  if (fd != nullptr) *fd = std::move(pkt.fd);
  return true;
}

Result<pb::Response> SimLink::CallRaw(const std::string& bytes, UniqueFd* fd) {
  SOI_RETURN_IF_ERROR(SendPacket(fd_.get(), bytes));
  const auto deadline = std::chrono::steady_clock::now() + timeout_;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      return Status(StatusCode::kTimeout, "no reply from the simulator within " +
                                              std::to_string(timeout_.count()) + " ms");
    }
    pb::ServerMessage m;
    UniqueFd attached;
    SOI_ASSIGN_OR_RETURN(bool got, ReadOne(static_cast<int>(left.count()), &m, &attached));
    if (!got) continue;
    if (m.has_event()) {
      events_.push_back(m.event());
      continue;
    }
    if (fd != nullptr) *fd = std::move(attached);
    return m.response();
  }
}

Result<pb::Response> SimLink::Call(pb::ClientMessage& request, UniqueFd* fd) {
  const std::uint64_t id = next_id_++;
  request.set_id(id);
  SOI_ASSIGN_OR_RETURN(pb::Response r, CallRaw(request.SerializeAsString(), fd));
  if (r.id() != id && r.error().code() == pb::ERROR_CODE_NONE) {
    return Corrupt("reply for request " + std::to_string(r.id()) + ", expected " +
                   std::to_string(id));
  }
  return r;
}

Result<std::int64_t> SimLink::Now() {
  pb::ClientMessage m;
  m.mutable_get_time();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_time"));
  return r.time().now_ns();
}

Result<pb::Time> SimLink::AdvanceTo(std::int64_t t_ns) {
  pb::ClientMessage m;
  m.mutable_step_to()->set_t_ns(t_ns);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "step_to"));
  return r.time();
}

Result<pb::GpioState> SimLink::GetGpio() {
  pb::ClientMessage m;
  m.mutable_get_gpio();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_gpio"));
  return r.gpio();
}

Status SimLink::SetGpioOutput(pb::OutputLine line, bool on) {
  pb::ClientMessage m;
  m.mutable_set_gpio_output()->set_line(line);
  m.mutable_set_gpio_output()->set_on(on);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "set_gpio_output");
}

Status SimLink::SubscribeGpio() {
  pb::ClientMessage m;
  m.mutable_subscribe_gpio();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "subscribe_gpio");
}

Result<pb::GamepadState> SimLink::GetGamepad() {
  pb::ClientMessage m;
  m.mutable_get_gamepad();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_gamepad"));
  return r.gamepad();
}

Result<bool> SimLink::DiskFull() {
  pb::ClientMessage m;
  m.mutable_get_disk_state();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_disk_state"));
  return r.disk().full();
}

Status SimLink::RegisterCart(int pid) {
  pb::ClientMessage m;
  m.mutable_register_cart()->set_pid(pid);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "register_cart");
}

Result<pb::CameraInfo> SimLink::OpenCamera(UniqueFd* ring) {
  pb::ClientMessage m;
  m.mutable_open_camera();
  UniqueFd fd;
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m, &fd));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "open_camera"));
  if (!fd.valid()) return Corrupt("open_camera reply: no frame ring attached");
  if (ring != nullptr) *ring = std::move(fd);
  return r.camera_info();
}

Status SimLink::StartCamera(pb::CameraPixelFormat format, double exposure_us, double gain) {
  pb::ClientMessage m;
  m.mutable_start_camera()->set_format(format);
  m.mutable_start_camera()->set_exposure_us(exposure_us);
  m.mutable_start_camera()->set_gain(gain);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "start_camera");
}

Status SimLink::StopCamera() {
  pb::ClientMessage m;
  m.mutable_stop_camera();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "stop_camera");
}

Status SimLink::ReleaseFrame(std::uint32_t slot, std::uint64_t sequence) {
  pb::ClientMessage m;
  m.mutable_release_frame()->set_slot(slot);
  m.mutable_release_frame()->set_sequence(sequence);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "release_frame");
}

Result<pb::CameraStats> SimLink::GetCameraStats() {
  pb::ClientMessage m;
  m.mutable_get_camera_stats();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_camera_stats"));
  return r.camera_stats();
}

Result<std::vector<pb::Event>> SimLink::TakeEvents(std::chrono::milliseconds timeout) {
  if (events_.empty()) {
    pb::ServerMessage m;
    SOI_ASSIGN_OR_RETURN(bool got, ReadOne(static_cast<int>(timeout.count()), &m, nullptr));
    if (got && m.has_event()) events_.push_back(m.event());
  }
  // Drain whatever else is already there without waiting.
  for (;;) {
    pb::ServerMessage m;
    SOI_ASSIGN_OR_RETURN(bool got, ReadOne(0, &m, nullptr));
    if (!got) break;
    if (m.has_event()) events_.push_back(m.event());
  }
  std::vector<pb::Event> out(events_.begin(), events_.end());
  events_.clear();
  return out;
}

}  // namespace soi::sim
