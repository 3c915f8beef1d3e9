#include "soi/hw_sim/control/control_server.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <map>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/log.hpp"
#include "soi/hw_sim/frames/frame_stream.hpp"
#include "soi/hw_sim/render/renderer.hpp"
#include "soi/v1/sim.pb.h"

namespace soi::sim {

namespace pb = ::soi::v1::sim;
using hal::InputLine;
using hal::OutputLine;

namespace {

void ToProto(const geom::SE3d& p, ::soi::v1::Pose3* out) {
  out->set_qw(p.rotation().w());
  out->set_qx(p.rotation().x());
  out->set_qy(p.rotation().y());
  out->set_qz(p.rotation().z());
  out->set_tx(p.translation().x());
  out->set_ty(p.translation().y());
  out->set_tz(p.translation().z());
}

Result<geom::SE3d> FromProto(const ::soi::v1::Pose3& p, const char* field) {
  const geom::SE3d::Quat q(p.qw(), p.qx(), p.qy(), p.qz());
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-9)
    return InvalidArgument(std::string(field) + ": quaternion is zero or not finite");
  const geom::Vec3d t(p.tx(), p.ty(), p.tz());
  if (!t.allFinite()) return InvalidArgument(std::string(field) + ": translation is not finite");
  return geom::SE3d(q, t);
}

pb::ErrorCode ToProto(StatusCode c) {
  switch (c) {
    case StatusCode::kOk: return pb::ERROR_CODE_NONE;
    case StatusCode::kInvalidArgument:
    case StatusCode::kParseError: return pb::ERROR_CODE_INVALID_ARGUMENT;
    case StatusCode::kNotFound: return pb::ERROR_CODE_NOT_FOUND;
    case StatusCode::kFailedPrecondition: return pb::ERROR_CODE_FAILED_PRECONDITION;
    case StatusCode::kUnsupported: return pb::ERROR_CODE_UNSUPPORTED;
    case StatusCode::kUnavailable: return pb::ERROR_CODE_UNAVAILABLE;
    default: return pb::ERROR_CODE_INTERNAL;
  }
}

ControlReply Serialize(const pb::ServerMessage& m) {
  ControlReply r;
  m.SerializeToString(&r.bytes);
  return r;
}

ControlReply ErrorReply(std::uint64_t id, pb::ErrorCode code, const std::string& message) {
  pb::ServerMessage m;
  m.mutable_response()->set_id(id);
  m.mutable_response()->mutable_error()->set_code(code);
  m.mutable_response()->mutable_error()->set_message(message);
  return Serialize(m);
}

// Zero fields keep the renderer's defaults.
RenderOptions FromProto(const pb::RenderSettings& r) {
  RenderOptions o;
  if (r.samples_per_pixel() != 0) o.samples_per_pixel = r.samples_per_pixel();
  o.read_noise = r.read_noise();
  o.shot_noise = r.shot_noise();
  o.vignetting = r.vignetting();
  if (r.gain() != 0) o.gain = r.gain();
  if (r.shutter() != 0) o.shutter = r.shutter();
  return o;
}

void ToProto(const RenderOptions& o, pb::RenderSettings* r) {
  r->set_samples_per_pixel(o.samples_per_pixel);
  r->set_read_noise(o.read_noise);
  r->set_shot_noise(o.shot_noise);
  r->set_vignetting(o.vignetting);
  r->set_gain(o.gain);
  r->set_shutter(o.shutter);
}

}  // namespace

ControlReply ControlDispatcher::Handle(Connection& conn, std::span<const std::uint8_t> packet,
                                       std::size_t full_size) {
  if (full_size > kMaxRequestBytes || full_size > packet.size()) {
    return ErrorReply(0, pb::ERROR_CODE_TOO_LARGE,
                      "request of " + std::to_string(full_size) + " bytes: at most " +
                          std::to_string(kMaxRequestBytes) + " accepted");
  }
  pb::ClientMessage req;
  if (!req.ParseFromArray(packet.data(), static_cast<int>(packet.size()))) {
    return ErrorReply(
        0, pb::ERROR_CODE_MALFORMED,
        "request of " + std::to_string(packet.size()) + " bytes is not a soi.v1.sim.ClientMessage");
  }
  const std::uint64_t id = req.id();
  pb::ServerMessage out;
  pb::Response* resp = out.mutable_response();
  bool events_for_all = false;  // set by a step (see ControlReply)
  resp->set_id(id);
  resp->mutable_error()->set_code(pb::ERROR_CODE_NONE);
  auto fail = [&](pb::ErrorCode code, const std::string& msg) { return ErrorReply(id, code, msg); };
  auto fail_status = [&](const Status& s) {
    return ErrorReply(id, ToProto(s.code()), s.message());
  };
  UniqueFd attached;
  const bool gpio_request = req.request_case() == pb::ClientMessage::kGetGpio ||
                            req.request_case() == pb::ClientMessage::kSetGpioOutput ||
                            req.request_case() == pb::ClientMessage::kSubscribeGpio;
  if (gpio_request && world_.gpio()->lost()) {
    return fail(pb::ERROR_CODE_UNAVAILABLE, "gpio: the GPIO lines are gone (failure gpio lost)");
  }

  switch (req.request_case()) {
    case pb::ClientMessage::kHello: {
      if (req.hello().protocol_version() != pb::PROTOCOL_VERSION_CURRENT) {
        return fail(pb::ERROR_CODE_UNSUPPORTED,
                    "hello: protocol version " + std::to_string(req.hello().protocol_version()) +
                        ", this simulator speaks " + std::to_string(pb::PROTOCOL_VERSION_CURRENT));
      }
      pb::HelloReply* h = resp->mutable_hello();
      h->set_protocol_version(pb::PROTOCOL_VERSION_CURRENT);
      h->set_scene_name(world_.scene().name);
      h->set_lockstep(world_.lockstep());
      h->set_physics_tick_ns(world_.options().physics_tick_ns);
      h->set_drive_slave_id(world_.options().drive_slave_id);
      for (int sid : world_.drive_slave_ids()) h->add_drive_slave_ids(sid);
      break;
    }
    case pb::ClientMessage::kGetTime:
      resp->mutable_time()->set_now_ns(world_.now_ns());
      if (frames_ != nullptr)
        resp->mutable_time()->set_frame_sequence_end(frames_->notice_sequence_end());
      break;
    case pb::ClientMessage::kStepTo:
    case pb::ClientMessage::kStepBy: {
      if (!world_.lockstep()) {
        return fail(pb::ERROR_CODE_FAILED_PRECONDITION,
                    "step: the simulator runs in real time (start it with --lockstep)");
      }
      const std::int64_t now = world_.now_ns();
      const bool by = req.request_case() == pb::ClientMessage::kStepBy;
      const std::int64_t arg = by ? req.step_by().dt_ns() : req.step_to().t_ns();
      if (by && arg < 0) return fail(pb::ERROR_CODE_INVALID_ARGUMENT, "step_by: dt_ns < 0");
      const std::int64_t jump = by ? arg : arg - now;
      if (jump > kMaxStepNs) {
        return fail(pb::ERROR_CODE_INVALID_ARGUMENT,
                    std::string(by ? "step_by.dt_ns" : "step_to.t_ns") + ": a jump of " +
                        std::to_string(jump) + " ns, at most " + std::to_string(kMaxStepNs) +
                        " per request");
      }
      const std::int64_t target = now + std::max<std::int64_t>(jump, 0);
      const std::int64_t reached =
          frames_ != nullptr ? frames_->AdvanceWorldTo(target) : world_.AdvanceTo(target);
      resp->mutable_time()->set_now_ns(reached);
      if (frames_ != nullptr)
        resp->mutable_time()->set_frame_sequence_end(frames_->notice_sequence_end());
      events_for_all = true;
      break;
    }
    case pb::ClientMessage::kGetTruthPose: {
      Result<TruthSample> s = req.get_truth_pose().now()
                                  ? Result<TruthSample>(world_.Truth())
                                  : world_.TruthAt(req.get_truth_pose().t_ns());
      if (!s.ok()) return fail_status(s.status());
      pb::TruthPose* t = resp->mutable_truth_pose();
      t->set_t_ns(s->t_ns);
      t->mutable_cart()->set_x(s->cart.x);
      t->mutable_cart()->set_y(s->cart.y);
      t->mutable_cart()->set_theta(s->cart.theta);
      ToProto(s->camera, t->mutable_camera());
      t->set_left_rpm(s->left_rpm);
      t->set_right_rpm(s->right_rpm);
      t->set_left_wheel_rad(s->left_wheel_rad);
      t->set_right_wheel_rad(s->right_wheel_rad);
      t->set_drive_stop_command_ns(world_.drive().last_stop_command_ns());
      break;
    }
    case pb::ClientMessage::kInjectFault: {
      const Status s = world_.Inject(req.inject_fault().text());
      if (!s.ok()) return fail_status(s);
      break;
    }
    case pb::ClientMessage::kGetGpio: {
      auto bank = world_.gpio();
      pb::GpioState* g = resp->mutable_gpio();
      for (InputLine l : {InputLine::kEstop, InputLine::kBumperFront, InputLine::kBumperRear})
        g->add_inputs(bank->input(l));
      for (OutputLine l :
           {OutputLine::kStatusLed, OutputLine::kBeeper, OutputLine::kFiducialLights}) {
        g->add_outputs(bank->output(l));
        g->add_output_rises(bank->output_rises(l));
      }
      break;
    }
    case pb::ClientMessage::kSetGpioOutput: {
      const int line = req.set_gpio_output().line();
      if (line < 0 || line > 2) {
        return fail(pb::ERROR_CODE_INVALID_ARGUMENT,
                    "set_gpio_output.line: " + std::to_string(line) + ", expected 0..2");
      }
      world_.gpio()->SetOutput(static_cast<OutputLine>(line), req.set_gpio_output().on());
      break;
    }
    case pb::ClientMessage::kSubscribeGpio:
      if (conn.gpio_subscriber < 0) conn.gpio_subscriber = world_.gpio()->Subscribe();
      break;
    case pb::ClientMessage::kSetGamepad: {
      const pb::SetGamepad& g = req.set_gamepad();
      if (g.axes_size() != 0 && g.axes_size() != 4) {
        return fail(pb::ERROR_CODE_INVALID_ARGUMENT,
                    "set_gamepad.axes: " + std::to_string(g.axes_size()) + " values, expected 4");
      }
      std::array<double, 4> axes{};
      for (int i = 0; i < g.axes_size(); ++i) {
        if (!std::isfinite(g.axes(i))) {
          return fail(pb::ERROR_CODE_INVALID_ARGUMENT,
                      "set_gamepad.axes[" + std::to_string(i) + "] is not finite");
        }
        axes[static_cast<std::size_t>(i)] = g.axes(i);
      }
      auto pad = world_.gamepad();
      pad->SetConnected(g.connected());
      pad->SetAxes(axes);
      pad->SetButtons(g.buttons());
      pad->SetDeadman(g.deadman());
      break;
    }
    case pb::ClientMessage::kGetGamepad: {
      const hal::GamepadState s = world_.gamepad()->Snapshot();
      pb::GamepadState* g = resp->mutable_gamepad();
      g->set_connected(s.connected);
      g->set_stamp_ns(s.stamp_ns);
      for (double a : s.axes) g->add_axes(a);
      g->set_buttons(s.buttons);
      g->set_deadman(s.deadman);
      break;
    }
    case pb::ClientMessage::kGetDiskState:
      resp->mutable_disk()->set_full(world_.disk().full);
      break;
    case pb::ClientMessage::kRegisterCart:
      if (req.register_cart().pid() <= 0) {
        return fail(pb::ERROR_CODE_INVALID_ARGUMENT,
                    "register_cart.pid: " + std::to_string(req.register_cart().pid()) +
                        ", expected a process id > 0");
      }
      world_.RegisterCartProcess(req.register_cart().pid());
      break;
    case pb::ClientMessage::kRenderAt: {
      const pb::RenderAt& r = req.render_at();
      if (renderer_ == nullptr)
        return fail(pb::ERROR_CODE_UNSUPPORTED, "render_at: this simulator has no renderer");
      if (r.width() <= 0 || r.height() <= 0 || r.width() > kMaxRenderSide ||
          r.height() > kMaxRenderSide) {
        return fail(pb::ERROR_CODE_INVALID_ARGUMENT,
                    "render_at: size " + std::to_string(r.width()) + " x " +
                        std::to_string(r.height()) + ", expected 1.." +
                        std::to_string(kMaxRenderSide) + " per side");
      }
      Result<geom::SE3d> pose = FromProto(r.camera_pose(), "render_at.camera_pose");
      if (!pose.ok()) return fail_status(pose.status());
      camera::CameraSpec spec;
      spec.model = r.model();
      spec.width = r.width();
      spec.height = r.height();
      spec.parameters = std::map<std::string, double>(r.parameters().begin(), r.parameters().end());
      auto model = camera::CreateCameraModel(spec);
      if (!model.ok()) return fail_status(model.status().WithContext("render_at"));
      RenderOptions options = FromProto(r.settings());
      options.seed = r.seed();
      if (Status v = options.Validate(); !v.ok())
        return fail_status(v.WithContext("render_at.settings"));
      RenderedFrame frame;
      const Status s = renderer_->Render(**model, *pose, options, &frame);
      if (!s.ok()) return fail_status(s.WithContext("render_at"));
      // Tightly packed rows for the client.
      const std::size_t row = static_cast<std::size_t>(frame.rgb.width()) * 3;
      std::vector<std::uint8_t> pixels(row * static_cast<std::size_t>(frame.rgb.height()));
      for (int y = 0; y < frame.rgb.height(); ++y)
        std::memcpy(pixels.data() + row * static_cast<std::size_t>(y), frame.rgb.row(y), row);
      auto fd = MakeSharedBuffer("soi-sim-render", pixels.data(), pixels.size());
      if (!fd.ok()) return fail_status(fd.status());
      attached = std::move(fd).value();
      resp->mutable_image()->set_width(frame.rgb.width());
      resp->mutable_image()->set_height(frame.rgb.height());
      resp->mutable_image()->set_bytes(pixels.size());
      break;
    }
    case pb::ClientMessage::kOpenCamera:
    case pb::ClientMessage::kStartCamera:
    case pb::ClientMessage::kStopCamera:
    case pb::ClientMessage::kReleaseFrame:
    case pb::ClientMessage::kGetCameraStats: {
      if (frames_ == nullptr)
        return fail(pb::ERROR_CODE_UNSUPPORTED, "camera: this simulator has no frame stream");
      if (req.request_case() == pb::ClientMessage::kOpenCamera) {
        if (!conn.camera && !frames_->Claim()) {
          return fail(pb::ERROR_CODE_FAILED_PRECONDITION,
                      "open_camera: another connection holds the camera");
        }
        conn.camera = true;
        UniqueFd dup(::fcntl(frames_->ring_fd(), F_DUPFD_CLOEXEC, 0));
        if (!dup.valid()) return fail(pb::ERROR_CODE_INTERNAL, "open_camera: dup failed");
        attached = std::move(dup);
        const FrameStreamOptions& o = frames_->options();
        pb::CameraInfo* info = resp->mutable_camera_info();
        info->set_width(o.width);
        info->set_height(o.height);
        info->set_rate_hz(o.rate_hz);
        info->set_slot_count(o.slots);
        info->set_ring_bytes(frames_->ring_bytes());
        info->set_model(frames_->spec().model);
        for (const auto& [k, v] : frames_->spec().parameters) (*info->mutable_parameters())[k] = v;
        ToProto(o.render, info->mutable_render());
        info->set_default_exposure_us(o.default_exposure_us);
        info->set_default_gain(o.default_gain);
        info->set_scripted(world_.scripted());
        info->set_render_ahead(frames_->render_ahead());
        break;
      }
      if (!conn.camera) {
        return fail(pb::ERROR_CODE_FAILED_PRECONDITION,
                    "camera: this connection has not opened the camera (open_camera)");
      }
      if (req.request_case() == pb::ClientMessage::kStartCamera) {
        const pb::StartCamera& c = req.start_camera();
        RingPixelFormat format = RingPixelFormat::kRgb24;
        if (c.format() == pb::CAMERA_PIXEL_FORMAT_GRAY8) {
          format = RingPixelFormat::kGray8;
        } else if (c.format() != pb::CAMERA_PIXEL_FORMAT_RGB24 &&
                   c.format() != pb::CAMERA_PIXEL_FORMAT_UNSPECIFIED) {
          return fail(
              pb::ERROR_CODE_INVALID_ARGUMENT,
              "start_camera.format: " + std::to_string(c.format()) + ", expected RGB24 or GRAY8");
        }
        const FrameStreamOptions& o = frames_->options();
        const Status s =
            frames_->Start(format, c.exposure_us() == 0 ? o.default_exposure_us : c.exposure_us(),
                           c.gain() == 0 ? o.default_gain : c.gain());
        if (!s.ok()) return fail_status(s);
      } else if (req.request_case() == pb::ClientMessage::kStopCamera) {
        frames_->Stop();
      } else if (req.request_case() == pb::ClientMessage::kReleaseFrame) {
        const Status s =
            frames_->Release(req.release_frame().slot(), req.release_frame().sequence());
        if (!s.ok()) return fail_status(s);
      } else {
        const FrameStats st = frames_->stats();
        pb::CameraStats* c = resp->mutable_camera_stats();
        c->set_captured(st.captured);
        c->set_delivered(st.delivered);
        c->set_dropped_ring_full(st.dropped_ring_full);
        c->set_dropped_fault(st.dropped_fault);
        c->set_black(st.black);
        c->set_garbage(st.garbage);
        c->set_stalled(st.stalled);
        c->set_late(st.late);
        c->set_released(st.released);
        c->set_cache_hits(frames_->cache_hits());
      }
      break;
    }
    case pb::ClientMessage::REQUEST_NOT_SET:
      return fail(pb::ERROR_CODE_UNSUPPORTED,
                  "request " + std::to_string(id) + " carries no (known) request");
  }
  ControlReply reply = Serialize(out);
  reply.fd = std::move(attached);
  reply.events_for_all = events_for_all;
  return reply;
}

std::vector<std::string> ControlDispatcher::PendingEvents(Connection& conn) {
  std::vector<std::string> out;
  if (conn.camera && frames_ != nullptr) {
    for (const FrameNotice& f : frames_->TakeNotices()) {
      pb::ServerMessage m;
      pb::FrameReady* e = m.mutable_event()->mutable_frame_ready();
      e->set_slot(f.slot);
      e->set_sequence(f.sequence);
      e->set_stamp_ns(f.stamp_ns);
      e->set_width(f.width);
      e->set_height(f.height);
      e->set_format(f.format == RingPixelFormat::kGray8 ? pb::CAMERA_PIXEL_FORMAT_GRAY8
                                                        : pb::CAMERA_PIXEL_FORMAT_RGB24);
      e->set_exposure_us(f.exposure_us);
      e->set_gain(f.gain);
      e->set_black(f.black);
      e->set_seed(f.seed);
      ToProto(f.camera, e->mutable_camera_pose());
      out.push_back(m.SerializeAsString());
    }
  }
  if (conn.gpio_subscriber < 0) return out;
  for (const hal::GpioEvent& e : world_.gpio()->TakeEvents(conn.gpio_subscriber, 0)) {
    pb::ServerMessage m;
    pb::GpioEvent* g = m.mutable_event()->mutable_gpio();
    g->set_line(static_cast<pb::InputLine>(static_cast<int>(e.line)));
    g->set_active(e.active);
    g->set_stamp_ns(e.stamp_ns);
    out.push_back(m.SerializeAsString());
  }
  return out;
}

// ---------------------------------------------------------------- server

ControlServer::ControlServer(World& world, const SceneRenderer* renderer, FrameStream* frames)
    : dispatcher_(world, renderer, frames) {}

ControlServer::~ControlServer() {
  Stop();
}

Status ControlServer::Start(const std::string& path) {
  SOI_ASSIGN_OR_RETURN(listen_, ListenSeqPacket(path, "control socket"));
  wake_.reset(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK));
  if (!wake_.valid()) return ErrnoStatus("eventfd", errno);
  path_ = path;
  thread_ = std::thread([this] { Loop(); });
  return Status::Ok();
}

bool ControlDispatcher::GpioGone(const Connection& conn) const {
  return conn.gpio_subscriber >= 0 && !world_.gpio()->alive(conn.gpio_subscriber);
}

void ControlDispatcher::Release(Connection& conn) {
  if (conn.gpio_subscriber >= 0) world_.gpio()->Unsubscribe(conn.gpio_subscriber);
  conn.gpio_subscriber = -1;
  if (conn.camera && frames_ != nullptr) frames_->Unclaim();
  conn.camera = false;
}

void ControlServer::Stop() {
  if (thread_.joinable()) {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_.get(), &one, sizeof(one));
    thread_.join();
  }
  if (listen_.valid()) {
    listen_.reset();
    ::unlink(path_.c_str());
  }
  wake_.reset();
}

void ControlServer::Loop() {
  auto log = GetLogger("sim.control");
  struct Client {
    UniqueFd fd;
    ControlDispatcher::Connection conn;
  };
  std::vector<Client> clients;
  // Events go out before each reply, and at least every poll interval.
  constexpr int kPollMs = 5;
  auto send_events = [&](Client& c) {
    bool ok = true;
    for (const std::string& e : dispatcher_.PendingEvents(c.conn))
      ok = ok && SendPacket(c.fd.get(), e).ok();
    return ok;
  };
  for (;;) {
    std::vector<int> client_fds;
    client_fds.reserve(clients.size());
    for (const Client& c : clients) client_fds.push_back(c.fd.get());
    Result<ServerPoll> polled = PollServer(wake_.get(), listen_.get(), client_fds, kPollMs);
    if (!polled.ok()) {
      log->error("control socket: {}", polled.status().ToString());
      break;
    }
    if (polled->woken) break;
    if (polled->accepted.valid()) clients.push_back({std::move(polled->accepted), {}});
    std::vector<bool> drop(clients.size(), false);
    for (std::size_t i = 0; i < client_fds.size(); ++i) {
      Client& c = clients[i];
      Packet p;
      switch (ReadClient(c.fd.get(), polled->client_events[i], kMaxRequestBytes, &p)) {
        case ClientReady::kPacket: {
          ControlReply r = dispatcher_.Handle(c.conn, p.bytes, p.full_size);
          if (r.events_for_all) {
            for (std::size_t j = 0; j < client_fds.size(); ++j)
              if (j != i && !send_events(clients[j])) drop[j] = true;
          }
          if (!send_events(c) || !SendPacket(c.fd.get(), r.bytes, r.fd.get()).ok()) drop[i] = true;
          break;
        }
        case ClientReady::kGone: drop[i] = true; break;
        case ClientReady::kNothing:
          if (!send_events(c)) drop[i] = true;
          break;
      }
      // A GPIO client whose lines were lost loses its connection, as a process holding an
      // unplugged GPIO chip's lines sees its reads fail.
      if (dispatcher_.GpioGone(c.conn)) drop[i] = true;
    }
    for (std::size_t i = clients.size(); i-- > 0;) {
      if (!drop[i]) continue;
      // Release what the connection held in the world, or its GPIO queue grows forever.
      dispatcher_.Release(clients[i].conn);
      clients.erase(clients.begin() + static_cast<std::ptrdiff_t>(i));
    }
  }
}

}  // namespace soi::sim
