// Shared camera fixtures for the camera tests: one representative instance per model.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "camera_specs.hpp"
#include "soi/common/camera/camera_model.hpp"

namespace soi::camera::testing {

inline std::unique_ptr<CameraModel> Make(const CameraSpec& spec) {
  auto r = CreateCameraModel(spec);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? std::move(r).value() : nullptr;
}

inline double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace soi::camera::testing
