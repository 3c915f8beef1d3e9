// How far apart two cameras of one image size put the same scene: the pixel error a user makes
// who assumes `assumed` while the camera is `actual` (a nominal spec against the true one, or a
// calibration against the truth, for scoring). Points `range_m` away over the lower hemisphere
// the mirror sees (2-degree steps from straight down to the horizon, 5-degree azimuths); RMS
// and maximum over the directions both cameras image. Pure; thread-safe.
#pragma once

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"

namespace soi::camera {

struct CameraDifference {
  double rms_px = 0;
  double max_px = 0;
  int directions = 0;  // directions both cameras image
};

// InvalidArgument for specs of different sizes, a spec that builds no camera (its error), or
// two cameras that share no imaged direction.
Result<CameraDifference> CompareCameras(const CameraSpec& assumed, const CameraSpec& actual,
                                        double range_m = 3.0);

}  // namespace soi::camera
