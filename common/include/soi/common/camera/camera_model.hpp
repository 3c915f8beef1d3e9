// Camera models behind one interface, a factory by model name, and the name -> value metadata
// that YAML / JSON files store (CameraSpec). The per-model templated functions (paraboloid.hpp,
// paraboloid_nontelecentric.hpp, mei.hpp, pinhole_radtan.hpp) are what Ceres cost functors
// call; CameraModel wraps them in double precision for everyone else.
//
// Pixel convention for every model: pixel centres at integer coordinates, the image covers
// [-0.5, width - 0.5] x [-0.5, height - 0.5].
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::camera {

// Metadata of one camera: model name, format version, image size and parameter values by name.
// Missing parameters that have a default take it; unknown names are an error.
struct CameraSpec {
  static constexpr int kFormatVersion = 1;
  std::string model;
  int format_version = kFormatVersion;
  int width = 0;
  int height = 0;
  std::map<std::string, double> parameters;
};

// A ray: origin and unit direction, camera frame. Central models put every origin at 0.
struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
};

using RowJacobian23 = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;

// One camera: model, parameters and image size. Immutable after construction, so every const
// member is safe to call from several threads at once. No call allocates.
class CameraModel {
 public:
  virtual ~CameraModel() = default;

  virtual const char* ModelName() const = 0;
  // False for the non-central model (ray origins vary per pixel).
  virtual bool IsCentral() const = 0;
  virtual std::span<const char* const> ParameterNames() const = 0;
  virtual std::span<const double> Parameters() const = 0;
  int width() const { return width_; }
  int height() const { return height_; }

  // Projects a point (or a ray direction, for central models) in the camera frame. False, with
  // `pixel` untouched, when the point is outside the model's field of view; never NaN. The pixel
  // may still fall outside the image (see InImage).
  virtual bool Project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* pixel) const = 0;
  // The ray through a pixel; false outside the model's field of view.
  virtual bool Unproject(const Eigen::Vector2d& pixel, Ray* ray) const = 0;
  // Project plus d pixel / d point (j_point) and d pixel / d parameters (j_params: 2 x
  // NumParameters(), row-major, may be null). Closed form for paraboloid and pinhole_radtan;
  // exact forward-mode derivatives (with the implicit-function theorem through the reflection
  // solve) for the others.
  virtual bool ProjectJacobian(const Eigen::Vector3d& p_cam, Eigen::Vector2d* pixel,
                               RowJacobian23* j_point, double* j_params) const = 0;

  int NumParameters() const { return static_cast<int>(Parameters().size()); }
  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() <= width_ - 0.5 &&
           pixel.y() <= height_ - 0.5;
  }
  // Inside the image and inside the model's field of view.
  bool IsValid(const Eigen::Vector2d& pixel) const {
    Ray ray;
    return InImage(pixel) && Unproject(pixel, &ray);
  }
  // The metadata that recreates this camera through CreateCameraModel.
  CameraSpec Spec() const;
  virtual std::unique_ptr<CameraModel> Clone() const = 0;

 protected:
  CameraModel(int width, int height) : width_(width), height_(height) {}

 private:
  int width_;
  int height_;
};

// The ideal paraboloid filling the image (horizon radius half the smaller side, centred): the
// nominal spec of a mirror sized to its sensor, what a cart assumes before calibration.
CameraSpec NominalParaboloidSpec(int width, int height);

// The same camera with its image resampled to width x height (the same factor on both axes):
// the parameters in pixels scale (focal_radius, fx, fy, the skew s), the principal point moves
// with the pixel grid (centres at integers: c' = (c + 1/2) f - 1/2), the others (distortion,
// mirror shape in metres, angles) stay. What a resampled frame of a calibrated camera needs.
// kInvalidArgument for a non-positive size, different factors on the two axes, or a model not
// registered here (naming it).
Result<CameraSpec> ResizedCameraSpec(const CameraSpec& spec, int width, int height);

// The registered model names.
std::span<const char* const> CameraModelNames();

// Builds a camera from metadata. Errors name the model, parameter and the expected value:
// unknown model or parameter names, missing parameters without a default, unsupported format
// versions, non-finite or out-of-range values.
Result<std::unique_ptr<CameraModel>> CreateCameraModel(const CameraSpec& spec);

}  // namespace soi::camera
