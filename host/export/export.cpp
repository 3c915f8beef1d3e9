#include "soi/host/export/export.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "soi/common/camera/ray_remap.hpp"
#include "soi/common/core/parallel.hpp"
#include "soi/common/image/jpeg.hpp"

namespace soi::exports {

namespace fs = std::filesystem;
using Mat3 = Eigen::Matrix3d;

namespace {

// nerfstudio's (OpenGL) camera axes in this project's camera frame: x right = -y, y up = z,
// z back = -x.
Mat3 RCameraGl() {
  Mat3 r;
  r << 0, 0, -1,  //
      -1, 0, 0,   //
      0, 1, 0;
  return r;
}

std::string FrameName(std::uint64_t frame_number) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06llu", static_cast<unsigned long long>(frame_number));
  return buf;
}

Status WriteFile(const fs::path& path, std::span<const std::uint8_t> bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) return IoError("writing " + path.string());
  return Status::Ok();
}

Status WriteText(const fs::path& path, const std::string& text) {
  return WriteFile(path,
                   std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

Status MakeDirs(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError("creating " + dir.string() + ": " + ec.message());
  return Status::Ok();
}

// soi::ParallelFor with `progress` told of each finished item (serialised).
Status ParallelExport(std::size_t n, int threads, const std::function<Status(std::size_t)>& job,
                      const ProgressFn& progress) {
  std::mutex mu;
  std::size_t done = 0;
  return ParallelFor(n, threads, [&](int, std::size_t i) {
    SOI_RETURN_IF_ERROR(job(i));
    if (progress) {
      std::lock_guard lock(mu);
      progress(++done, n);
    }
    return Status::Ok();
  });
}

// Decodes frame k of the reader in the camera's format, resamples it with `remap` and writes the
// JPEG to `path`.
Status ResampleFrame(const dataset::DatasetReader& reader, std::size_t k,
                     const std::vector<const camera::RayRemap*>& remaps,
                     const std::vector<fs::path>& paths, int quality) {
  SOI_ASSIGN_OR_RETURN(const std::vector<std::uint8_t> jpeg, reader.ReadFrame(k));
  Result<image::Image> src = image::DecodeJpeg(jpeg);
  if (!src.ok()) return src.status().WithContext("frame " + std::to_string(k));
  image::JpegEncodeOptions eo;
  eo.quality = quality;
  for (std::size_t i = 0; i < remaps.size(); ++i) {
    Result<image::Image> out = remaps[i]->Apply(src->view());
    if (!out.ok()) return out.status().WithContext("frame " + std::to_string(k));
    SOI_ASSIGN_OR_RETURN(const std::vector<std::uint8_t> bytes, image::EncodeJpeg(out->view(), eo));
    SOI_RETURN_IF_ERROR(WriteFile(paths[i], bytes));
  }
  return Status::Ok();
}

Status ValidateCommon(const char* what, int quality, int threads) {
  if (quality < 1 || quality > 100) {
    return InvalidArgument(std::string(what) + ".jpeg_quality " + std::to_string(quality) +
                           ": expected 1..100");
  }
  if (threads < 1 || threads > 256) {
    return InvalidArgument(std::string(what) + ".threads " + std::to_string(threads) +
                           ": expected 1..256");
  }
  return Status::Ok();
}

}  // namespace

Status NerfstudioOptions::Validate() const {
  if (width < 4 || width > camera::kMaxRemapSide || width % 2 != 0) {
    return InvalidArgument("nerfstudio.width " + std::to_string(width) + ": expected an even 4.." +
                           std::to_string(camera::kMaxRemapSide));
  }
  return ValidateCommon("nerfstudio", jpeg_quality, threads);
}

Status ColmapOptions::Validate() const {
  if (face_size < 2 || face_size > camera::kMaxRemapSide) {
    return InvalidArgument("colmap.face_size " + std::to_string(face_size) + ": expected 2.." +
                           std::to_string(camera::kMaxRemapSide));
  }
  if (!(min_face_coverage >= 0.0 && min_face_coverage <= 1.0))
    return InvalidArgument("colmap.min_face_coverage: expected 0..1");
  return ValidateCommon("colmap", jpeg_quality, threads);
}

Result<ExportSummary> ExportNerfstudio(const dataset::DatasetReader& reader,
                                       const camera::CameraModel& camera,
                                       const std::vector<FramePose>& poses,
                                       const NerfstudioOptions& o, const fs::path& out,
                                       const ProgressFn& progress) {
  SOI_RETURN_IF_ERROR(o.Validate());
  const int w = o.width, h = o.width / 2;
  const Mat3 r_cam_gl = RCameraGl();
  // nerfstudio's equirectangular rays (fx = fy = h, cx = w / 2, cy = h / 2, pixel centres at
  // +0.5): u = (x - cx) / fx in [-1, 1], v = -(y - cy) / fy in [-1/2, 1/2], theta = -pi u,
  // phi = pi (1/2 - v), d_gl = (-sin theta sin phi, cos phi, -cos theta sin phi): the image
  // centre looks along -z (forward), its top row straight up.
  SOI_ASSIGN_OR_RETURN(
      const camera::RayRemap remap,
      camera::RayRemap::Create(camera, w, h, [&](int c, int r) -> std::optional<Eigen::Vector3d> {
        const double u = (c + 0.5 - 0.5 * w) / h;
        const double v = -(r + 0.5 - 0.5 * h) / h;
        const double theta = -M_PI * u, phi = M_PI * (0.5 - v);
        const Eigen::Vector3d d_gl(-std::sin(theta) * std::sin(phi), std::cos(phi),
                                   -std::cos(theta) * std::sin(phi));
        return r_cam_gl * d_gl;
      }));
  SOI_RETURN_IF_ERROR(MakeDirs(out / "images"));
  ExportSummary sum;
  nlohmann::json frames = nlohmann::json::array();
  std::vector<fs::path> paths;
  for (const FramePose& p : poses) {
    const std::string name = "images/" + FrameName(p.frame_number) + ".jpg";
    paths.push_back(out / name);
    const Mat3 R = p.T_world_camera.rotation().toRotationMatrix() * r_cam_gl;
    const Vec3d& t = p.T_world_camera.translation();
    nlohmann::json m = nlohmann::json::array();
    for (int i = 0; i < 4; ++i) {
      if (i < 3) {
        m.push_back({R(i, 0), R(i, 1), R(i, 2), t(i)});
      } else {
        m.push_back({0.0, 0.0, 0.0, 1.0});
      }
    }
    frames.push_back({{"file_path", name}, {"transform_matrix", m}});
  }
  const std::vector<const camera::RayRemap*> remaps = {&remap};
  SOI_RETURN_IF_ERROR(ParallelExport(
      poses.size(), o.threads,
      [&](std::size_t i) {
        return ResampleFrame(reader, poses[i].index, remaps, {paths[i]}, o.jpeg_quality);
      },
      progress));
  const nlohmann::json doc = {{"camera_model", "EQUIRECTANGULAR"},
                              {"w", w},
                              {"h", h},
                              {"fl_x", static_cast<double>(h)},
                              {"fl_y", static_cast<double>(h)},
                              {"cx", 0.5 * w},
                              {"cy", 0.5 * h},
                              {"frames", frames}};
  SOI_RETURN_IF_ERROR(WriteText(out / "transforms.json", doc.dump(2) + "\n"));
  sum.frames = poses.size();
  sum.images = poses.size();
  return sum;
}

const char* CubeFaceName(int face) {
  static constexpr const char* kNames[kCubeFaces] = {"front", "left", "back",
                                                     "right", "up",   "down"};
  return face >= 0 && face < kCubeFaces ? kNames[face] : "?";
}

Mat3 CubeFaceRotation(int face) {
  // Columns: the face's x (right), y (down) and z (forward) in the camera frame (x forward,
  // y left, z up); y = z x x keeps each frame right-handed.
  const Vec3d fx(1, 0, 0), fy(0, 1, 0), fz(0, 0, 1);
  Vec3d z, x;
  switch (face) {
    case 0: z = fx, x = -fy; break;    // front
    case 1: z = fy, x = fx; break;     // left
    case 2: z = -fx, x = fy; break;    // back
    case 3: z = -fy, x = -fx; break;   // right
    case 4: z = fz, x = -fy; break;    // up
    default: z = -fz, x = -fy; break;  // down
  }
  Mat3 r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return r;
}

Result<ExportSummary> ExportColmap(const dataset::DatasetReader& reader,
                                   const camera::CameraModel& camera,
                                   const std::vector<FramePose>& poses,
                                   const std::vector<Fiducial3d>& fiducials, const ColmapOptions& o,
                                   const fs::path& out, const ProgressFn& progress) {
  SOI_RETURN_IF_ERROR(o.Validate());
  const int s = o.face_size;
  const double f = 0.5 * s, c0 = 0.5 * s;  // 90 degrees across the face
  ExportSummary sum;
  std::vector<int> faces;
  std::vector<camera::RayRemap> remaps;
  for (int face = 0; face < kCubeFaces; ++face) {
    const Mat3 R = CubeFaceRotation(face);
    SOI_ASSIGN_OR_RETURN(
        camera::RayRemap m,
        camera::RayRemap::Create(camera, s, s, [&](int c, int r) -> std::optional<Eigen::Vector3d> {
          return R * Eigen::Vector3d((c + 0.5 - c0) / f, (r + 0.5 - c0) / f, 1.0);
        }));
    const double coverage = static_cast<double>(m.valid_pixels()) / (static_cast<double>(s) * s);
    if (coverage < o.min_face_coverage) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "face %s: the camera sees %.1f %% of it (below %.1f %%)",
                    CubeFaceName(face), 100.0 * coverage, 100.0 * o.min_face_coverage);
      sum.skipped.emplace_back(buf);
      continue;
    }
    faces.push_back(face);
    remaps.push_back(std::move(m));
  }
  if (faces.empty()) return FailedPrecondition("colmap: the camera sees none of the cube faces");
  SOI_RETURN_IF_ERROR(MakeDirs(out / "images"));
  SOI_RETURN_IF_ERROR(MakeDirs(out / "sparse" / "0"));

  std::map<int, std::size_t> fiducial_of;  // tag id -> index
  for (std::size_t i = 0; i < fiducials.size(); ++i) fiducial_of[fiducials[i].id] = i;
  struct Obs {
    double x, y;
    std::size_t point;
  };
  struct Track {
    std::vector<std::pair<std::size_t, std::size_t>> refs;  // (image id, point2d index)
    double error_sum = 0;
  };
  std::vector<Track> tracks(fiducials.size());
  std::ostringstream images;
  images.precision(17);
  images << "# Image list with two lines of data per image:\n"
            "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
            "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  std::vector<std::vector<fs::path>> paths(poses.size());
  std::size_t image_id = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const FramePose& p = poses[i];
    const dataset::FrameRecord& rec = reader.record(p.index);
    for (std::size_t fi = 0; fi < faces.size(); ++fi) {
      const int face = faces[fi];
      ++image_id;
      const Mat3 R_cf = CubeFaceRotation(face);
      const SE3d T_world_face = p.T_world_camera * SE3d(Eigen::Quaterniond(R_cf), Vec3d::Zero());
      const SE3d T_face_world = T_world_face.inverse();
      const std::string name = FrameName(p.frame_number) + "_" + CubeFaceName(face) + ".jpg";
      paths[i].push_back(out / "images" / name);
      const Eigen::Quaterniond& q = T_face_world.rotation();
      const Vec3d& t = T_face_world.translation();
      images << image_id << ' ' << q.w() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z() << ' '
             << t.x() << ' ' << t.y() << ' ' << t.z() << " 1 " << name << "\n";
      // The detections this face sees: the tag centre's ray, through the face's pinhole.
      std::vector<Obs> obs;
      for (const dataset::FiducialDetection& d : rec.detections) {
        const auto it = fiducial_of.find(static_cast<int>(d.tag_id));
        if (it == fiducial_of.end()) continue;
        camera::Ray ray;
        if (!camera.Unproject(Eigen::Vector2d(d.centre[0], d.centre[1]), &ray)) continue;
        const Vec3d v = R_cf.transpose() * ray.direction;
        if (!(v.z() > 0)) continue;
        const double x = f * v.x() / v.z() + c0, y = f * v.y() / v.z() + c0;
        if (!(x >= 0 && x < s && y >= 0 && y < s)) continue;
        obs.push_back({x, y, it->second});
        // The reprojection error of the exported point through the exported pose.
        const Vec3d pf = T_face_world * fiducials[it->second].position;
        if (pf.z() > 0) {
          const double px = f * pf.x() / pf.z() + c0, py = f * pf.y() / pf.z() + c0;
          tracks[it->second].error_sum += std::hypot(px - x, py - y);
        }
        tracks[it->second].refs.emplace_back(image_id, obs.size() - 1);
      }
      for (std::size_t k = 0; k < obs.size(); ++k)
        images << (k ? " " : "") << obs[k].x << ' ' << obs[k].y << ' ' << obs[k].point + 1;
      images << "\n";
      sum.observations += obs.size();
    }
  }
  std::vector<const camera::RayRemap*> remap_ptrs;
  remap_ptrs.reserve(remaps.size());
  for (const camera::RayRemap& m : remaps) remap_ptrs.push_back(&m);
  SOI_RETURN_IF_ERROR(ParallelExport(
      poses.size(), o.threads,
      [&](std::size_t i) {
        return ResampleFrame(reader, poses[i].index, remap_ptrs, paths[i], o.jpeg_quality);
      },
      progress));

  std::ostringstream cameras;
  cameras.precision(17);
  cameras << "# Camera list with one line of data per camera:\n"
             "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
          << "1 PINHOLE " << s << ' ' << s << ' ' << f << ' ' << f << ' ' << c0 << ' ' << c0
          << "\n";
  std::ostringstream points;
  points.precision(17);
  points << "# 3D point list with one line of data per point:\n"
            "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n";
  for (std::size_t i = 0; i < fiducials.size(); ++i) {
    const Track& tr = tracks[i];
    if (tr.refs.empty()) continue;  // COLMAP wants every point observed
    const Vec3d& x = fiducials[i].position;
    points << i + 1 << ' ' << x.x() << ' ' << x.y() << ' ' << x.z() << " 255 0 0 "
           << tr.error_sum / static_cast<double>(tr.refs.size());
    for (const auto& [img, idx] : tr.refs) points << ' ' << img << ' ' << idx;
    points << "\n";
    ++sum.points;
  }
  SOI_RETURN_IF_ERROR(WriteText(out / "sparse" / "0" / "cameras.txt", cameras.str()));
  SOI_RETURN_IF_ERROR(WriteText(out / "sparse" / "0" / "images.txt", images.str()));
  SOI_RETURN_IF_ERROR(WriteText(out / "sparse" / "0" / "points3D.txt", points.str()));
  sum.frames = poses.size();
  sum.images = image_id;
  return sum;
}

Result<std::map<std::string, SE3d>> ReadNerfstudioTransforms(const fs::path& path) {
  std::ifstream f(path);
  if (!f) return IoError("cannot read " + path.string());
  const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  const std::string src = path.string();
  if (j.is_discarded()) return Corrupt(src + ": not JSON");
  if (!j.is_object() || !j.contains("frames") || !j["frames"].is_array())
    return InvalidArgument(src + ": frames: expected an array");
  const Mat3 r_gl_cam = RCameraGl().transpose();
  std::map<std::string, SE3d> out;
  for (std::size_t i = 0; i < j["frames"].size(); ++i) {
    const nlohmann::json& fr = j["frames"][i];
    const std::string where = src + ": frames[" + std::to_string(i) + "]";
    if (!fr.is_object() || !fr.contains("file_path") || !fr["file_path"].is_string())
      return InvalidArgument(where + ": file_path: expected a string");
    if (!fr.contains("transform_matrix") || !fr["transform_matrix"].is_array() ||
        fr["transform_matrix"].size() < 3)
      return InvalidArgument(where + ": transform_matrix: expected a 4x4 array");
    Eigen::Matrix<double, 3, 4> m;
    for (int r = 0; r < 3; ++r) {
      const nlohmann::json& row = fr["transform_matrix"][r];
      if (!row.is_array() || row.size() != 4) {
        return InvalidArgument(where + ": transform_matrix row " + std::to_string(r) +
                               ": expected 4 numbers");
      }
      for (int c = 0; c < 4; ++c) {
        if (!row[c].is_number())
          return InvalidArgument(where + ": transform_matrix: expected numbers");
        m(r, c) = row[c].get<double>();
      }
    }
    const Mat3 R = m.leftCols<3>() * r_gl_cam;
    if (!R.allFinite() || (R.transpose() * R - Mat3::Identity()).norm() > 1e-6)
      return InvalidArgument(where + ": transform_matrix: expected a rotation in its 3x3 part");
    out[fr["file_path"].get<std::string>()] = SE3d(Eigen::Quaterniond(R).normalized(), m.col(3));
  }
  return out;
}

Result<std::map<std::string, SE3d>> ReadColmapImages(const fs::path& path) {
  std::ifstream f(path);
  if (!f) return IoError("cannot read " + path.string());
  std::map<std::string, SE3d> out;
  std::string line;
  int line_no = 0;
  bool expect_points = false;
  while (std::getline(f, line)) {
    ++line_no;
    if (!expect_points && (line.empty() || line[0] == '#')) continue;
    if (expect_points) {  // the POINTS2D line (may be empty)
      expect_points = false;
      continue;
    }
    std::istringstream in(line);
    long long id = 0, camera_id = 0;
    double qw = 0, qx = 0, qy = 0, qz = 0, tx = 0, ty = 0, tz = 0;
    std::string name;
    if (!(in >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> camera_id >> name)) {
      return InvalidArgument(path.string() + ":" + std::to_string(line_no) +
                             ": expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
    }
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!std::isfinite(q.norm()) || std::abs(q.norm() - 1.0) > 1e-6) {
      return InvalidArgument(path.string() + ":" + std::to_string(line_no) +
                             ": expected a unit quaternion");
    }
    out[name] = SE3d(q.normalized(), Vec3d(tx, ty, tz)).inverse();
    expect_points = true;
  }
  return out;
}

}  // namespace soi::exports
