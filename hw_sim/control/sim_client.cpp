#include "soi/hw_sim/sim_client.hpp"

#include <sys/mman.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>

namespace soi::sim {

namespace pb = ::soi::v1::sim;

namespace {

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
  return ConnectAs<SimClient>(path, client_name, reply_timeout);
}

Result<std::int64_t> SimClient::StepTo(std::int64_t t_ns) {
  SOI_ASSIGN_OR_RETURN(const pb::Time t, AdvanceTo(t_ns));
  return t.now_ns();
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

Status SimClient::SetGamepad(const pb::SetGamepad& state) {
  pb::ClientMessage m;
  *m.mutable_set_gamepad() = state;
  SOI_ASSIGN_OR_RETURN(pb::Response r, Call(m));
  return FromError(r.error(), "set_gamepad");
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
  if (!fd.valid() || info.bytes() != bytes) {
    return Corrupt("render_at reply: expected " + std::to_string(bytes) +
                   " bytes of RGB8 in an attached buffer, got " + std::to_string(info.bytes()) +
                   (fd.valid() ? "" : " and no buffer"));
  }
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0 || static_cast<std::size_t>(st.st_size) < bytes)
    return Corrupt("render_at reply: the shared buffer is smaller than the image");
  void* map = ::mmap(nullptr, bytes, PROT_READ, MAP_SHARED, fd.get(), 0);
  if (map == MAP_FAILED) return ErrnoStatus("mapping the rendered image", errno);
  image::Image img(info.width(), info.height(), image::PixelFormat::kRgb8);
  const std::size_t row = static_cast<std::size_t>(info.width()) * 3;
  for (int y = 0; y < info.height(); ++y) {
    std::memcpy(img.row(y),
                static_cast<const std::uint8_t*>(map) + row * static_cast<std::size_t>(y), row);
  }
  ::munmap(map, bytes);
  return img;
}

}  // namespace soi::sim
