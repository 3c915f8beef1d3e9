#include "soi/hw_sim/sim_client.hpp"

#include <poll.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>

namespace soi::sim {

namespace pb = ::soi::v1::sim;

namespace {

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
    default: return Internal(m);
  }
}

SimTruth FromProto(const pb::TruthPose& t) {
  SimTruth s;
  s.t_ns = t.t_ns();
  s.cart = {t.cart().x(), t.cart().y(), t.cart().theta()};
  const auto& c = t.camera();
  s.camera = geom::SE3d(geom::SE3d::Quat(c.qw(), c.qx(), c.qy(), c.qz()),
                        geom::Vec3d(c.tx(), c.ty(), c.tz()));
  s.left_rpm = t.left_rpm();
  s.right_rpm = t.right_rpm();
  s.drive_stop_command_ns = t.drive_stop_command_ns();
  return s;
}

}  // namespace

Result<std::unique_ptr<SimClient>> SimClient::Connect(const std::string& path,
                                                      const std::string& client_name,
                                                      std::chrono::milliseconds reply_timeout) {
  SOI_ASSIGN_OR_RETURN(UniqueFd fd, ConnectSeqPacket(path, "simulator control socket"));
  std::unique_ptr<SimClient> c(new SimClient(std::move(fd), reply_timeout));
  pb::ClientMessage m;
  m.mutable_hello()->set_protocol_version(pb::PROTOCOL_VERSION_CURRENT);
  m.mutable_hello()->set_client_name(client_name);
  SOI_ASSIGN_OR_RETURN(pb::Response r, c->Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "hello"));
  c->hello_ = {r.hello().scene_name(),
               r.hello().lockstep(),
               r.hello().physics_tick_ns(),
               r.hello().drive_slave_id(),
               {r.hello().drive_slave_ids().begin(), r.hello().drive_slave_ids().end()}};
  return c;
}

Result<bool> SimClient::ReadOne(int timeout_ms, pb::ServerMessage* m, UniqueFd* fd) {
  pollfd p{fd_.get(), POLLIN, 0};
  int n;
  do {
    n = ::poll(&p, 1, timeout_ms);
  } while (n < 0 && errno == EINTR);
  if (n < 0) return ErrnoStatus("waiting for the simulator", errno);
  if (n == 0) return false;
  SOI_ASSIGN_OR_RETURN(Packet pkt, ReceivePacket(fd_.get(), kMaxReplyBytes));
  if (pkt.closed) return Unavailable("the simulator closed the control connection");
  if (pkt.full_size > pkt.bytes.size())
    return Corrupt("simulator packet of " + std::to_string(pkt.full_size) + " bytes: too long");
  if (!m->ParseFromArray(pkt.bytes.data(), static_cast<int>(pkt.bytes.size())))
    return Corrupt("simulator packet of " + std::to_string(pkt.bytes.size()) +
                   " bytes is not a soi.v1.sim.ServerMessage");
  if (fd != nullptr) *fd = std::move(pkt.fd);
  return true;
}

Result<pb::Response> SimClient::CallRaw(const std::string& bytes, UniqueFd* fd) {
  SOI_RETURN_IF_ERROR(SendPacket(fd_.get(), bytes));
  const auto deadline = std::chrono::steady_clock::now() + timeout_;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0)
      return Status(StatusCode::kTimeout, "no reply from the simulator within " +
                                              std::to_string(timeout_.count()) + " ms");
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

Result<pb::Response> SimClient::Call(pb::ClientMessage& request, UniqueFd* fd) {
  const std::uint64_t id = next_id_++;
  request.set_id(id);
  SOI_ASSIGN_OR_RETURN(pb::Response r, CallRaw(request.SerializeAsString(), fd));
  if (r.id() != id && r.error().code() == pb::ERROR_CODE_NONE)
    return Corrupt("reply for request " + std::to_string(r.id()) + ", expected " +
                   std::to_string(id));
  return r;
}

Result<std::int64_t> SimClient::Now() {
  pb::ClientMessage m;
  m.mutable_get_time();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_time"));
  return r.time().now_ns();
}

Result<std::int64_t> SimClient::StepTo(std::int64_t t_ns) {
  pb::ClientMessage m;
  m.mutable_step_to()->set_t_ns(t_ns);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "step_to"));
  return r.time().now_ns();
}

Result<std::int64_t> SimClient::StepBy(std::int64_t dt_ns) {
  pb::ClientMessage m;
  m.mutable_step_by()->set_dt_ns(dt_ns);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "step_by"));
  return r.time().now_ns();
}

Result<SimTruth> SimClient::TruthAt(std::int64_t t_ns) {
  pb::ClientMessage m;
  m.mutable_get_truth_pose()->set_t_ns(t_ns);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_truth_pose"));
  return FromProto(r.truth_pose());
}

Result<SimTruth> SimClient::TruthNow() {
  pb::ClientMessage m;
  m.mutable_get_truth_pose()->set_now(true);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_truth_pose"));
  return FromProto(r.truth_pose());
}

Status SimClient::InjectFault(const std::string& text) {
  pb::ClientMessage m;
  m.mutable_inject_fault()->set_text(text);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "inject_fault");
}

Result<pb::GpioState> SimClient::GetGpio() {
  pb::ClientMessage m;
  m.mutable_get_gpio();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_gpio"));
  return r.gpio();
}

Status SimClient::SetGpioOutput(pb::OutputLine line, bool on) {
  pb::ClientMessage m;
  m.mutable_set_gpio_output()->set_line(line);
  m.mutable_set_gpio_output()->set_on(on);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "set_gpio_output");
}

Status SimClient::SubscribeGpio() {
  pb::ClientMessage m;
  m.mutable_subscribe_gpio();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "subscribe_gpio");
}

Status SimClient::SetGamepad(const pb::SetGamepad& state) {
  pb::ClientMessage m;
  *m.mutable_set_gamepad() = state;
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "set_gamepad");
}

Result<pb::GamepadState> SimClient::GetGamepad() {
  pb::ClientMessage m;
  m.mutable_get_gamepad();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_gamepad"));
  return r.gamepad();
}

Result<bool> SimClient::DiskFull() {
  pb::ClientMessage m;
  m.mutable_get_disk_state();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_disk_state"));
  return r.disk().full();
}

Status SimClient::RegisterCart(int pid) {
  pb::ClientMessage m;
  m.mutable_register_cart()->set_pid(pid);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "register_cart");
}

Result<image::Image> SimClient::RenderAt(const camera::CameraSpec& spec,
                                         const geom::SE3d& T_world_camera, std::uint64_t seed) {
  return RenderAt(spec, T_world_camera, seed, pb::RenderSettings());
}

Result<image::Image> SimClient::RenderAt(const camera::CameraSpec& spec,
                                         const geom::SE3d& T_world_camera, std::uint64_t seed,
                                         const v1::sim::RenderSettings& settings) {
  pb::ClientMessage m;
  pb::RenderAt* r = m.mutable_render_at();
  const auto& q = T_world_camera.rotation();
  const auto& t = T_world_camera.translation();
  auto* p = r->mutable_camera_pose();
  p->set_qw(q.w());
  p->set_qx(q.x());
  p->set_qy(q.y());
  p->set_qz(q.z());
  p->set_tx(t.x());
  p->set_ty(t.y());
  p->set_tz(t.z());
  r->set_model(spec.model);
  r->set_width(spec.width);
  r->set_height(spec.height);
  for (const auto& [k, v] : spec.parameters) (*r->mutable_parameters())[k] = v;
  r->set_seed(seed);
  *r->mutable_settings() = settings;
  UniqueFd fd;
  SOI_ASSIGN_OR_RETURN(pb::Response resp, Call(m, &fd));
  SOI_RETURN_IF_ERROR(FromError(resp.error(), "render_at"));
  const pb::RenderedImage& info = resp.image();
  const std::size_t bytes =
      static_cast<std::size_t>(info.width()) * static_cast<std::size_t>(info.height()) * 3;
  if (!fd.valid() || info.bytes() != bytes)
    return Corrupt("render_at reply: expected " + std::to_string(bytes) +
                   " bytes of RGB8 in an attached buffer, got " + std::to_string(info.bytes()) +
                   (fd.valid() ? "" : " and no buffer"));
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0 || static_cast<std::size_t>(st.st_size) < bytes)
    return Corrupt("render_at reply: the shared buffer is smaller than the image");
  void* map = ::mmap(nullptr, bytes, PROT_READ, MAP_SHARED, fd.get(), 0);
  if (map == MAP_FAILED) return ErrnoStatus("mapping the rendered image", errno);
  image::Image img(info.width(), info.height(), image::PixelFormat::kRgb8);
  const std::size_t row = static_cast<std::size_t>(info.width()) * 3;
  for (int y = 0; y < info.height(); ++y)
    std::memcpy(img.row(y),
                static_cast<const std::uint8_t*>(map) + row * static_cast<std::size_t>(y), row);
  ::munmap(map, bytes);
  return img;
}

Result<pb::CameraInfo> SimClient::OpenCamera(UniqueFd* ring) {
  pb::ClientMessage m;
  m.mutable_open_camera();
  UniqueFd fd;
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m, &fd));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "open_camera"));
  if (!fd.valid()) return Corrupt("open_camera reply: no frame ring attached");
  if (ring != nullptr) *ring = std::move(fd);
  return r.camera_info();
}

Status SimClient::StartCamera(pb::CameraPixelFormat format, double exposure_us, double gain) {
  pb::ClientMessage m;
  m.mutable_start_camera()->set_format(format);
  m.mutable_start_camera()->set_exposure_us(exposure_us);
  m.mutable_start_camera()->set_gain(gain);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "start_camera");
}

Status SimClient::StopCamera() {
  pb::ClientMessage m;
  m.mutable_stop_camera();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "stop_camera");
}

Status SimClient::ReleaseFrame(std::uint32_t slot, std::uint64_t sequence) {
  pb::ClientMessage m;
  m.mutable_release_frame()->set_slot(slot);
  m.mutable_release_frame()->set_sequence(sequence);
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "release_frame");
}

Result<pb::CameraStats> SimClient::GetCameraStats() {
  pb::ClientMessage m;
  m.mutable_get_camera_stats();
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  SOI_RETURN_IF_ERROR(FromError(r.error(), "get_camera_stats"));
  return r.camera_stats();
}

Result<std::vector<pb::Event>> SimClient::TakeEvents(std::chrono::milliseconds timeout) {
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
