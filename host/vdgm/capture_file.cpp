#include "soi/host/vdgm/capture_file.hpp"

#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/image/metrics.hpp"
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

Result<CloseUpScore> ScoreCloseUp(const image::Image& ar, const std::vector<float>& alpha,
                                  const image::Image& truth_ar,
                                  const std::vector<std::uint8_t>& truth_mask) {
  const int w = ar.width(), h = ar.height();
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (truth_ar.width() != w || truth_ar.height() != h || alpha.size() != n ||
      truth_mask.size() != n)
    return InvalidArgument(
        fmt::format("score: AR image {}x{}, truth {}x{}, alpha {}, mask {} values", w, h,
                    truth_ar.width(), truth_ar.height(), alpha.size(), truth_mask.size()));
  cv::Mat mask(h, w, CV_8UC1, const_cast<std::uint8_t*>(truth_mask.data()));
  cv::Mat bin = mask > 0, region, inner, edge;
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, {17, 17});
  cv::dilate(bin, region, k);
  cv::erode(bin, inner, k);
  cv::erode(bin, edge, cv::Mat::ones(3, 3, CV_8UC1));
  edge = bin - edge;
  CloseUpScore s;
  s.silhouette_px = cv::countNonZero(edge);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!region.at<std::uint8_t>(y, x) || inner.at<std::uint8_t>(y, x)) continue;
      const bool fg = alpha[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                            static_cast<std::size_t>(x)] >= 0.5f;
      s.boundary_errors += fg != (bin.at<std::uint8_t>(y, x) != 0);
    }
  }
  if (cv::countNonZero(region) == 0) return InvalidArgument("score: the object is not in the view");
  auto as_image = [&](const cv::Mat& m) {
    image::Image img(w, h, image::PixelFormat::kGray8);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) img.view().row(y)[x] = m.at<std::uint8_t>(y, x);
    return img;
  };
  const image::Image rmask = as_image(region);
  image::PsnrOptions po;
  po.mask = rmask.view();
  SOI_ASSIGN_OR_RETURN(image::PsnrResult p, image::ComputePsnr(ar.view(), truth_ar.view(), po));
  s.psnr_db = p.psnr;
  // SSIM counts a window only when it lies wholly in the mask: the region widened by the window.
  cv::Mat wide;
  cv::dilate(region, wide, cv::getStructuringElement(cv::MORPH_ELLIPSE, {11, 11}));
  const image::Image smask = as_image(wide);
  image::SsimOptions so;
  so.mask = smask.view();
  SOI_ASSIGN_OR_RETURN(image::SsimResult ss, image::ComputeSsim(ar.view(), truth_ar.view(), so));
  s.ssim = ss.ssim;
  return s;
}

}  // namespace soi::vdgm
