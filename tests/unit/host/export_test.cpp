// Exports (host/export): nerfstudio's equirectangular frames and transforms.json, COLMAP's cube
// faces and text model. A small synthetic dataset whose image brightness is a known function of
// the ray direction lets each exported pixel be checked against the conventions the formats
// document, and the readers give the poses back.
#include "soi/host/export/export.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/dataset/writer.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/run/run.hpp"

namespace soi::exports {
namespace {

namespace fs = std::filesystem;

// Brightness of the world seen along camera-frame direction d: smooth in azimuth and elevation.
double Brightness(const Vec3d& d) {
  const Vec3d u = d.normalized();
  const double az = std::atan2(u.y(), u.x()), el = std::asin(std::clamp(u.z(), -1.0, 1.0));
  return 128.0 + 60.0 * std::cos(az) + 40.0 * std::sin(az) + 20.0 * el;
}

camera::CameraSpec SmallParaboloid() {
  return {"paraboloid", 1, 256, 256, {{"focal_radius", 110}, {"cx", 127.5}, {"cy", 127.5}}};
}

struct Fixture {
  fs::path dir;
  std::unique_ptr<camera::CameraModel> camera;
  std::unique_ptr<dataset::DatasetReader> reader;
  std::vector<FramePose> poses;
  Vec3d tag{2.0, 0.5, 1.0};  // a fiducial's centre, world frame
};

// Three frames at different poses, each image rendered from Brightness, each with the tag's
// detection where the camera model puts it.
Fixture MakeDataset(const std::string& name) {
  Fixture fx;
  fx.dir = fs::temp_directory_path() / ("soi-export-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(fx.dir);
  fx.camera = std::move(camera::CreateCameraModel(SmallParaboloid())).value();
  image::Image img;
  EXPECT_TRUE(img.Reset(256, 256, image::PixelFormat::kGray8).ok());
  for (int y = 0; y < 256; ++y) {
    for (int x = 0; x < 256; ++x) {
      camera::Ray ray;
      const bool ok = fx.camera->Unproject(Eigen::Vector2d(x, y), &ray);
      img.row(y)[x] = static_cast<std::uint8_t>(ok ? std::lround(Brightness(ray.direction)) : 0);
    }
  }
  image::JpegEncodeOptions eo;
  eo.quality = 100;
  const std::vector<std::uint8_t> jpeg = image::EncodeJpeg(img.view(), eo).value();
  dataset::Metadata m;
  m.camera_intrinsics = {{"model", "paraboloid"}, {"width", 256}, {"height", 256}};
  auto writer = dataset::DatasetWriter::Create(fx.dir, m).value();
  for (int i = 0; i < 3; ++i) {
    dataset::FrameRecord r;
    r.frame_number = static_cast<std::uint64_t>(10 + i);
    r.capture_time_ns = i * 100'000'000LL;
    const SE3d T(Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i, Vec3d::UnitZ())),
                 Vec3d(0.5 * i, -0.2 * i, 1.6));
    r.position = {T.translation().x(), T.translation().y(), T.translation().z()};
    const Eigen::Quaterniond& q = T.rotation();
    r.orientation = {q.w(), q.x(), q.y(), q.z()};
    Eigen::Vector2d px;
    if (fx.camera->Project(T.inverse() * fx.tag, &px) && fx.camera->InImage(px)) {
      dataset::FiducialDetection d;
      d.tag_id = 7;
      d.centre = {static_cast<float>(px.x()), static_cast<float>(px.y())};
      r.detections.push_back(d);
    }
    EXPECT_TRUE(writer->Append(r, jpeg).ok());
  }
  EXPECT_TRUE(writer->Close().ok());
  fx.reader = std::move(dataset::DatasetReader::Open(fx.dir)).value();
  fx.poses = run::LivePoses(*fx.reader);
  return fx;
}

image::Image ReadJpeg(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), {});
  return image::DecodeJpeg(bytes).value();
}

void ExpectSamePose(const SE3d& a, const SE3d& b, const std::string& what) {
  EXPECT_LT((a.translation() - b.translation()).norm(), 1e-9) << what;
  EXPECT_LT(a.rotation().angularDistance(b.rotation()), 1e-9) << what;
}

TEST(ExportNerfstudio, PixelsFollowTheEquirectangularConventionAndPosesRoundTrip) {
  Fixture fx = MakeDataset("ns");
  NerfstudioOptions o;
  o.width = 256;
  o.jpeg_quality = 100;
  const fs::path out = fx.dir / "ns";
  auto s = ExportNerfstudio(*fx.reader, *fx.camera, fx.poses, o, out);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->images, 3u);
  const image::Image e = ReadJpeg(out / "images" / "000010.jpg");
  ASSERT_EQ(e.width(), 256);
  ASSERT_EQ(e.height(), 128);
  // The camera sees below the horizon: 45 degrees down, straight ahead at the centre column and
  // to the right (-y) three quarters across (nerfstudio: azimuth grows to the right).
  const double c45 = std::sqrt(0.5);
  const int row = 96;  // phi = pi (r + 0.5) / h: 135 degrees from up, i.e. 45 down
  EXPECT_NEAR(e.row(row)[128], Brightness({c45, 0, -c45}), 6.0);
  EXPECT_NEAR(e.row(row)[192], Brightness({0, -c45, -c45}), 6.0);
  EXPECT_NEAR(e.row(row)[64], Brightness({0, c45, -c45}), 6.0);
  EXPECT_NEAR(e.row(row)[0], Brightness({-c45, 0, -c45}), 6.0);
  EXPECT_EQ(e.row(4)[128], 0) << "straight up is outside what the camera sees: black";

  auto back = ReadNerfstudioTransforms(out / "transforms.json");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 3u);
  for (const FramePose& p : fx.poses) {
    char name[32];
    std::snprintf(name, sizeof name, "images/%06llu.jpg",
                  static_cast<unsigned long long>(p.frame_number));
    ASSERT_TRUE(back->count(name)) << name;
    ExpectSamePose(back->at(name), p.T_world_camera, name);
  }
  fs::remove_all(fx.dir);
}

TEST(ExportColmap, FacesLookWhereTheyAreNamedObservationsReprojectAndPosesRoundTrip) {
  Fixture fx = MakeDataset("colmap");
  ColmapOptions o;
  o.face_size = 64;
  o.jpeg_quality = 100;
  const fs::path out = fx.dir / "colmap";
  auto s = ExportColmap(*fx.reader, *fx.camera, fx.poses, {{7, fx.tag}}, o, out);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  // The ideal paraboloid sees nothing above the horizon: the up face is left out, and said so.
  ASSERT_FALSE(s->skipped.empty());
  EXPECT_NE(s->skipped[0].find("up"), std::string::npos) << s->skipped[0];
  EXPECT_EQ(s->images, 3u * 5u);
  EXPECT_EQ(s->points, 1u);
  EXPECT_GE(s->observations, 3u);
  // The front face's lower middle looks forward and down; the right face's, to -y.
  const double c45 = std::sqrt(0.5);
  const image::Image front = ReadJpeg(out / "images" / "000010_front.jpg");
  const image::Image right = ReadJpeg(out / "images" / "000010_right.jpg");
  // Row 63.5 - 32 = 31.5 px below the centre at f = 32: 44.5 degrees down.
  EXPECT_NEAR(front.row(63)[32], Brightness({c45, 0, -c45}), 8.0);
  EXPECT_NEAR(right.row(63)[32], Brightness({0, -c45, -c45}), 8.0);

  // points3D: the exported observations reproject onto the exported point (the detections were
  // made exactly, so the mean error is numerical noise).
  std::ifstream pts(out / "sparse" / "0" / "points3D.txt");
  std::string line;
  while (std::getline(pts, line) && line[0] == '#') {
  }
  std::istringstream in(line);
  int id = 0;
  double x, y, z, err;
  int r, g, b;
  ASSERT_TRUE(in >> id >> x >> y >> z >> r >> g >> b >> err) << line;
  EXPECT_EQ(id, 1);
  EXPECT_LT((Vec3d(x, y, z) - fx.tag).norm(), 1e-9);
  EXPECT_LT(err, 1e-3);

  auto back = ReadColmapImages(out / "sparse" / "0" / "images.txt");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->size(), 15u);
  for (const FramePose& p : fx.poses) {
    for (int face : {0, 1, 2, 3, 5}) {
      char name[48];
      std::snprintf(name, sizeof name, "%06llu_%s.jpg",
                    static_cast<unsigned long long>(p.frame_number), CubeFaceName(face));
      ASSERT_TRUE(back->count(name)) << name;
      const SE3d T_world_camera =
          back->at(name) *
          SE3d(Eigen::Quaterniond(CubeFaceRotation(face)), Vec3d::Zero()).inverse();
      ExpectSamePose(T_world_camera, p.T_world_camera, name);
    }
  }
  fs::remove_all(fx.dir);
}

TEST(ExportReaders, BadFilesAreNamedWithTheLineOrField) {
  const fs::path dir = fs::temp_directory_path() / ("soi-export-bad-" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "images.txt") << "# header\n1 1 0 0 0 0 0 0 1 a.jpg\n\n2 0.5 0 0 0 0 0 0\n";
  auto c = ReadColmapImages(dir / "images.txt");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("images.txt:4"), std::string::npos) << c.status().ToString();
  std::ofstream(dir / "t.json")
      << R"({"frames": [{"file_path": "a.jpg", "transform_matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]}]})";
  auto n = ReadNerfstudioTransforms(dir / "t.json");
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("frames[0]"), std::string::npos) << n.status().ToString();
  std::ofstream(dir / "bad.json") << "{";
  EXPECT_FALSE(ReadNerfstudioTransforms(dir / "bad.json").ok());
  NerfstudioOptions o;
  o.width = 3;
  EXPECT_NE(o.Validate().message().find("nerfstudio.width"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace soi::exports
