// The two ways `soi walk` runs: headless (a path rendered to PNG frames or to a video through an
// ffmpeg subprocess fed raw frames on a pipe) and interactive (an SDL2 window with an OpenGL
// texture of the view and a Dear ImGui overlay: mini-map with the cache state of every capture
// point, frame rate, cache and prefetch statistics).
// Both run on the caller's thread and are not reentrant.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/viewer/view_source.hpp"
#include "soi/host/viewer/walk_state.hpp"

namespace soi::viewer {

struct HeadlessOptions {
  int width = 640, height = 480;
  double fps = 30;  // of the video; also how a YAML path was sampled
  bool progress = true;
};
struct HeadlessSummary {
  std::size_t frames = 0;
  std::size_t clamped = 0;   // frames whose pose lay outside the capture hull
  std::size_t degraded = 0;  // frames with an image of their triangle not in memory
  double mean_covered = 0;
  std::optional<PrefetchInfo> prefetch;  // the prefetcher's state at the end (a sea)
};
// `out` ending in .mp4 / .mkv / .webm is a video (ffmpeg on PATH); otherwise a directory that
// receives frame_00000.png, ...
Result<HeadlessSummary> RenderPath(ViewSource& source, const std::vector<PathSample>& path,
                                   const HeadlessOptions& options,
                                   const std::filesystem::path& out);

struct InteractiveOptions {
  int width = 640, height = 480;  // window and view
  double fov_deg = 60;
  // The paraboloidal mirror sees nothing above its horizon: start looking a little down.
  double pitch_deg = -20;
  WalkOptions walk;
  std::filesystem::path record;      // write the walked path here on exit (CSV)
  std::vector<ScriptEvent> script;   // scripted input, by frame
  std::filesystem::path screenshot;  // back buffer of the last frame as PNG
  std::int64_t frames = 0;           // quit after this many frames (0: when closed)
  // Fixed time step per frame (s); 0 uses the wall clock. Scripted runs use a fixed step so that
  // they are reproducible.
  double fixed_dt_s = 0;
};
struct InteractiveSummary {
  std::int64_t frames = 0;
  ViewerPose last_pose;
  double mean_fps = 0;
};
// kUnavailable when no window can be opened (no display, no OpenGL).
Result<InteractiveSummary> RunInteractive(ViewSource& source, const InteractiveOptions& options);

}  // namespace soi::viewer
