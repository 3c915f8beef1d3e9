// The interactive shell: SDL2 window, OpenGL texture of the CPU-rendered view, Dear ImGui
// overlay. Kept thin; the behaviour lives in WalkState and the ViewSource.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <numbers>
#include <optional>
#include <unordered_set>

#include "shell_window.hpp"
#include "soi/common/image/png.hpp"
#include "soi/host/viewer/walk.hpp"

namespace soi::viewer {
namespace {

bool KeyOf(SDL_Keycode k, WalkKey* key) {
  switch (k) {
    case SDLK_w:
    case SDLK_UP: *key = WalkKey::kForward; return true;
    case SDLK_s:
    case SDLK_DOWN: *key = WalkKey::kBack; return true;
    case SDLK_a: *key = WalkKey::kStrafeLeft; return true;
    case SDLK_d: *key = WalkKey::kStrafeRight; return true;
    case SDLK_q:
    case SDLK_LEFT: *key = WalkKey::kTurnLeft; return true;
    case SDLK_e:
    case SDLK_RIGHT: *key = WalkKey::kTurnRight; return true;
    default: return false;
  }
}

ImU32 CacheColour(CacheState s) {
  switch (s) {
    case CacheState::kFull: return IM_COL32(80, 220, 120, 255);
    case CacheState::kCoarser: return IM_COL32(90, 170, 255, 255);
    case CacheState::kNotLoaded: break;
  }
  return IM_COL32(120, 130, 150, 255);
}

void DrawMap(const ViewSource& source, const std::vector<CacheState>& states,
             const RenderedView& view, const WalkState& walk, float side) {
  const MapInfo& map = source.map();
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImVec2 o = ImGui::GetCursorScreenPos();
  ImGui::Dummy(ImVec2(side, side));
  Eigen::AlignedBox2d box = map.bounds;
  for (const scene::Segment& s : map.walls) box.extend(s.a), box.extend(s.b);
  const double span = std::max(box.sizes().maxCoeff(), 1e-6);
  const float scale = static_cast<float>((side - 8) / span);
  auto at = [&](const geom::Vec2d& p) {
    // North up: world y grows upwards on the map.
    return ImVec2(o.x + 4 + scale * static_cast<float>(p.x() - box.min().x()),
                  o.y + side - 4 - scale * static_cast<float>(p.y() - box.min().y()));
  };
  dl->AddRectFilled(o, ImVec2(o.x + side, o.y + side), IM_COL32(20, 24, 32, 230));
  for (const scene::Segment& s : map.walls)
    dl->AddLine(at(s.a), at(s.b), IM_COL32(200, 200, 200, 255), 1.5f);
  for (std::size_t i = 0; i < map.capture_points.size(); ++i) {
    const geom::Vec2d& p = map.capture_points[i];
    if (!std::isfinite(p.x())) continue;
    const CacheState st = i < states.size() ? states[i] : CacheState::kNotLoaded;
    dl->AddCircleFilled(at(p), st == CacheState::kNotLoaded ? 1.5f : 2.5f, CacheColour(st));
  }
  if (view.sources >= 2) {
    for (int i = 0; i < view.sources; ++i) {
      dl->AddLine(
          at(map.capture_points[view.frames[static_cast<std::size_t>(i)]]),
          at(map.capture_points[view.frames[static_cast<std::size_t>((i + 1) % view.sources)]]),
          IM_COL32(255, 210, 60, 255), 1.5f);
    }
  }
  const ViewerPose& p = walk.pose();
  const double yaw = p.yaw_deg * std::numbers::pi / 180.0;
  const geom::Vec2d here(p.x, p.y);
  const double reach = 0.08 * span;
  const double half = 0.5 * p.fov_deg * std::numbers::pi / 180.0;
  dl->AddTriangleFilled(at(here),
                        at(here + reach * geom::Vec2d(std::cos(yaw + half), std::sin(yaw + half))),
                        at(here + reach * geom::Vec2d(std::cos(yaw - half), std::sin(yaw - half))),
                        IM_COL32(255, 80, 60, 120));
  dl->AddCircleFilled(at(here), 3.5f, IM_COL32(255, 80, 60, 255));
}

}  // namespace

Status WriteBackBuffer(const std::filesystem::path& path, int width, int height) {
  image::Image shot(width, height, image::PixelFormat::kRgb8);
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(width) * 3 *
                                static_cast<std::size_t>(height));
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, buf.data());
  for (int y = 0; y < height; ++y) {  // GL's rows run bottom-up
    std::copy_n(
        buf.data() + static_cast<std::size_t>(height - 1 - y) * static_cast<std::size_t>(width) * 3,
        static_cast<std::size_t>(width) * 3, shot.row(y));
  }
  return image::WritePng(path, shot);
}

Result<InteractiveSummary> RunInteractive(ViewSource& source, const InteractiveOptions& options) {
  SOI_RETURN_IF_ERROR(options.walk.Validate());
  Shell shell;
  SOI_RETURN_IF_ERROR(shell.Open(options.width, options.height));
  ViewerPose start = source.StartPose();
  start.fov_deg = options.fov_deg;
  start.pitch_deg = options.pitch_deg;
  WalkState walk(start, options.walk, [&](const geom::Vec2d& p) { return source.Walkable(p); });
  InteractiveSummary summary;
  using Clock = std::chrono::steady_clock;
  auto last = Clock::now();
  const auto t0 = last;
  double fps = 0, render_ms = 0;
  std::size_t loads = 0;
  // Read rates over a window of about a second (the overlay's "reads per second").
  std::optional<PrefetchInfo> rate_from;
  auto rate_t0 = last;
  double read_mb_s = 0, fetch_per_s = 0;
  bool dragging = false, quit = false;
  RenderedView view;
  const float W = static_cast<float>(options.width), H = static_cast<float>(options.height);
  for (std::int64_t frame = 0; !quit; ++frame) {
    SDL_Event e;
    while (SDL_PollEvent(&e)) {
      ImGui_ImplSDL2_ProcessEvent(&e);
      const bool ui_keys = ImGui::GetIO().WantCaptureKeyboard;
      const bool ui_mouse = ImGui::GetIO().WantCaptureMouse;
      WalkKey key = WalkKey::kForward;  // set by KeyOf
      switch (e.type) {
        case SDL_QUIT: quit = true; break;
        case SDL_KEYDOWN:
          if (ui_keys) break;
          if (e.key.keysym.sym == SDLK_ESCAPE) {
            quit = true;
          } else if (e.key.keysym.sym == SDLK_r && !e.key.repeat) {
            walk.SetRecording(!walk.recording());
          } else if (e.key.keysym.sym == SDLK_PLUS || e.key.keysym.sym == SDLK_EQUALS ||
                     e.key.keysym.sym == SDLK_KP_PLUS) {
            walk.ChangeSpeed(1);
          } else if (e.key.keysym.sym == SDLK_MINUS || e.key.keysym.sym == SDLK_KP_MINUS) {
            walk.ChangeSpeed(-1);
          } else if (KeyOf(e.key.keysym.sym, &key)) {
            walk.KeyDown(key);
          }
          break;
        case SDL_KEYUP:
          if (KeyOf(e.key.keysym.sym, &key)) walk.KeyUp(key);
          break;
        case SDL_MOUSEBUTTONDOWN:
          if (!ui_mouse && e.button.button == SDL_BUTTON_LEFT) dragging = true;
          break;
        case SDL_MOUSEBUTTONUP:
          if (e.button.button == SDL_BUTTON_LEFT) dragging = false;
          break;
        case SDL_MOUSEMOTION:
          if (dragging) walk.Drag(e.motion.xrel, e.motion.yrel);
          break;
        case SDL_MOUSEWHEEL:
          if (!ui_mouse) walk.Wheel(e.wheel.y);
          break;
        default: break;
      }
    }
    ApplyScript(options.script, frame, walk);
    const auto now = Clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    last = now;
    if (frame > 0) fps = fps == 0 ? 1.0 / std::max(dt, 1e-6) : 0.9 * fps + 0.1 / std::max(dt, 1e-6);
    walk.Advance(options.fixed_dt_s > 0 ? options.fixed_dt_s : std::min(dt, 0.25));

    const auto r0 = Clock::now();
    Result<RenderedView> rendered =
        source.Render(walk.pose(), options.width, options.height, walk.velocity());
    if (!rendered.ok()) return rendered.status();
    view = std::move(rendered).value();
    render_ms = std::chrono::duration<double, std::milli>(Clock::now() - r0).count();
    loads += view.loaded;
    shell.Upload(view.rgb);

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplSDL2_NewFrame();
    ImGui::NewFrame();
    ImGui::GetBackgroundDrawList()->AddImage(shell.texture(), ImVec2(0, 0), ImVec2(W, H));
    ImGui::SetNextWindowPos(ImVec2(6, 6), ImGuiCond_Always);
    ImGui::SetNextWindowBgAlpha(0.6f);
    ImGui::Begin("walk", nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                     ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoFocusOnAppearing);
    const ViewerPose& p = walk.pose();
    ImGui::Text("%.1f fps  render %.1f ms", fps, render_ms);
    ImGui::Text("x %.2f  y %.2f  yaw %.0f  fov %.0f", p.x, p.y, p.yaw_deg, p.fov_deg);
    ImGui::Text("speed %.2f m/s  (+/-)", walk.speed_m_s());
    ImGui::Text("%s: %d images, %.0f%% covered", nav::LocateKindName(view.kind), view.sources,
                100.0 * view.covered);
    const std::vector<CacheState> states = source.CacheStates();
    const std::optional<PrefetchInfo> pf = source.Prefetch();
    if (pf) {
      const auto now_rate = Clock::now();
      const double span = std::chrono::duration<double>(now_rate - rate_t0).count();
      if (!rate_from) {
        rate_from = pf;
        rate_t0 = now_rate;
      } else if (span >= 1.0) {
        read_mb_s = static_cast<double>(pf->bytes_read - rate_from->bytes_read) / 1e6 / span;
        fetch_per_s = static_cast<double>(pf->nodes_fetched - rate_from->nodes_fetched) / span;
        rate_from = pf;
        rate_t0 = now_rate;
      }
      ImGui::Text("cut %.1f / %.0f MB, %zu of %zu images", pf->cached_bytes / 1e6,
                  pf->budget_bytes / 1e6, pf->cached_images, pf->total_images);
      ImGui::Text("fetch queue %zu, evict list %zu", pf->fetch_list, pf->evict_list);
      ImGui::Text("reads %.2f MB/s, %.1f nodes/s (%llu fetched)", read_mb_s, fetch_per_s,
                  static_cast<unsigned long long>(pf->nodes_fetched));
      if (view.sources > 0) {
        char levels[96] = "levels used (cut/leaf)";
        for (int i = 0; i < view.sources; ++i) {
          const std::size_t k = static_cast<std::size_t>(i);
          const std::size_t used = std::strlen(levels);
          std::snprintf(levels + used, sizeof levels - used, " %d/%d", view.levels[k],
                        view.leaf_levels[k]);
        }
        ImGui::Text("%s (depth %d)", levels, pf->tree_depth);
      }
      if (pf->load_errors > 0) {
        ImGui::TextColored(ImVec4(1, 0.35f, 0.3f, 1), "%llu load errors: %.60s",
                           static_cast<unsigned long long>(pf->load_errors),
                           pf->last_error.c_str());
      }
    } else {
      ImGui::Text("cache %zu resident, %zu loads", source.Resident().size(), loads);
    }
    if (view.clamped) {
      ImGui::TextColored(ImVec4(1, 0.35f, 0.3f, 1), "outside capture hull (%.2f m)",
                         view.clamp_distance_m);
    }
    if (view.missing > 0) {
      ImGui::TextColored(ImVec4(1, 0.6f, 0.2f, 1), "degraded: %d image(s) not in memory",
                         view.missing);
    }
    // The mini-map's legend.
    ImGui::TextUnformatted("map:");
    for (const auto& [state, name] :
         {std::pair{CacheState::kFull, "full"}, std::pair{CacheState::kCoarser, "coarser"},
          std::pair{CacheState::kNotLoaded, "not loaded"}}) {
      ImGui::SameLine();
      ImGui::TextColored(ImGui::ColorConvertU32ToFloat4(CacheColour(state)), "%s", name);
    }
    if (walk.blocked()) ImGui::TextColored(ImVec4(1, 0.8f, 0.3f, 1), "at the boundary");
    if (walk.recording())
      ImGui::TextColored(ImVec4(1, 0.3f, 0.3f, 1), "REC %zu samples (R)", walk.recorded().size());
    ImGui::End();
    const float side = std::min(200.0f, 0.4f * std::min(W, H));
    ImGui::SetNextWindowPos(ImVec2(W - side - 22, H - side - 22), ImGuiCond_Always);
    ImGui::SetNextWindowBgAlpha(0.6f);
    ImGui::Begin("map", nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                     ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoFocusOnAppearing);
    DrawMap(source, states, view, walk, side);
    ImGui::End();
    ImGui::Render();
    glViewport(0, 0, options.width, options.height);
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());

    const bool last_frame = options.frames > 0 && frame + 1 >= options.frames;
    if (last_frame && !options.screenshot.empty())
      SOI_RETURN_IF_ERROR(WriteBackBuffer(options.screenshot, options.width, options.height));
    SDL_GL_SwapWindow(shell.window());
    summary.frames = frame + 1;
    if (last_frame) quit = true;
  }
  summary.last_pose = walk.pose();
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  summary.mean_fps = seconds > 0 ? static_cast<double>(summary.frames) / seconds : 0;
  if (!options.record.empty()) SOI_RETURN_IF_ERROR(WritePathCsv(options.record, walk.recorded()));
  return summary;
}

}  // namespace soi::viewer
