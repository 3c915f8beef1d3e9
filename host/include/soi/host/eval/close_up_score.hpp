// Scoring a close-up against the simulator's truth (docs/vdgm.md): evaluation only, never an
// input of the close-up pipeline, so it lives here and not in host/vdgm.
#pragma once

#include <cstdint>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::eval {

struct CloseUpScore {
  double psnr_db = 0;       // over the true silhouette dilated by 8 px
  double ssim = 0;          // the same region
  int boundary_errors = 0;  // pixels within 8 px of the true silhouette on its wrong side
  int silhouette_px = 0;    // the true silhouette's length in pixels
};

// An AR image (and the alpha it was composited with) against the ideal AR image and the object's
// true silhouette (nonzero = object). kInvalidArgument on size mismatches.
Result<CloseUpScore> ScoreCloseUp(const image::Image& ar, const std::vector<float>& alpha,
                                  const image::Image& truth_ar,
                                  const std::vector<std::uint8_t>& truth_mask);

}  // namespace soi::eval
