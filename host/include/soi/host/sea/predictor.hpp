// Predictors of residual images: how a reference image is carried to a residual's viewpoint
// before the difference is taken (vis2002 section 5: "motion prediction" through the proxy).
// The differencing predictor takes the reference as it is (the ablation's "differencing" row);
// the proxy-warp predictor warps it through the scene's proxy (host/render), optionally with
// per-residual offsets of the proxy registration found by OptimizeOffset.
//
// Predictors are immutable after construction; Predict may be called from many threads.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"

namespace soi::sea {

// One image's camera: the model (borrowed) and its pose T_world_camera.
struct View {
  const camera::CameraModel* camera = nullptr;
  geom::SE3d T_world_camera;
};

// Offsets of the proxy registration for one residual: translation (m) and rotation vector (rad)
// applied to the proxy before warping.
struct ProxyOffset {
  std::array<float, 6> v{0, 0, 0, 0, 0, 0};
  bool zero() const {
    for (float x : v)
      if (x != 0) return false;
    return true;
  }
};

enum class PredictorKind : std::uint8_t { kDifferencing = 0, kProxyWarp = 1 };
const char* PredictorKindName(PredictorKind kind);

class Predictor {
 public:
  virtual ~Predictor() = default;
  virtual PredictorKind kind() const = 0;
  // Whether offsets change the prediction (only then is OptimizeOffset worth running).
  virtual bool uses_offsets() const = 0;
  // The prediction of the target view's image from the source view's (decoded) image, same
  // size as `source` unless the target camera differs.
  virtual Status Predict(const image::Image& source, const View& source_view,
                         const View& target_view, const ProxyOffset& offset,
                         image::Image* out) const = 0;
};

// The reference as it is: the residual is the plain difference of the two images.
class DifferencingPredictor final : public Predictor {
 public:
  PredictorKind kind() const override { return PredictorKind::kDifferencing; }
  bool uses_offsets() const override { return false; }
  Status Predict(const image::Image& source, const View& source_view, const View& target_view,
                 const ProxyOffset& offset, image::Image* out) const override;
};

struct OffsetSearchOptions {
  double translation_step = 0.02;  // metres, first pattern step
  double rotation_step = 0.01;     // radians, first pattern step
  int rounds = 3;                  // step halvings
  int energy_step = 8;             // evaluate the energy on every n-th pixel (1024 / 8 = 128)
};

// Pattern search (coordinate steps, halving) over the six offsets minimising the residual
// energy of `target` against the prediction. Returns zero offsets for a predictor without them.
Result<ProxyOffset> OptimizeOffset(const Predictor& predictor, const image::Image& source,
                                   const View& source_view, const image::Image& target,
                                   const View& target_view, const OffsetSearchOptions& options,
                                   double* energy_before = nullptr, double* energy_after = nullptr);

}  // namespace soi::sea
