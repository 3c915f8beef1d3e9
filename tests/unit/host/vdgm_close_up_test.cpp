// Close-ups of the gallery's objects (soi/host/vdgm/close_up.hpp) against the simulator's truth:
// model-based, VDTM and VDGM+VDTM from a rough mesh with missing and extra volume, 24 pinhole
// views with true poses (an oracle: the figures say so) and the simulator's object masks or
// GrabCut's.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "close_up_rig.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::vdgm {
namespace {

using testing::CloseUpRig;

struct MethodTotals {
  double psnr = 0, ssim = 0;
  int boundary = 0;
};

// Per object: model-based, VDTM, VDGM+VDTM (expansion 4 px, the default) and VDGM+VDTM without
// expansion, over four user cameras at 0.55 m (the inputs are at 0.75 m).
struct ObjectResult {
  MethodTotals m[4];
  int views = 0;
};

ObjectResult RunObject(const scene::Scene& scene, const char* object) {
  ObjectResult res;
  auto rig = CloseUpRig::Create(scene, object, 320, 240, 280);
  EXPECT_TRUE(rig.ok()) << rig.status().ToString();
  if (!rig.ok()) return res;
  sim::RoughMeshReport rep;
  auto rough = sim::DegradeMesh((*rig)->true_mesh(), sim::RoughMeshOptions{}, &rep);
  EXPECT_TRUE(rough.ok());
  std::printf("%s: rough mesh %s\n", object, rep.ToString().c_str());
  auto views = (*rig)->Capture(3, 8, 0.75, 10, 60);
  EXPECT_TRUE(views.ok()) << views.status().ToString();
  auto r = CloseUpRenderer::Create(*rough, std::move(*views));
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return res;
  std::printf("  %d views, %d camera triangles, %d degenerate faces dropped\n", (*r)->views(),
              (*r)->triangles(), (*r)->dropped_faces());
  const char* names[4] = {"model", "vdtm", "vdgm", "vdgm-0"};
  for (double az : {25.0, 115.0, 200.0, 290.0}) {
    const geom::SE3d T =
        testing::LookAt(testing::OnSphere((*rig)->centre(), 0.55, az, 30), (*rig)->centre());
    testing::Truth truth;
    EXPECT_TRUE((*rig)->Render(T, &truth).ok());
    ++res.views;
    for (int m = 0; m < 4; ++m) {
      CloseUpOptions o;
      o.method = static_cast<CloseUpMethod>(std::min(m, 2));
      if (m == 3) o.vdgm.expand_px = 0;
      CloseUpFrame f;
      CloseUpStats st;
      EXPECT_TRUE((*r)->Render((*rig)->camera(), T, o, &f, &st).ok());
      image::Image ar;
      EXPECT_TRUE(CloseUpRenderer::Composite(f, truth.background, &ar).ok());
      auto s = testing::ScoreCloseUp(ar, f, truth);
      EXPECT_TRUE(s.ok()) << s.status().ToString();
      if (!s.ok()) continue;
      std::printf(
          "  az %5.1f %-6s PSNR %6.2f dB  SSIM %.3f  boundary errors %4d (silhouette %d px; "
          "blended %d, no triangle %d, occluded %d; %.0f ms)\n",
          az, names[m], s->psnr_db, s->ssim, s->boundary_errors, s->silhouette_px, st.blended,
          st.no_triangle, st.occluded, st.depth_ms + st.vdgm_ms + st.colour_ms);
      res.m[m].psnr += s->psnr_db / 4;
      res.m[m].ssim += s->ssim / 4;
      res.m[m].boundary += s->boundary_errors;
    }
  }
  for (int m = 0; m < 4; ++m) {
    std::printf("  %-6s mean PSNR %.2f dB, SSIM %.3f, boundary errors %d\n", names[m],
                res.m[m].psnr, res.m[m].ssim, res.m[m].boundary);
  }
  return res;
}

// The urn's rough mesh lost its rim (a cap cut flat) and gained volume in patches: VDGM+VDTM
// regains the silhouette and beats both baselines on PSNR and boundary.
TEST(VdgmCloseUp, UrnVdgmVdtmBeatsBothBaselines) {
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const ObjectResult r = RunObject(*scene, "urn");
  ASSERT_EQ(r.views, 4);
  EXPECT_GT(r.m[2].psnr, r.m[1].psnr + 1.0);
  EXPECT_GT(r.m[1].psnr, r.m[0].psnr + 3.0);
  EXPECT_LT(r.m[2].boundary, 0.75 * r.m[1].boundary);
  EXPECT_LT(r.m[2].boundary, 0.75 * r.m[0].boundary);
}

// The bust (a sphere): the masks trim the rough mesh's extra volume (VDGM+VDTM without expansion
// has the fewest boundary errors), but the 4 px expansion brings a ring of floating points back
// that the inputs' silhouettes do not cut (the seed's own Fig. 17 limitation): measured, not
// hidden.
TEST(VdgmCloseUp, BustMasksTrimTheRoughSilhouetteExpansionCostsBoundary) {
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const ObjectResult r = RunObject(*scene, "bronze_bust");
  ASSERT_EQ(r.views, 4);
  EXPECT_LT(r.m[3].boundary, r.m[1].boundary);
  EXPECT_LT(r.m[3].boundary, r.m[0].boundary);
  EXPECT_GT(r.m[2].psnr, r.m[1].psnr);
  EXPECT_GT(r.m[2].boundary, r.m[3].boundary);
}

}  // namespace
}  // namespace soi::vdgm

namespace soi::vdgm {
namespace {

// The stiff layouts of the issue: every camera on one ring at one height (the sea's own frames
// around an object: seen from the rough mesh's centroid, a few millimetres off the ring's axis,
// the directions are nearly co-circular, so CGAL's exact triangulation has a few slivers whose
// cameras mostly do not all see the point: the Eq. 9 / 10 fallbacks carry most pixels), and a user
// camera behind the object from cameras all on one side (points no input sees are left out, never
// coloured).
TEST(VdgmCloseUp, DegenerateCameraLayoutsFallBackToTheSuitableImage) {
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto rig = CloseUpRig::Create(*scene, "urn", 160, 120, 140);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  auto rough = sim::DegradeMesh((*rig)->true_mesh(), sim::RoughMeshOptions{});
  ASSERT_TRUE(rough.ok());
  // One ring at 20 degrees.
  auto ring = (*rig)->Capture(1, 8, 0.75, 20, 20);
  ASSERT_TRUE(ring.ok());
  auto r = CloseUpRenderer::Create(*rough, std::move(*ring));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LE((*r)->triangles(), 6);  // 8 directions: at most 2 * 8 - 4 = 12 on a sphere
  const geom::SE3d T =
      testing::LookAt(testing::OnSphere((*rig)->centre(), 0.55, 10, 35), (*rig)->centre());
  CloseUpFrame f;
  CloseUpStats st;
  ASSERT_TRUE((*r)->Render((*rig)->camera(), T, CloseUpOptions{}, &f, &st).ok());
  std::printf("one ring: %d triangles; blended %d, no triangle %d, occluded %d, unseen %d\n",
              (*r)->triangles(), st.blended, st.no_triangle, st.occluded, st.unseen);
  EXPECT_GT(st.object_pixels, 1000);
  EXPECT_EQ(st.blended + st.no_triangle + st.occluded + st.unseen,
            st.mesh_pixels + st.vdgm.expanded_pixels);
  for (float a : f.alpha) ASSERT_TRUE(a >= 0 && a <= 1);
  // Cameras only on the +x side; the user looks from -x.
  std::vector<InputView> side;
  {
    auto all = (*rig)->Capture(2, 8, 0.75, 10, 50);
    ASSERT_TRUE(all.ok());
    for (InputView& v : *all)
      if ((v.T_world_camera.translation() - (*rig)->centre()).x() > 0.3)
        side.push_back(std::move(v));
  }
  ASSERT_GE(side.size(), 3u);
  auto rs = CloseUpRenderer::Create(*rough, std::move(side));
  ASSERT_TRUE(rs.ok());
  const geom::SE3d back =
      testing::LookAt(testing::OnSphere((*rig)->centre(), 0.55, 180, 20), (*rig)->centre());
  ASSERT_TRUE((*rs)->Render((*rig)->camera(), back, CloseUpOptions{}, &f, &st).ok());
  EXPECT_GT(st.unseen, 1000);  // the back of the urn: no input sees it
  EXPECT_LT(st.object_pixels, st.mesh_pixels);
  // No input at all is refused by name.
  EXPECT_NE(CloseUpRenderer::Create(*rough, {}).status().message().find("no input views"),
            std::string::npos);
}

}  // namespace
}  // namespace soi::vdgm
