// Colour correction between the cameras (Section 4.5, after [SGSS08]): a gain and an offset per
// colour channel and camera, relative to the reference camera, estimated in the least-squares
// sense from the correspondences the fields already give. Pairs of cameras are fitted first,
// each by RANSAC whose samples come from different cells of a 4 x 4 grid over the image (so a
// large uniform region cannot dominate), then refitted on the inliers; the pairs' relations are
// then solved together for one (gain, offset) per camera (a grid's loops averaged, not chained).
// Applied on the fly at rendering: v' = gain * v + offset.
#pragma once

#include <array>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/spacetime/correspondence.hpp"
#include "soi/host/spacetime/navigation.hpp"

namespace soi::spacetime {

struct ColourModel {
  std::array<double, 3> gain{1, 1, 1};
  std::array<double, 3> offset{0, 0, 0};  // 8-bit levels
};

struct ColourOptions {
  int grid = 4;                // grid x grid cells for RANSAC's samples
  int iterations = 200;        // RANSAC trials per pair and channel
  double inlier_levels = 8;    // |residual| in 8-bit levels
  int samples_per_edge = 400;  // reliable correspondences drawn per edge
  std::uint64_t seed = 1;
};

struct ColourCorrection {
  std::vector<ColourModel> cameras;        // per rig camera; cameras[0] is the identity
  double inlier_rate = 0;                  // over every pair and channel
  double diff_before = 0, diff_after = 0;  // mean |difference| (levels) at inlier matches
  int pairs = 0;
  std::string ToString() const;
};

using FrameSource = CorrespondenceFields::FrameSource;

// Errors: a camera that no edge links to another camera (it cannot be corrected).
Result<ColourCorrection> EstimateColourCorrection(const NavigationSpace& space,
                                                  const FrameSource& frames,
                                                  const CorrespondenceFields& fields,
                                                  const ColourOptions& options = {});

}  // namespace soi::spacetime
