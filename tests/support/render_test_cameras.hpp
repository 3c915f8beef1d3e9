// The ideal paraboloid omnidirectional camera the render tests capture and render with: the
// mirror's circle fills a size x size image.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include "soi/common/camera/camera_model.hpp"

namespace soi::render::testing {

inline std::unique_ptr<camera::CameraModel> Omni(int size) {
  auto c = camera::CreateCameraModel(
      {"paraboloid",
       1,
       size,
       size,
       {{"focal_radius", size / 2.0}, {"cx", (size - 1) / 2.0}, {"cy", (size - 1) / 2.0}}});
  EXPECT_TRUE(c.ok());
  return std::move(c.value());
}

}  // namespace soi::render::testing
