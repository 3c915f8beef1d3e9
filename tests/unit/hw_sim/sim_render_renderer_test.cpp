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

namespace soi::sim {
namespace {

// The plaque: a polished box on the south wall (front face at y = 0.02).
scene::Scene PlaqueRoom() {
  scene::Scene s = Room();
  scene::Object plaque;
  plaque.name = "plaque";
  plaque.shape = scene::Shape::kBox;
  plaque.pose = SE3d::Translation({2.0, 0.01, 0.5});
  plaque.size = {1.6, 0.02, 1.0};
  plaque.material = "brass";
  plaque.obstacle = false;
  s.objects = {plaque};
  // A light below eye height, so its mirror image in the plaque is in the lower hemisphere.
  s.lighting.lights[0].position = {2.0, 1.8, 1.0};
  return s;
}

// World point a pixel sees, from the depth buffer.
Vec3d SeenPoint(const camera::CameraModel& cam, const SE3d& pose, const RenderedFrame& f, int x,
                int y) {
  camera::Ray ray;
  EXPECT_TRUE(cam.Unproject(Vec2d(x, y), &ray));
  return pose * (ray.origin + f.DepthAt(x, y) * ray.direction);
}

TEST(SimRenderRenderer, HighlightMovesWithTheViewpointTextureDoesNot) {
  const scene::Scene s = PlaqueRoom();
  auto renderer = MakeRenderer(s);
  ASSERT_NE(renderer, nullptr);
  auto cam = Paraboloid(256, 100, 127.5);
  const Vec3d light = s.lighting.lights[0].position;
  const double plane_y = 0.02;
  std::vector<Vec3d> peaks;
  for (const double cx : {1.4, 2.6}) {
    const SE3d pose = SE3d::Translation({cx, 1.2, 1.6});
    RenderedFrame frame;
    ASSERT_TRUE(renderer->Render(*cam, pose, {}, &frame).ok());
    // The brightest plaque pixel.
    int bx = -1, by = -1, best = -1;
    for (int y = 0; y < 256; ++y) {
      for (int x = 0; x < 256; ++x) {
        if (frame.IdAt(x, y) != SurfaceId{SurfaceKind::kObject, 0}) continue;
        const std::uint8_t* p = frame.rgb.row(y) + 3 * x;
        const int v = p[0] + p[1] + p[2];
        if (v > best) best = v, bx = x, by = y;
      }
    }
    ASSERT_GE(bx, 0);
    EXPECT_GT(best, 600);  // a real highlight on a dark plaque
    const Vec3d peak = SeenPoint(*cam, pose, frame, bx, by);
    // Mirror geometry: the highlight is where the line from the eye to the light's image behind
    // the plaque plane crosses the plane.
    const Vec3d eye = pose.translation();
    const Vec3d image(light.x(), 2 * plane_y - light.y(), light.z());
    const double u = (eye.y() - plane_y) / (eye.y() - image.y());
    const Vec3d predicted = eye + u * (image - eye);
    std::printf("camera x %.1f: highlight at (%.3f, %.3f, %.3f), mirror point (%.3f, %.3f, %.3f)\n",
                cx, peak.x(), peak.y(), peak.z(), predicted.x(), predicted.y(), predicted.z());
    // Within the pixel footprint on the plaque (~2 cm here) plus the Blinn-Phong lobe's drift.
    EXPECT_LT((peak - predicted).norm(), 0.04);
    peaks.push_back(peak);

    // Diffuse texture stays put: the wall checker's colour at world points around the corner
    // (0.75, 0, 1.0) projects where the camera model says, light and dark as the texture says.
    const SE3d cam_from_world = pose.inverse();
    for (const Vec2d& off :
         {Vec2d(-0.06, -0.06), Vec2d(0.06, -0.06), Vec2d(-0.06, 0.06), Vec2d(0.06, 0.06)}) {
      const Vec3d world(0.75 + off.x(), 0.0, 1.0 + off.y());
      Vec2d px;
      ASSERT_TRUE(cam->Project(cam_from_world * world, &px));
      const int x = static_cast<int>(std::lround(px.x())),
                y = static_cast<int>(std::lround(px.y()));
      ASSERT_EQ(frame.IdAt(x, y), SurfaceId::Wall(0, 0));
      const bool dark = (static_cast<int>(std::floor(world.x() / 0.25)) +
                         static_cast<int>(std::floor(world.z() / 0.25))) %
                            2 !=
                        0;
      const int v = frame.rgb.row(y)[3 * x];
      if (dark) {
        EXPECT_LT(v, 60) << "dark square at " << world.transpose();
      } else {
        EXPECT_GT(v, 120) << "light square at " << world.transpose();
      }
    }
  }
  // The camera moved 1.2 m; the mirror point moves by 1.2 * (light distance share).
  EXPECT_GT((peaks[1] - peaks[0]).norm(), 0.4);
}

TEST(SimRenderRenderer, SameSeedSameFrameOnAnyThreadCount) {
  const scene::Scene s = PlaqueRoom();
  auto renderer = MakeRenderer(s);
  ASSERT_NE(renderer, nullptr);
  auto cam = Paraboloid(128, 50, 63.5);
  const SE3d pose = SE3d::Translation({2.0, 1.4, 1.6});
  RenderOptions opt;
  opt.samples_per_pixel = 4;
  opt.read_noise = 0.01;
  opt.shot_noise = 0.002;
  opt.vignetting = 0.3;
  opt.seed = 7;
  RenderedFrame a, b, c;
  opt.threads = 1;
  ASSERT_TRUE(renderer->Render(*cam, pose, opt, &a).ok());
  opt.threads = 2;
  ASSERT_TRUE(renderer->Render(*cam, pose, opt, &b).ok());
  EXPECT_TRUE(image::SameContent(a.rgb, b.rgb));
  EXPECT_TRUE(image::SameContent(a.depth, b.depth));
  EXPECT_EQ(a.ids, b.ids);
  opt.seed = 8;
  ASSERT_TRUE(renderer->Render(*cam, pose, opt, &c).ok());
  EXPECT_FALSE(image::SameContent(a.rgb, c.rgb));
  EXPECT_EQ(a.ids, c.ids);  // ground truth does not depend on the seed
  int changed = 0;
  for (int y = 0; y < 128; ++y) {
    for (int x = 0; x < 3 * 128; ++x) changed += a.rgb.row(y)[x] != c.rgb.row(y)[x] ? 1 : 0;
  }
  EXPECT_GT(changed, 128 * 128);  // the noise differs almost everywhere in the valid disc
}

// The renderer keeps each camera's pixel rays between frames: rendering another camera in
// between must not change a frame, and the other camera must get its own rays.
TEST(SimRenderRenderer, FramesDoNotDependOnTheCamerasRenderedBefore) {
  auto renderer = MakeRenderer(Room());
  ASSERT_NE(renderer, nullptr);
  auto a = Paraboloid(96, 40, 47.5);
  auto b = Paraboloid(96, 30, 47.5);  // same size, other focal radius
  const SE3d pose = SE3d::Translation({2.0, 1.5, 1.6});
  RenderedFrame fa, fb, fa2, fresh;
  ASSERT_TRUE(renderer->Render(*a, pose, {}, &fa).ok());
  ASSERT_TRUE(renderer->Render(*b, pose, {}, &fb).ok());
  ASSERT_TRUE(renderer->Render(*a, pose, {}, &fa2).ok());
  EXPECT_TRUE(image::SameContent(fa.rgb, fa2.rgb));
  EXPECT_TRUE(image::SameContent(fa.depth, fa2.depth));
  EXPECT_EQ(fa.ids, fa2.ids);
  EXPECT_FALSE(image::SameContent(fa.depth, fb.depth));
  auto renderer2 = MakeRenderer(Room());
  ASSERT_NE(renderer2, nullptr);
  ASSERT_TRUE(renderer2->Render(*b, pose, {}, &fresh).ok());
  EXPECT_TRUE(image::SameContent(fb.rgb, fresh.rgb));
  EXPECT_TRUE(image::SameContent(fb.depth, fresh.depth));
}

// Shadow rays to a light in the next room: the floor is lit exactly where the line to the light
// passes through the doorway (the renderer settles most of these rays without tracing them).
TEST(SimRenderRenderer, LightInTheNextRoomShinesOnlyThroughTheDoorway) {
  scene::Scene s = Room();
  s.materials[1].texture.clear();                     // plain walls
  s.rooms[0].doorways.push_back({1, 1.0, 1.0, 2.0});  // x = 4, y 1..2, up to z = 2
  scene::Room next = s.rooms[0];
  next.name = "next";
  next.floor = {{4, 0}, {7, 0}, {7, 3}, {4, 3}};
  next.doorways.clear();
  s.rooms.push_back(next);
  s.lighting.ambient_intensity = 0;
  const Vec3d light(6.0, 1.5, 2.3);
  s.lighting.lights[0].position = light;
  s.lighting.lights[0].intensity = 6;
  auto renderer = MakeRenderer(s);
  ASSERT_NE(renderer, nullptr);
  auto cam = Paraboloid(160, 70, 79.5);
  const Vec3d eye(1.5, 1.5, 1.6);
  RenderedFrame f;
  ASSERT_TRUE(renderer->Render(*cam, SE3d::Translation(eye), {}, &f).ok());
  int lit = 0, dark = 0;
  for (int y = 0; y < 160; ++y) {
    for (int x = 0; x < 160; ++x) {
      if (f.IdAt(x, y) != SurfaceId{SurfaceKind::kFloor, 0}) continue;
      camera::Ray ray;
      ASSERT_TRUE(cam->Unproject(Vec2d(x, y), &ray));
      const Vec3d p = eye + f.DepthAt(x, y) * ray.direction;
      const double t = (4.0 - p.x()) / (light.x() - p.x());
      const Vec3d c = p + t * (light - p);
      // Skip points whose line to the light passes within 1 cm of the doorway's edges.
      if (std::abs(c.y() - 1.0) < 0.01 || std::abs(c.y() - 2.0) < 0.01 ||
          std::abs(c.z() - 2.0) < 0.01)
        continue;
      const bool through = c.y() > 1.0 && c.y() < 2.0 && c.z() < 2.0;
      const std::uint8_t* px = f.rgb.row(y) + 3 * x;
      const bool bright = px[0] + px[1] + px[2] > 0;
      EXPECT_EQ(bright, through) << "pixel " << x << ", " << y;
      (through ? lit : dark) += 1;
    }
  }
  EXPECT_GT(lit, 50);
  EXPECT_GT(dark, 500);
}

// Nearest analytic hit of a ray in the test room: walls, floor, ceiling and an axis-aligned box.
SurfaceId AnalyticHit(const Vec3d& o, const Vec3d& d, const Eigen::AlignedBox3d& box, double* t_out,
                      double* margin) {
  struct Cand {
    double t;
    SurfaceId id;
  };
  std::vector<Cand> c;
  auto plane = [&](int axis, double v, SurfaceId id) {
    if (std::abs(d[axis]) < 1e-12) return;
    const double t = (v - o[axis]) / d[axis];
    if (t > 0) c.push_back({t, id});
  };
  plane(1, 0, SurfaceId::Wall(0, 0));
  plane(0, 4, SurfaceId::Wall(0, 1));
  plane(1, 3, SurfaceId::Wall(0, 2));
  plane(0, 0, SurfaceId::Wall(0, 3));
  plane(2, 0, {SurfaceKind::kFloor, 0});
  plane(2, 2.5, {SurfaceKind::kCeiling, 0});
  // The room is convex: the exit point is the nearest plane hit.
  std::sort(c.begin(), c.end(), [](const Cand& a, const Cand& b) { return a.t < b.t; });
  Cand best = c[0];
  *margin = c.size() > 1 ? c[1].t - c[0].t : 1.0;
  // Slab test for the box.
  double t0 = 0, t1 = INFINITY;
  for (int k = 0; k < 3; ++k) {
    const double a = (box.min()[k] - o[k]) / d[k], b = (box.max()[k] - o[k]) / d[k];
    t0 = std::max(t0, std::min(a, b));
    t1 = std::min(t1, std::max(a, b));
  }
  if (t0 <= t1 && t0 < best.t) {
    *margin = std::min({*margin, best.t - t0, t1 - t0});
    best = {t0, {SurfaceKind::kObject, 0}};
  } else if (t0 <= t1 + 1e-3) {
    *margin = std::min(*margin, std::abs(t1 - t0));  // grazes a box edge
  }
  *t_out = best.t;
  return best.id;
}

TEST(SimRenderRenderer, DepthAndIdsMatchTheTrueGeometry) {
  scene::Scene s = Room();
  scene::Object box;
  box.name = "box";
  box.pose = SE3d::Translation({3.0, 2.0, 0});
  box.size = {0.6, 0.4, 0.8};
  box.material = "grey";
  s.objects = {box};
  auto renderer = MakeRenderer(s);
  ASSERT_NE(renderer, nullptr);
  // Odd size with the centre on a pixel: pixel (64, 64) looks straight down.
  auto cam = Paraboloid(129, 60, 64);
  const SE3d pose = SE3d::Translation({1.7, 1.3, 1.6});
  RenderOptions opt;
  opt.shade = false;
  RenderedFrame f;
  ASSERT_TRUE(renderer->Render(*cam, pose, opt, &f).ok());
  EXPECT_EQ(f.IdAt(64, 64), (SurfaceId{SurfaceKind::kFloor, 0}));
  EXPECT_NEAR(f.DepthAt(64, 64), 1.6, 1.6e-6);
  const Eigen::AlignedBox3d truth_box(Vec3d(2.7, 1.8, 0), Vec3d(3.3, 2.2, 0.8));
  int checked = 0, floor_checked = 0;
  for (int y = 0; y < 129; ++y) {
    for (int x = 0; x < 129; ++x) {
      camera::Ray ray;
      if (!cam->Unproject(Vec2d(x, y), &ray)) continue;
      const Vec3d o = pose * ray.origin, d = pose.rotate(ray.direction).normalized();
      double t = 0, margin = 0;
      const SurfaceId want = AnalyticHit(o, d, truth_box, &t, &margin);
      if (margin < 1e-3) continue;  // an edge between two surfaces: either is right
      ASSERT_EQ(f.IdAt(x, y), want) << "pixel " << x << ", " << y;
      EXPECT_NEAR(f.DepthAt(x, y), t, 1e-6 * t) << "pixel " << x << ", " << y;
      ++checked;
      if (want.kind == SurfaceKind::kFloor) ++floor_checked;
    }
  }
  EXPECT_GT(checked, 10000);
  EXPECT_GT(floor_checked, 2000);
}

TEST(SimRenderRenderer, OutsideTheValidRegionIsBlackWithNoIdAndNoNaN) {
  const scene::Scene s = PlaqueRoom();
  auto renderer = MakeRenderer(s);
  ASSERT_NE(renderer, nullptr);
  // A field of view narrower than the image: the disc leaves the corners and a ring outside.
  auto cam = camera::CreateCameraModel(
      {"paraboloid",
       1,
       128,
       128,
       {{"focal_radius", 50}, {"cx", 63.5}, {"cy", 63.5}, {"max_field_angle_deg", 80}}});
  ASSERT_TRUE(cam.ok());
  RenderOptions opt;
  opt.samples_per_pixel = 4;
  opt.read_noise = 0.02;
  RenderedFrame f;
  ASSERT_TRUE(renderer->Render(**cam, SE3d::Translation({2.0, 1.5, 1.6}), opt, &f).ok());
  int outside = 0, inside = 0;
  for (int y = 0; y < 128; ++y) {
    for (int x = 0; x < 128; ++x) {
      EXPECT_FALSE(std::isnan(f.DepthAt(x, y)));
      const std::uint8_t* p = f.rgb.row(y) + 3 * x;
      if (!(*cam)->IsValid(Vec2d(x, y))) {
        ++outside;
        EXPECT_EQ(p[0] + p[1] + p[2], 0) << x << ", " << y;
        EXPECT_EQ(f.IdAt(x, y).kind, SurfaceKind::kNone);
        EXPECT_EQ(f.DepthAt(x, y), 0.0f);
      } else {
        ++inside;
        EXPECT_NE(f.IdAt(x, y).kind, SurfaceKind::kNone);  // a closed room: every ray hits
        EXPECT_GT(f.DepthAt(x, y), 0.0f);
      }
    }
  }
  EXPECT_GT(outside, 3000);
  EXPECT_GT(inside, 5000);
}

TEST(SimRenderRenderer, ExposureScalesAndOptionsAreChecked) {
  const scene::Scene s = Room();
  auto renderer = MakeRenderer(s);
  ASSERT_NE(renderer, nullptr);
  auto cam = Paraboloid(64, 25, 31.5);
  const SE3d pose = SE3d::Translation({2.0, 1.5, 1.6});
  RenderedFrame dim, bright;
  RenderOptions opt;
  opt.gain = 0.5;
  ASSERT_TRUE(renderer->Render(*cam, pose, opt, &dim).ok());
  opt.gain = 1.0;
  opt.shutter = 2.0;
  ASSERT_TRUE(renderer->Render(*cam, pose, opt, &bright).ok());
  long sum_dim = 0, sum_bright = 0;
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 3 * 64; ++x) {
      sum_dim += dim.rgb.row(y)[x];
      sum_bright += bright.rgb.row(y)[x];
    }
  }
  EXPECT_GT(sum_bright, sum_dim * 1.5);
  opt.samples_per_pixel = 0;
  const Status st = renderer->Render(*cam, pose, opt, &dim);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("samples_per_pixel"), std::string::npos) << st.message();
  scene::Scene bad = Room();
  bad.rooms[0].wall_material = "marble";
  auto r = SceneRenderer::Create(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("rooms[0].walls.material"), std::string::npos)
      << r.status().message();
}

}  // namespace
}  // namespace soi::sim
