#include "soi/host/vdgm/capture_file.hpp"

#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/image/png.hpp"

namespace soi::vdgm {

namespace {

Result<geom::SE3d> ReadPose(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("q") || !j.contains("t"))
    return ParseError(where + ": expected {\"q\": [w, x, y, z], \"t\": [x, y, z]}");
  const nlohmann::json& q = j["q"];
  const nlohmann::json& t = j["t"];
  if (!q.is_array() || q.size() != 4 || !t.is_array() || t.size() != 3)
    return ParseError(where + ": q has 4 numbers, t 3");
  double v[7];
  for (std::size_t i = 0; i < 7; ++i) {
    const nlohmann::json& e = i < 4 ? q[i] : t[i - 4];
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      return ParseError(fmt::format("{}.{}[{}]: expected a finite number", where, i < 4 ? "q" : "t",
                                    i < 4 ? i : i - 4));
    v[i] = e.get<double>();
  }
  const Eigen::Quaterniond quat(v[0], v[1], v[2], v[3]);
  if (quat.norm() < 1e-9) return ParseError(where + ".q: the zero quaternion");
  return geom::SE3d(quat.normalized(), geom::Vec3d(v[4], v[5], v[6]));
}

Result<image::Image> ReadRgb(const std::filesystem::path& p) {
  SOI_ASSIGN_OR_RETURN(image::Image img, image::ReadPng(p));
  if (img.format() != image::PixelFormat::kRgb8)
    return InvalidArgument(p.string() + ": expected an RGB PNG, got " +
                           image::PixelFormatName(img.format()));
  return img;
}

std::string Str(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

}  // namespace

Result<ObjectCapture> LoadObjectCapture(const std::filesystem::path& dir) {
  const std::filesystem::path file = dir / "capture.json";
  std::ifstream in(file);
  if (!in) return NotFound(file.string() + ": no capture.json (soi-sim object-capture writes one)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return ParseError(file.string() + ": " + e.what());
  }
  const std::string w = file.string();
  if (!j.is_object() || j.value("format", "") != "soi-object-capture")
    return ParseError(w + ": format: expected \"soi-object-capture\"");
  if (j.value("version", 0) != 1)
    return Unsupported(w + ": version " + std::to_string(j.value("version", 0)) + " (expected 1)");
  ObjectCapture c;
  c.dir = dir;
  c.object = Str(j, "object");
  c.poses = Str(j, "poses");
  SOI_ASSIGN_OR_RETURN(
      c.camera, camera::CameraSpecFromJson(j.value("camera", nlohmann::json()), w + ": camera"));
  if (Result<std::unique_ptr<camera::CameraModel>> m = camera::CreateCameraModel(c.camera); !m.ok())
    return m.status().WithContext(w + ": camera");
  const std::string mesh = Str(j, "rough_mesh");
  if (mesh.empty()) return ParseError(w + ": rough_mesh: expected the mesh file's name");
  SOI_ASSIGN_OR_RETURN(c.rough, scene::ReadObj(dir / mesh));
  for (const char* key : {"views", "users"}) {
    if (!j.contains(key) || !j[key].is_array())
      return ParseError(w + ": " + key + ": expected an array");
  }
  for (std::size_t i = 0; i < j["views"].size(); ++i) {
    const std::string where = fmt::format("{}: views[{}]", w, i);
    const nlohmann::json& v = j["views"][i];
    InputView iv;
    iv.camera = c.camera;
    SOI_ASSIGN_OR_RETURN(iv.T_world_camera, ReadPose(v.value("T_world_camera", nlohmann::json()),
                                                     where + ".T_world_camera"));
    const std::string img = v.is_object() ? Str(v, "image") : "";
    if (img.empty()) return ParseError(where + ".image: expected a file name");
    SOI_ASSIGN_OR_RETURN(iv.rgb, ReadRgb(dir / img));
    if (iv.rgb.width() != c.camera.width || iv.rgb.height() != c.camera.height)
      return InvalidArgument(fmt::format("{}: {} is {}x{}, the camera {}x{}", where, img,
                                         iv.rgb.width(), iv.rgb.height(), c.camera.width,
                                         c.camera.height));
    c.views.push_back(std::move(iv));
  }
  if (c.views.empty()) return ParseError(w + ": views: none");
  for (std::size_t i = 0; i < j["users"].size(); ++i) {
    const std::string where = fmt::format("{}: users[{}]", w, i);
    const nlohmann::json& v = j["users"][i];
    UserCamera u;
    SOI_ASSIGN_OR_RETURN(u.T_world_camera, ReadPose(v.value("T_world_camera", nlohmann::json()),
                                                    where + ".T_world_camera"));
    const std::string img = v.is_object() ? Str(v, "image") : "";
    if (img.empty()) return ParseError(where + ".image: expected a file name");
    SOI_ASSIGN_OR_RETURN(u.background, ReadRgb(dir / img));
    u.name = std::filesystem::path(img).stem().string();
    c.users.push_back(std::move(u));
  }
  return c;
}

}  // namespace soi::vdgm
