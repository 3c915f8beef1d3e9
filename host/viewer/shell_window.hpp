// The window both interactive viewers share (the walk, shell.cpp; the spacetime viewer,
// spacetime_view.cpp): SDL2 video, the window, the OpenGL context, Dear ImGui's context and
// backends and the texture the CPU-rendered view is uploaded to. Internal to host/viewer.
#pragma once

#include <SDL.h>
#include <SDL_opengl.h>
#include <backends/imgui_impl_opengl3.h>
#include <backends/imgui_impl_sdl.h>
#include <imgui.h>

#include <cstdint>
#include <filesystem>
#include <string>

#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::viewer {

// Owns SDL video, the window, the GL context and ImGui's context and backends.
class Shell {
 public:
  ~Shell() {
    if (texture_) glDeleteTextures(1, &texture_);
    if (imgui_gl_) ImGui_ImplOpenGL3_Shutdown();
    if (imgui_sdl_) ImGui_ImplSDL2_Shutdown();
    if (imgui_) ImGui::DestroyContext();
    if (gl_) SDL_GL_DeleteContext(gl_);
    if (window_) SDL_DestroyWindow(window_);
    if (sdl_) SDL_QuitSubSystem(SDL_INIT_VIDEO);
  }
  Status Open(int w, int h) {
    if (SDL_InitSubSystem(SDL_INIT_VIDEO) != 0)
      return Unavailable(std::string("soi walk: no display (SDL: ") + SDL_GetError() + ")");
    sdl_ = true;
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_MAJOR_VERSION, 3);
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_MINOR_VERSION, 0);
    SDL_GL_SetAttribute(SDL_GL_DOUBLEBUFFER, 1);
    window_ = SDL_CreateWindow("soi walk", SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED, w, h,
                               SDL_WINDOW_OPENGL);
    if (!window_)
      return Unavailable(std::string("soi walk: cannot open a window: ") + SDL_GetError());
    gl_ = SDL_GL_CreateContext(window_);
    if (!gl_) return Unavailable(std::string("soi walk: no OpenGL context: ") + SDL_GetError());
    SDL_GL_SetSwapInterval(0);
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    imgui_ = true;
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini beside the user's files
    ImGui::StyleColorsDark();
    imgui_sdl_ = ImGui_ImplSDL2_InitForOpenGL(window_, gl_);
    imgui_gl_ = ImGui_ImplOpenGL3_Init("#version 130");
    if (!imgui_sdl_ || !imgui_gl_) return Unavailable("soi walk: Dear ImGui backends failed");
    glGenTextures(1, &texture_);
    glBindTexture(GL_TEXTURE_2D, texture_);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    return Status::Ok();
  }
  SDL_Window* window() const { return window_; }
  void Upload(const image::Image& rgb) {
    glBindTexture(GL_TEXTURE_2D, texture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glPixelStorei(GL_UNPACK_ROW_LENGTH, static_cast<GLint>(rgb.view().stride / 3));
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, rgb.width(), rgb.height(), 0, GL_RGB, GL_UNSIGNED_BYTE,
                 rgb.row(0));
    glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  }
  // ImGui's OpenGL back end takes the GL texture name as its ImTextureID (a pointer).
  ImTextureID texture() const {
    return reinterpret_cast<ImTextureID>(  // NOLINT(performance-no-int-to-ptr)
        static_cast<std::intptr_t>(texture_));
  }

 private:
  bool sdl_ = false, imgui_ = false, imgui_sdl_ = false, imgui_gl_ = false;
  SDL_Window* window_ = nullptr;
  SDL_GLContext gl_ = nullptr;
  GLuint texture_ = 0;
};

// The back buffer as PNG (GL's rows run bottom-up).
Status WriteBackBuffer(const std::filesystem::path& path, int width, int height);

}  // namespace soi::viewer
