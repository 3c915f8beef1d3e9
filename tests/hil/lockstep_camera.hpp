// soi-sim in lockstep as a child process with a 256 x 256 camera at 20 Hz, and the cart's `sim`
// camera backend (SimCameraSource) on it, configured, negotiated and active: what the capture
// pipeline's hil tests start from. Call Start inside ASSERT_NO_FATAL_FAILURE.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <optional>
#include <string>

#include "sim_process.hpp"
#include "soi/cart/backends/sim/sim_camera_source.hpp"
#include "soi/hw_sim/sim_client.hpp"
#include "temp_path.hpp"

namespace soi::sim::hil {

inline constexpr std::int64_t kLockstepCameraPeriodNs = 50'000'000;  // --camera-rate 20

struct LockstepCamera {
  std::string socket;
  std::unique_ptr<SimProcess> process;
  std::unique_ptr<SimClient> control;  // steps the simulator
  std::optional<SimCameraSource> camera;
  hal::FrameFormat format;

  void Start(const std::string& stem, hal::PixelFormat pixel_format) {
    socket = TempPath(stem + "-ctl");
    process = std::make_unique<SimProcess>(
        std::vector<std::string>{"--scene", "office", "--control", socket, "--camera-size",
                                 "256x256", "--camera-rate", "20", "--lockstep"});
    ASSERT_TRUE(process->WaitReady());
    auto c = SimClient::Connect(socket, stem);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    control = std::move(*c);
    camera.emplace(socket);
    ASSERT_TRUE(camera->Configure().ok());
    hal::FrameFormat wanted;
    wanted.pixel_format = pixel_format;
    auto f = camera->Negotiate(wanted);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    format = *f;
    ASSERT_TRUE(camera->Activate().ok());
  }
};

}  // namespace soi::sim::hil
