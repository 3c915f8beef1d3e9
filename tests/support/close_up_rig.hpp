// An object filmed for close-ups, with the simulator as the world: N pinhole cameras on a
// hemisphere about a scene object, the simulator's rendered images, masks from its surface ids
// (the oracle) or GrabCut (what a user has), the object's true mesh degraded into the rough
// model, and the truth a user camera is scored against (the full scene's image, the image
// without the object as the AR background, the object's true silhouette). Poses are the truth
// here: an oracle the figures say they use.
#pragma once

#include <cmath>
#include <cstdio>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/common/scene/object_mesh.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/eval/close_up_score.hpp"
#include "soi/host/vdgm/close_up.hpp"
#include "soi/hw_sim/objects/object_capture.hpp"
#include "soi/hw_sim/objects/rough_mesh.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::vdgm::testing {

using geom::Vec3d;

using sim::LookAt;
using sim::OnSphere;

struct Truth {
  image::Image full, background;
  image::Image ar;  // the ideal AR image: the object's true pixels over the background (the
                    // full image also has the object's shadow, which no close-up renders)
  std::vector<std::uint8_t> mask;  // the object's true silhouette
};

class CloseUpRig {
 public:
  // The object `name` of `scene`; cameras of w x h, focal f.
  static Result<std::unique_ptr<CloseUpRig>> Create(const scene::Scene& scene,
                                                    const std::string& name, int w, int h,
                                                    double f) {
    auto rig = std::unique_ptr<CloseUpRig>(new CloseUpRig);
    rig->scene_ = scene;
    for (std::size_t k = 0; k < scene.objects.size(); ++k)
      if (scene.objects[k].name == name) rig->object_ = static_cast<int>(k);
    if (rig->object_ < 0) return NotFound("no object " + name);
    SOI_ASSIGN_OR_RETURN(rig->full_, sim::SceneRenderer::Create(scene));
    scene::Scene without = scene;
    without.objects.erase(without.objects.begin() + rig->object_);
    SOI_ASSIGN_OR_RETURN(rig->background_, sim::SceneRenderer::Create(without));
    SOI_ASSIGN_OR_RETURN(
        rig->true_mesh_,
        scene::ObjectMeshWorld(scene.objects[static_cast<std::size_t>(rig->object_)]));
    rig->camera_ = sim::PinholeSpec(w, h, f);
    SOI_ASSIGN_OR_RETURN(rig->model_, camera::CreateCameraModel(rig->camera_));
    const auto [lo, hi] = scene::Bounds(rig->true_mesh_);
    rig->centre_ = 0.5 * (lo + hi);
    rig->extent_ = (hi - lo).norm();
    return rig;
  }

  const Vec3d& centre() const { return centre_; }
  double extent() const { return extent_; }
  const camera::CameraModel& camera() const { return *model_; }
  const scene::TriangleMesh& true_mesh() const { return true_mesh_; }

  Status Render(const geom::SE3d& T, Truth* t, int spp = 2) const {
    sim::RenderOptions ro;
    ro.samples_per_pixel = spp;
    ro.threads = 2;
    sim::RenderedFrame f, b;
    SOI_RETURN_IF_ERROR(full_->Render(*model_, T, ro, &f));
    SOI_RETURN_IF_ERROR(background_->Render(*model_, T, ro, &b));
    t->full = std::move(f.rgb);
    t->background = std::move(b.rgb);
    t->mask.assign(f.ids.size(), 0);
    const sim::SurfaceId me{sim::SurfaceKind::kObject, static_cast<std::uint32_t>(object_)};
    for (std::size_t i = 0; i < f.ids.size(); ++i)
      t->mask[i] = sim::SurfaceId::Unpack(f.ids[i]) == me;
    t->ar = t->background;
    const int w = t->ar.width();
    for (int y = 0; y < t->ar.height(); ++y)
      for (int x = 0; x < w; ++x)
        if (t->mask[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                    static_cast<std::size_t>(x)])
          std::copy_n(t->full.view().row(y) + 3 * x, 3, t->ar.view().row(y) + 3 * x);
    return Status::Ok();
  }

  // N = rings x per_ring cameras about the object (sim::RingPoses); masks from the simulator's ids
  // (CloseUpRenderer::MaskWithGrabCut replaces them with a user's).
  Result<std::vector<InputView>> Capture(int rings, int per_ring, double radius, double min_elev,
                                         double max_elev) const {
    std::vector<InputView> views;
    for (const geom::SE3d& T :
         sim::RingPoses(centre_, rings, per_ring, radius, min_elev, max_elev)) {
      InputView v;
      v.camera = camera_;
      v.T_world_camera = T;
      Truth t;
      SOI_RETURN_IF_ERROR(Render(T, &t));
      v.rgb = std::move(t.full);
      v.mask = std::move(t.mask);
      views.push_back(std::move(v));
    }
    return views;
  }

 private:
  CloseUpRig() = default;
  scene::Scene scene_;
  int object_ = -1;
  std::unique_ptr<sim::SceneRenderer> full_, background_;
  scene::TriangleMesh true_mesh_;
  camera::CameraSpec camera_;
  std::unique_ptr<camera::CameraModel> model_;
  Vec3d centre_ = Vec3d::Zero();
  double extent_ = 0;
};

using Score = eval::CloseUpScore;

// The AR image against the ideal AR image (eval::ScoreCloseUp).
inline Result<Score> ScoreCloseUp(const image::Image& ar, const CloseUpFrame& frame,
                                  const Truth& t) {
  return eval::ScoreCloseUp(ar, frame.alpha, t.ar, t.mask);
}

}  // namespace soi::vdgm::testing
