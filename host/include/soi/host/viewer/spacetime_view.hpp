// The interactive spacetime viewer (spacetime tetrahedra, Section 5.2): the image-space viewer
// of a multi-video capture. Dragging with the left button flies along the cameras (horizontal:
// the camera manifold's u, vertical: v on a grid), the wheel or a middle-button drag scrolls
// through time, space plays and pauses (slow motion with - and +). The overlay shows the
// navigation point, the simplex's frames and weights and the render time. Same window as the
// walk (SDL2, OpenGL, Dear ImGui); scripted input and a screenshot make it testable headless.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/spacetime/capture.hpp"
#include "soi/host/viewer/walk_state.hpp"

namespace soi::viewer {

struct SpacetimeViewOptions {
  double camera_units_per_pixel = 0.01;  // drag: u (and v) per pixel
  double seconds_per_notch = 0.02;       // wheel: time per notch
  double play_rate = 0.25;               // play speed over real time (slow motion)
  bool play = false;
  std::vector<ScriptEvent> script;  // kDrag (dx, dy), kWheel (notches), by frame
  std::filesystem::path screenshot;
  std::int64_t frames = 0;  // quit after this many (0: when closed)
  double fixed_dt_s = 0;    // per frame; 0: the wall clock
};

struct SpacetimeViewSummary {
  std::int64_t frames = 0;
  spacetime::NavPoint last;
  double mean_render_ms = 0;
};

// kUnavailable when no window can be opened.
Result<SpacetimeViewSummary> RunSpacetimeView(const spacetime::SpacetimeCapture& capture,
                                              const SpacetimeViewOptions& options);

}  // namespace soi::viewer
