// The predictor factory, and the proxy-warp predictor over host/render's warp.
#include <memory>

#include "soi/host/render/proxy_warp.hpp"
#include "soi/host/sea/sea.hpp"

namespace soi::sea {
namespace {

geom::SE3d OffsetTransform(const ProxyOffset& o) {
  const geom::Vec3d t(o.v[0], o.v[1], o.v[2]);
  const geom::Vec3d w(o.v[3], o.v[4], o.v[5]);
  return geom::SE3d(geom::SE3d::ExpSO3(w), t);
}

// Warps the reference to the residual's viewpoint through the proxy. Where the warp has no
// source (the proxy is missed, or the source camera does not see the point) the reference is
// used as it is, so the residual there is a plain difference rather than the whole image.
class ProxyWarpPredictor final : public Predictor {
 public:
  ProxyWarpPredictor(render::ProxyGeometry proxy, int grid_step)
      : proxy_(std::move(proxy)), grid_step_(grid_step) {}
  PredictorKind kind() const override { return PredictorKind::kProxyWarp; }
  bool uses_offsets() const override { return true; }
  Status Predict(const image::Image& source, const View& source_view, const View& target_view,
                 const ProxyOffset& offset, image::Image* out) const override {
    if (source_view.camera == nullptr || target_view.camera == nullptr)
      return InvalidArgument("proxy warp: a view has no camera");
    render::WarpOptions wo;
    wo.grid_step = grid_step_;
    wo.proxy_offset = OffsetTransform(offset);
    const render::WarpField field =
        render::ComputeWarpField(proxy_, {target_view.camera, target_view.T_world_camera},
                                 {source_view.camera, source_view.T_world_camera}, wo);
    image::Image coverage;
    render::ApplyWarp(source, field, *out, &coverage);
    if (out->width() == source.width() && out->height() == source.height()) {
      for (int y = 0; y < out->height(); ++y) {
        const std::uint8_t* c = coverage.row(y);
        const std::uint8_t* s = source.row(y);
        std::uint8_t* o = out->row(y);
        for (int x = 0; x < out->width(); ++x) {
          if (c[x] == 0) {
            const std::ptrdiff_t at = std::ptrdiff_t{3} * x;
            o[at] = s[at];
            o[at + 1] = s[at + 1];
            o[at + 2] = s[at + 2];
          }
        }
      }
    }
    return Status::Ok();
  }

 private:
  render::ProxyGeometry proxy_;
  int grid_step_;
};

}  // namespace

bool ProxyWarpAvailable() {
  return true;
}

Result<std::unique_ptr<Predictor>> MakePredictor(PredictorKind kind,
                                                 const std::optional<scene::Proxy>& proxy) {
  if (kind == PredictorKind::kDifferencing)
    return std::unique_ptr<Predictor>(new DifferencingPredictor());
  if (kind == PredictorKind::kProxyWarp) {
    if (!proxy) return Unavailable("predictor proxy-warp: the scene has no proxy");
    SOI_ASSIGN_OR_RETURN(render::ProxyGeometry g, render::ProxyGeometry::Build(*proxy));
    return std::unique_ptr<Predictor>(new ProxyWarpPredictor(std::move(g), 8));
  }
  return InvalidArgument("unknown predictor kind " + std::to_string(static_cast<int>(kind)));
}

}  // namespace soi::sea
