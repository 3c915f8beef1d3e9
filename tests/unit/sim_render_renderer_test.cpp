// The simulator's ray-traced camera against the camera model and the scene's true geometry.
#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/render/renderer.hpp"
#include "soi/hw_sim/render/tag_pattern.hpp"

namespace soi::sim {
namespace {

using geom::SE3d;
using geom::Vec2d;
using geom::Vec3d;

std::unique_ptr<camera::CameraModel> Paraboloid(int size, double focal, double c) {
  auto cam = camera::CreateCameraModel(
      {"paraboloid", 1, size, size, {{"focal_radius", focal}, {"cx", c}, {"cy", c}}});
  EXPECT_TRUE(cam.ok()) << cam.status().ToString();
  return std::move(cam.value());
}

// A closed 4 x 3 m room with plain materials and one light; tests add what they need.
scene::Scene Room() {
  scene::Scene s;
  s.name = "test-room";
  scene::Material grey;
  grey.name = "grey";
  grey.diffuse = {0.5, 0.5, 0.5};
  scene::Material checker = grey;
  checker.name = "checker";
  checker.diffuse = {0.9, 0.9, 0.9};
  scene::TextureLayer l;
  l.kind = scene::TextureKind::kChecker;
  l.scale = 0.25;
  l.color = {0.05, 0.05, 0.05};
  checker.texture = {l};
  scene::Material brass;
  brass.name = "brass";
  brass.diffuse = {0.05, 0.04, 0.02};
  brass.specular = {500, 1.0};
  s.materials = {grey, checker, brass};
  scene::Room r;
  r.name = "room";
  r.floor = {{0, 0}, {4, 0}, {4, 3}, {0, 3}};
  r.wall_height = 2.5;
  r.wall_material = "checker";
  r.floor_material = "grey";
  r.ceiling_material = "grey";
  s.rooms = {r};
  s.lighting.ambient_intensity = 0.2;
  scene::Light light;
  light.position = {2, 1.5, 2.4};
  light.intensity = 3;
  s.lighting.lights = {light};
  return s;
}

std::unique_ptr<SceneRenderer> MakeRenderer(const scene::Scene& s) {
  auto r = SceneRenderer::Create(s);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? std::move(r.value()) : nullptr;
}

// Area centroid of a closed polygon (shoelace).
Vec2d PolygonCentroid(const std::vector<Vec2d>& p) {
  double a = 0, cx = 0, cy = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec2d& u = p[i];
    const Vec2d& v = p[(i + 1) % p.size()];
    const double cr = u.x() * v.y() - v.x() * u.y();
    a += cr;
    cx += (u.x() + v.x()) * cr;
    cy += (u.y() + v.y()) * cr;
  }
  return {cx / (3 * a), cy / (3 * a)};
}

TEST(SimRenderRenderer, FiducialAppearsWhereTheCameraModelSays) {
  // Method: the id buffer at 4x resolution (a camera with focal radius and centre scaled to the
  // finer grid) gives the tag's image region; its centroid, in base pixels, is compared with the
  // area centroid of the tag outline projected by CameraModel::Project (4000 points along the
  // curved outline). Separately, libapriltag's detector on the base image must read the id.
  scene::Scene s = Room();
  scene::Fiducial f;
  f.id = 3;
  f.size = 0.4;
  f.pose = SE3d(geom::Mat3d((Eigen::Matrix3d() << -1, 0, 0, 0, 0, 1, 0, 1, 0).finished()),
                Vec3d(2.2, 0, 1.0));  // on the south wall, facing +y (x right, y up)
  s.fiducials = {f};
  s.capabilities.fiducials = scene::FiducialKind::kTag36h11;
  auto renderer = MakeRenderer(s);
  ASSERT_NE(renderer, nullptr);
  const SE3d pose = SE3d::Translation({2.0, 1.0, 1.6});
  constexpr int kBase = 256, kScale = 4;
  const double focal = 100, c = 127.5;
  auto cam = Paraboloid(kBase, focal, c);
  auto fine = Paraboloid(kBase * kScale, focal * kScale, (c + 0.5) * kScale - 0.5);
  RenderOptions opt;
  opt.shade = false;
  RenderedFrame frame;
  ASSERT_TRUE(renderer->Render(*fine, pose, opt, &frame).ok());
  double sx = 0, sy = 0, n = 0;
  for (int y = 0; y < frame.rgb.height(); ++y) {
    for (int x = 0; x < frame.rgb.width(); ++x) {
      if (frame.IdAt(x, y) == SurfaceId{SurfaceKind::kFiducial, 0}) {
        sx += (x + 0.5) / kScale - 0.5;
        sy += (y + 0.5) / kScale - 0.5;
        n += 1;
      }
    }
  }
  ASSERT_GT(n, 1000);
  const Vec2d measured(sx / n, sy / n);
  auto pattern = MakeTagPattern(f.family, f.id);
  ASSERT_TRUE(pattern.ok());
  const double h = 0.5 * pattern->PrintedEdge(f.size);
  const Vec3d corners[4] = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
  std::vector<Vec2d> outline;
  const SE3d cam_from_world = pose.inverse();
  for (int e = 0; e < 4; ++e) {
    for (int k = 0; k < 1000; ++k) {
      // The tag stands 0.1 mm proud of its wall (docs/renderer.md).
      const Vec3d local =
          corners[e] + (corners[(e + 1) % 4] - corners[e]) * (k / 1000.0) + Vec3d(0, 0, 1e-4);
      Vec2d px;
      ASSERT_TRUE(cam->Project(cam_from_world * (f.pose * local), &px));
      outline.push_back(px);
    }
  }
  const Vec2d expected = PolygonCentroid(outline);
  std::printf("tag centroid: rendered (%.4f, %.4f), projected (%.4f, %.4f), error %.4f px\n",
              measured.x(), measured.y(), expected.x(), expected.y(), (measured - expected).norm());
  EXPECT_LT((measured - expected).norm(), 0.1);

  // The shaded, antialiased base image: the detector reads the tag and finds its corners.
  RenderOptions shaded;
  shaded.samples_per_pixel = 16;
  ASSERT_TRUE(renderer->Render(*cam, pose, shaded, &frame).ok());
  // The paraboloid image is mirror-reversed (one reflection, seen by an orthographic lens), so
  // printed tags read only after flipping the image left-right; the corners are mapped back.
  std::vector<std::uint8_t> gray(static_cast<std::size_t>(kBase * kBase));
  for (int y = 0; y < kBase; ++y) {
    for (int x = 0; x < kBase; ++x) {
      const std::uint8_t* p = frame.rgb.row(y) + 3 * (kBase - 1 - x);
      gray[static_cast<std::size_t>(y * kBase + x)] =
          static_cast<std::uint8_t>((p[0] + p[1] + p[2]) / 3);
    }
  }
  image_u8_t im{kBase, kBase, kBase, gray.data()};
  apriltag_family_t* fam = tag36h11_create();
  apriltag_detector_t* td = apriltag_detector_create();
  apriltag_detector_add_family(td, fam);
  td->quad_decimate = 1.0;
  td->nthreads = 1;
  zarray_t* dets = apriltag_detector_detect(td, &im);
  ASSERT_EQ(zarray_size(dets), 1);
  apriltag_detection_t* det = nullptr;
  zarray_get(dets, 0, &det);
  EXPECT_EQ(det->id, f.id);
  // Detected corners against the projected corners of the black square; the detector fits
  // straight lines to edges the mirror bends, so this is looser than the centroid test.
  const double b = 0.5 * f.size;
  double worst = 0;
  for (const Vec3d& q :
       {Vec3d(-b, -b, 1e-4), Vec3d(b, -b, 1e-4), Vec3d(b, b, 1e-4), Vec3d(-b, b, 1e-4)}) {
    Vec2d px;
    ASSERT_TRUE(cam->Project(cam_from_world * (f.pose * q), &px));
    double best = 1e9;
    for (int k = 0; k < 4; ++k)
      best = std::min(best, (Vec2d(kBase - 1 - det->p[k][0], det->p[k][1]) - px).norm());
    worst = std::max(worst, best);
  }
  std::printf("detector corners: worst %.3f px from the projected corners\n", worst);
  EXPECT_LT(worst, 1.0);
  apriltag_detections_destroy(dets);
  apriltag_detector_destroy(td);
  tag36h11_destroy(fam);
}

}  // namespace
}  // namespace soi::sim
