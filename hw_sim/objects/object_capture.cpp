#include "soi/hw_sim/objects/object_capture.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/scene/object_mesh.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::sim {

namespace {

using scene::Vec3d;

nlohmann::json PoseJson(const geom::SE3d& T) {
  const Eigen::Quaterniond q = T.rotation();
  const Vec3d t = T.translation();
  return {{"q", {q.w(), q.x(), q.y(), q.z()}}, {"t", {t.x(), t.y(), t.z()}}};
}

Status WriteMask(const std::filesystem::path& p, const std::vector<std::uint8_t>& m, int w, int h) {
  image::Image img(w, h, image::PixelFormat::kGray8);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.view().row(y)[x] =
          m[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)]
              ? 255
              : 0;
  return image::WritePng(p, img.view());
}

}  // namespace

camera::CameraSpec PinholeSpec(int width, int height, double focal_px) {
  return {
      "pinhole_radtan",
      1,
      width,
      height,
      {{"fx", focal_px}, {"fy", focal_px}, {"cx", (width - 1) / 2.0}, {"cy", (height - 1) / 2.0}}};
}

geom::SE3d LookAt(const Vec3d& eye, const Vec3d& target) {
  const Vec3d z = (target - eye).normalized();
  Vec3d x = z.cross(Vec3d::UnitZ());
  if (x.norm() < 1e-9) x = Vec3d::UnitX();
  x.normalize();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return geom::SE3d(geom::SE3d::Quat(r), eye);
}

Vec3d OnSphere(const Vec3d& c, double radius, double azimuth_deg, double elevation_deg) {
  const double a = azimuth_deg * M_PI / 180, e = elevation_deg * M_PI / 180;
  return c + radius * Vec3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
}

std::vector<geom::SE3d> RingPoses(const Vec3d& centre, int rings, int per_ring, double radius,
                                  double min_elevation_deg, double max_elevation_deg) {
  std::vector<geom::SE3d> poses;
  for (int r = 0; r < rings; ++r) {
    const double e =
        rings == 1 ? min_elevation_deg
                   : min_elevation_deg + (max_elevation_deg - min_elevation_deg) * r / (rings - 1);
    for (int k = 0; k < per_ring; ++k) {
      const double a = 360.0 * (k + 0.5 * (r % 2)) / per_ring;
      poses.push_back(LookAt(OnSphere(centre, radius, a, e), centre));
    }
  }
  return poses;
}

Status ObjectCaptureOptions::Validate() const {
  if (object.empty()) return InvalidArgument("object capture: --object names the scene object");
  if (width < 16 || height < 16 || width > 8192 || height > 8192)
    return InvalidArgument("object capture: size must be 16..8192 on each side");
  if (!(focal_px > 0)) return InvalidArgument("object capture: focal_px must be positive");
  if (rings < 1 || per_ring < 3)
    return InvalidArgument("object capture: at least 1 ring of 3 cameras");
  if (!(radius_m > 0) || !(user_distance_m > 0))
    return InvalidArgument("object capture: distances must be positive");
  if (!(min_elevation_deg > -89 && max_elevation_deg < 89 &&
        min_elevation_deg <= max_elevation_deg))
    return InvalidArgument("object capture: elevations must lie in (-89, 89), min <= max");
  if (users < 0) return InvalidArgument("object capture: users must be >= 0");
  if (samples_per_pixel < 1) return InvalidArgument("object capture: samples_per_pixel >= 1");
  return rough.Validate();
}

Status CaptureObject(const scene::Scene& scene, const ObjectCaptureOptions& o,
                     const std::filesystem::path& dir,
                     const std::function<void(int, int)>& on_image) {
  SOI_RETURN_IF_ERROR(o.Validate());
  int index = -1;
  std::string names;
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    if (scene.objects[k].name == o.object) index = static_cast<int>(k);
    names += (names.empty() ? "" : ", ") + scene.objects[k].name;
  }
  if (index < 0) {
    return NotFound(fmt::format("object capture: no object '{}' in scene '{}' (it has: {})",
                                o.object, scene.name, names.empty() ? "none" : names));
  }
  std::error_code ec;
  for (const char* sub : {"views", "users", "truth"}) {
    std::filesystem::create_directories(dir / sub, ec);
    if (ec) return IoError("cannot create " + (dir / sub).string() + ": " + ec.message());
  }
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<SceneRenderer> full, SceneRenderer::Create(scene));
  scene::Scene without = scene;
  without.objects.erase(without.objects.begin() + index);
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<SceneRenderer> env, SceneRenderer::Create(without));
  SOI_ASSIGN_OR_RETURN(scene::TriangleMesh truth_mesh,
                       scene::ObjectMeshWorld(scene.objects[static_cast<std::size_t>(index)]));
  RoughMeshOptions ro = o.rough;
  RoughMeshReport report;
  SOI_ASSIGN_OR_RETURN(scene::TriangleMesh rough, DegradeMesh(truth_mesh, ro, &report));
  SOI_RETURN_IF_ERROR(scene::WriteObj(dir / "rough.obj", rough));
  SOI_RETURN_IF_ERROR(scene::WriteObj(dir / "truth" / "true.obj", truth_mesh));
  {
    std::ofstream rep(dir / "truth" / "rough.txt");
    rep << report.ToString() << "\n";
  }
  const auto [lo, hi] = scene::Bounds(truth_mesh);
  const Vec3d centre = 0.5 * (lo + hi);
  const camera::CameraSpec spec = PinholeSpec(o.width, o.height, o.focal_px);
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<camera::CameraModel> cam, camera::CreateCameraModel(spec));
  RenderOptions rop;
  rop.samples_per_pixel = o.samples_per_pixel;
  const SurfaceId me{SurfaceKind::kObject, static_cast<std::uint32_t>(index)};
  const int total = o.rings * o.per_ring + o.users;
  int done = 0;
  nlohmann::json j = {{"format", "soi-object-capture"},
                      {"version", 1},
                      {"scene", scene.name},
                      {"object", o.object},
                      {"poses", "simulator truth (an oracle: no estimated poses yet)"},
                      {"camera", camera::CameraSpecToJson(spec)},
                      {"rough_mesh", "rough.obj"},
                      {"views", nlohmann::json::array()},
                      {"users", nlohmann::json::array()}};
  auto mask_of = [&](const RenderedFrame& f) {
    std::vector<std::uint8_t> m(f.ids.size());
    for (std::size_t i = 0; i < m.size(); ++i) m[i] = SurfaceId::Unpack(f.ids[i]) == me;
    return m;
  };
  for (const geom::SE3d& T : RingPoses(centre, o.rings, o.per_ring, o.radius_m, o.min_elevation_deg,
                                       o.max_elevation_deg)) {
    RenderedFrame f;
    SOI_RETURN_IF_ERROR(full->Render(*cam, T, rop, &f));
    const std::string name = fmt::format("view_{:03d}", static_cast<int>(j["views"].size()));
    SOI_RETURN_IF_ERROR(image::WritePng(dir / "views" / (name + ".png"), f.rgb.view()));
    SOI_RETURN_IF_ERROR(
        WriteMask(dir / "truth" / (name + "_mask.png"), mask_of(f), o.width, o.height));
    j["views"].push_back({{"image", "views/" + name + ".png"}, {"T_world_camera", PoseJson(T)}});
    if (on_image) on_image(++done, total);
  }
  for (int u = 0; u < o.users; ++u) {
    const double a = 360.0 * (u + 0.25) / std::max(o.users, 1);
    const geom::SE3d T =
        LookAt(OnSphere(centre, o.user_distance_m, a, o.user_elevation_deg), centre);
    RenderedFrame f, b;
    SOI_RETURN_IF_ERROR(full->Render(*cam, T, rop, &f));
    SOI_RETURN_IF_ERROR(env->Render(*cam, T, rop, &b));
    const std::vector<std::uint8_t> m = mask_of(f);
    image::Image ar = b.rgb;
    for (int y = 0; y < o.height; ++y)
      for (int x = 0; x < o.width; ++x)
        if (m[static_cast<std::size_t>(y) * static_cast<std::size_t>(o.width) +
              static_cast<std::size_t>(x)])
          std::copy_n(f.rgb.view().row(y) + 3 * x, 3, ar.view().row(y) + 3 * x);
    const std::string name = fmt::format("user_{:03d}", u);
    SOI_RETURN_IF_ERROR(image::WritePng(dir / "users" / (name + ".png"), b.rgb.view()));
    SOI_RETURN_IF_ERROR(image::WritePng(dir / "truth" / (name + "_ar.png"), ar.view()));
    SOI_RETURN_IF_ERROR(WriteMask(dir / "truth" / (name + "_mask.png"), m, o.width, o.height));
    j["users"].push_back({{"image", "users/" + name + ".png"}, {"T_world_camera", PoseJson(T)}});
    if (on_image) on_image(++done, total);
  }
  std::ofstream out(dir / "capture.json");
  out << j.dump(2) << "\n";
  if (!out) return IoError("cannot write " + (dir / "capture.json").string());
  return Status::Ok();
}

}  // namespace soi::sim
