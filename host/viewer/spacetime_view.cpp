#include "soi/host/viewer/spacetime_view.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "shell_window.hpp"

namespace soi::viewer {

Result<SpacetimeViewSummary> RunSpacetimeView(const spacetime::SpacetimeCapture& capture,
                                              const SpacetimeViewOptions& o) {
  namespace st = spacetime;
  const st::NavigationSpace& space = capture.space();
  const st::SpacetimeRenderer renderer = capture.renderer();
  // The hull's extent: cameras' coordinates and the span every camera filmed.
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  for (std::size_t c = 0; c < capture.rig().cameras.size(); ++c) {
    const geom::Vec2d uv = space.camera_coords(static_cast<int>(c));
    umin = std::min(umin, uv.x()), umax = std::max(umax, uv.x());
    vmin = std::min(vmin, uv.y()), vmax = std::max(vmax, uv.y());
  }
  const double t0 = space.common_begin_s(), t1 = space.common_end_s();
  st::NavPoint p{0.5 * (umin + umax), 0.5 * (vmin + vmax), 0.5 * (t0 + t1)};
  st::SpacetimeRenderOptions ro;
  SOI_ASSIGN_OR_RETURN(st::SpacetimeFrame first, renderer.Render(p, ro));
  const int W = first.rgb.cols, H = first.rgb.rows;
  Shell shell;
  SOI_RETURN_IF_ERROR(shell.Open(W, H));
  SpacetimeViewSummary summary;
  bool drag_view = false, drag_time = false, quit = false, play = o.play;
  double rate = o.play_rate, render_ms = 0, total_ms = 0;
  auto last = std::chrono::steady_clock::now();
  auto move = [&](double dx, double dy) {
    p.u = std::clamp(p.u + dx * o.camera_units_per_pixel, umin, umax);
    if (space.manifold_dimension() == 2)
      p.v = std::clamp(p.v - dy * o.camera_units_per_pixel, vmin, vmax);
  };
  auto scroll = [&](double notches) {
    p.time_s = std::clamp(p.time_s + notches * o.seconds_per_notch, t0, t1);
  };
  for (std::int64_t frame = 0; !quit; ++frame) {
    SDL_Event e;
    while (SDL_PollEvent(&e)) {
      ImGui_ImplSDL2_ProcessEvent(&e);
      switch (e.type) {
        case SDL_QUIT: quit = true; break;
        case SDL_KEYDOWN:
          if (e.key.keysym.sym == SDLK_ESCAPE) quit = true;
          if (e.key.keysym.sym == SDLK_SPACE && !e.key.repeat) play = !play;
          if (e.key.keysym.sym == SDLK_PLUS || e.key.keysym.sym == SDLK_EQUALS) rate *= 2;
          if (e.key.keysym.sym == SDLK_MINUS) rate /= 2;
          break;
        case SDL_MOUSEBUTTONDOWN:
          drag_view |= e.button.button == SDL_BUTTON_LEFT;
          drag_time |= e.button.button == SDL_BUTTON_MIDDLE;
          break;
        case SDL_MOUSEBUTTONUP:
          if (e.button.button == SDL_BUTTON_LEFT) drag_view = false;
          if (e.button.button == SDL_BUTTON_MIDDLE) drag_time = false;
          break;
        case SDL_MOUSEMOTION:
          if (drag_view) move(e.motion.xrel, e.motion.yrel);
          if (drag_time) scroll(-0.2 * e.motion.yrel);
          break;
        case SDL_MOUSEWHEEL: scroll(e.wheel.y); break;
        default: break;
      }
    }
    for (const ScriptEvent& ev : o.script) {
      if (ev.frame != frame) continue;
      if (ev.kind == ScriptEvent::Kind::kDrag) move(ev.a, ev.b);
      if (ev.kind == ScriptEvent::Kind::kWheel) scroll(ev.a);
    }
    const auto now = std::chrono::steady_clock::now();
    const double dt = o.fixed_dt_s > 0
                          ? o.fixed_dt_s
                          : std::min(0.25, std::chrono::duration<double>(now - last).count());
    last = now;
    if (play) {
      p.time_s += rate * dt;
      if (p.time_s > t1) p.time_s = t0;
    }
    const auto r0 = std::chrono::steady_clock::now();
    SOI_ASSIGN_OR_RETURN(st::SpacetimeFrame f, renderer.Render(p, ro));
    render_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - r0).count();
    total_ms += render_ms;
    SOI_ASSIGN_OR_RETURN(image::Image img, image::Image::FromMat(f.rgb));
    shell.Upload(img);
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplSDL2_NewFrame();
    ImGui::NewFrame();
    ImGui::GetBackgroundDrawList()->AddImage(shell.texture(), ImVec2(0, 0),
                                             ImVec2(static_cast<float>(W), static_cast<float>(H)));
    ImGui::SetNextWindowPos(ImVec2(6, 6), ImGuiCond_Always);
    ImGui::SetNextWindowBgAlpha(0.6f);
    ImGui::Begin("spacetime", nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                     ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoFocusOnAppearing);
    ImGui::Text("u %.2f  v %.2f  t %.3f s  %s x%.2f", p.u, p.v, p.time_s,
                play ? "playing" : "paused", rate);
    ImGui::Text("render %.1f ms; %d frames:", render_ms, f.where.size);
    for (int k = 0; k < f.where.size; ++k) {
      const st::FrameRef& fr = space.frame(f.where.ids[static_cast<std::size_t>(k)]);
      ImGui::Text("  %s #%d  w %.2f",
                  capture.rig().cameras[static_cast<std::size_t>(fr.camera)].name.c_str(), fr.index,
                  f.where.weights[static_cast<std::size_t>(k)]);
    }
    if (f.where.clamped) ImGui::TextColored(ImVec4(1, 0.35f, 0.3f, 1), "outside the hull");
    ImGui::TextUnformatted("drag: view, wheel: time, space: play");
    ImGui::End();
    ImGui::Render();
    glViewport(0, 0, W, H);
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    const bool last_frame = o.frames > 0 && frame + 1 >= o.frames;
    if (last_frame && !o.screenshot.empty())
      SOI_RETURN_IF_ERROR(WriteBackBuffer(o.screenshot, W, H));
    SDL_GL_SwapWindow(shell.window());
    summary.frames = frame + 1;
    if (last_frame) quit = true;
  }
  summary.last = p;
  summary.mean_render_ms = summary.frames > 0 ? total_ms / static_cast<double>(summary.frames) : 0;
  return summary;
}

}  // namespace soi::viewer
