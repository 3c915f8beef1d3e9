// Rendering a virtual camera of the navigation space (Chapter 5): the simplex holding the point,
// its vertex frames each forward-warped by the barycentric-weighted sum of its correspondence
// fields to the others (Eq. 5.1: q_i = v_i o sum_j w_j m_ij), then blended with the barycentric
// weights (Eq. 5.2: q = sum_i w_i q_i). The forward splat goes to the nearest pixel; each pixel
// then samples v_i (bilinear) where the winning splat's field puts its source, so the warp is
// sub-pixel accurate.
//
// - Collisions (two pixels of v_i landing on one of q_i, Section 5.1): the nearer one wins. The
//   disparity rule takes the correspondence's component along the cameras' motion (x for
//   horizontal neighbours, y for vertical ones) as the depth order; between frames of one camera
//   (time edges) the fastest pixel wins. kFastest uses speed everywhere.
// - Disocclusions: where a field stretches (positive divergence) or fails the forward-backward
//   check, the warped pixels' blending weights drop, so what one frame did not see is taken from
//   the others; cracks of a stretching warp are filled from their neighbours, and what no
//   warped frame reaches at all takes the simplex's frames blended unwarped.
// - Colours: every frame through its camera's gain and offset (colour.hpp) as it is blended.
// - The border (where no correspondence is reliable) is cropped.
// - Spatial alignment: with pans (SetPans) every camera's images move so that a chosen point
//   coincides in all of them.
//
// The two baselines for the figures: the nearest frame, and a plain cross-fade of the simplex's
// frames with the same weights and no warp.
//
// Thread-safety: Render is const and may run on many threads at once.
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <string>

#include "soi/common/core/status.hpp"
#include "soi/host/spacetime/colour.hpp"
#include "soi/host/spacetime/correspondence.hpp"
#include "soi/host/spacetime/navigation.hpp"

namespace soi::spacetime {

enum class Method { kSpacetime, kNearest, kCrossFade };
const char* MethodName(Method m);
enum class CollisionRule { kDisparity, kFastest };

struct SpacetimeRenderOptions {
  Method method = Method::kSpacetime;
  CollisionRule collision = CollisionRule::kDisparity;
  bool divergence_weights = true;
  bool colour_correction = true;
  double crop = 0.04;  // fraction of each side cropped
};

struct SpacetimeFrame {
  cv::Mat rgb;    // CV_8UC3, the cropped image
  cv::Rect crop;  // where it lies in the frames' image
  nav::Location where;
  double hole_fraction = 0;  // pixels no warped frame covered (filled by the cross-fade)
};

class SpacetimeRenderer {
 public:
  // `fields` may be null for the baselines; `colours` null for no correction. The space, the
  // frames and the fields must outlive the renderer.
  SpacetimeRenderer(const NavigationSpace& space, FrameSource frames,
                    const CorrespondenceFields* fields, const ColourCorrection* colours);

  Result<SpacetimeFrame> Render(const NavPoint& p, const SpacetimeRenderOptions& options) const;
  // Per-camera panning (spatial alignment, Section 4.5): camera c's images are read as if shifted
  // by -pans[c] pixels. For the warp this is one translation of the output by the weighted mean
  // pan, since the shifts are constant per camera.
  void SetPans(std::vector<geom::Vec2d> pans) { pans_ = std::move(pans); }

 private:
  cv::Mat Corrected(nav::SampleId id, bool correct) const;
  const NavigationSpace* space_;
  FrameSource frames_;
  const CorrespondenceFields* fields_;
  const ColourCorrection* colours_;
  std::vector<geom::Vec2d> pans_;
};

}  // namespace soi::spacetime
