#include "soi/hw_sim/truth/truth_renderer.hpp"

#include <utility>

#include "soi/hw_sim/render/renderer.hpp"

namespace soi::sim {

TruthRenderer::TruthRenderer(std::unique_ptr<SceneRenderer> renderer)
    : renderer_(std::move(renderer)) {}

TruthRenderer::~TruthRenderer() = default;

Result<std::unique_ptr<TruthRenderer>> TruthRenderer::Create(const scene::Scene& scene) {
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<SceneRenderer> r, SceneRenderer::Create(scene));
  return std::unique_ptr<TruthRenderer>(new TruthRenderer(std::move(r)));
}

Status TruthRenderer::Render(const camera::CameraModel& camera, const geom::SE3d& T_world_camera,
                             const TruthSettings& settings, TruthImage* out) const {
  RenderOptions o;
  o.samples_per_pixel = settings.samples_per_pixel;
  o.threads = settings.threads;
  o.seed = settings.seed;
  RenderedFrame frame;
  SOI_RETURN_IF_ERROR(renderer_->Render(camera, T_world_camera, o, &frame));
  out->seen.resize(frame.ids.size());
  for (std::size_t i = 0; i < frame.ids.size(); ++i)
    out->seen[i] = SurfaceId::Unpack(frame.ids[i]).kind == SurfaceKind::kNone ? 0 : 1;
  out->rgb = std::move(frame.rgb);
  return Status::Ok();
}

}  // namespace soi::sim
