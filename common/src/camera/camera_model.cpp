#include "soi/common/camera/camera_model.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "soi/common/camera/mei.hpp"
#include "soi/common/camera/paraboloid.hpp"
#include "soi/common/camera/paraboloid_nontelecentric.hpp"
#include "soi/common/camera/pinhole_radtan.hpp"
#include "soi/common/camera/scalar.hpp"

namespace soi::camera {
namespace {

template <typename M>
concept HasAnalyticJacobian = requires(const double* k, double* j) {
  M::Jacobian(k, k, j, j);
};

template <typename M>
class ModelCamera final : public CameraModel {
 public:
  static constexpr int kN = M::kNumParams;
  ModelCamera(int width, int height, const std::array<double, kN>& k)
      : CameraModel(width, height), k_(k) {}

  const char* ModelName() const override { return M::kName; }
  bool IsCentral() const override { return !std::is_same_v<M, ParaboloidNonTelecentricModel>; }
  std::span<const char* const> ParameterNames() const override { return M::kParamNames; }
  std::span<const double> Parameters() const override { return k_; }

  bool Project(const Eigen::Vector3d& p, Eigen::Vector2d* pixel) const override {
    double px[2];
    if (!M::Project(k_.data(), p.data(), px)) return false;
    if (!std::isfinite(px[0]) || !std::isfinite(px[1])) return false;
    *pixel << px[0], px[1];
    return true;
  }

  bool Unproject(const Eigen::Vector2d& pixel, Ray* ray) const override {
    double o[3], d[3];
    if (!M::Unproject(k_.data(), pixel.data(), o, d)) return false;
    if (!std::isfinite(d[0] + d[1] + d[2] + o[0] + o[1] + o[2])) return false;
    ray->origin << o[0], o[1], o[2];
    ray->direction << d[0], d[1], d[2];
    return true;
  }

  bool ProjectJacobian(const Eigen::Vector3d& p, Eigen::Vector2d* pixel, RowJacobian23* j_point,
                       double* j_params) const override {
    if constexpr (HasAnalyticJacobian<M>) {
      if (!Project(p, pixel)) return false;
      M::Jacobian(k_.data(), p.data(), j_point != nullptr ? j_point->data() : nullptr, j_params);
      return true;
    } else {
      // Forward-mode duals: slots 0-2 for the point, 3.. for the parameters.
      using D = Dual<double, 3 + kN>;
      std::array<D, kN> k;
      for (int i = 0; i < kN; ++i) k[i] = D::Variable(k_[i], 3 + i);
      const D pd[3] = {D::Variable(p.x(), 0), D::Variable(p.y(), 1), D::Variable(p.z(), 2)};
      D px[2];
      if (!M::Project(k.data(), pd, px)) return false;
      if (!std::isfinite(px[0].a) || !std::isfinite(px[1].a)) return false;
      *pixel << px[0].a, px[1].a;
      for (int r = 0; r < 2; ++r) {
        if (j_point != nullptr) {
          for (int c = 0; c < 3; ++c) (*j_point)(r, c) = px[r].v[c];
        }
        if (j_params != nullptr) {
          for (int c = 0; c < kN; ++c) j_params[r * kN + c] = px[r].v[3 + c];
        }
      }
      return true;
    }
  }

  std::unique_ptr<CameraModel> Clone() const override {
    return std::make_unique<ModelCamera>(*this);
  }

 private:
  std::array<double, kN> k_;
};

std::string Join(std::span<const char* const> names) {
  std::string out;
  for (const char* n : names) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// Range checks, one per model; `k` is complete and finite.
template <typename M>
class Checker {
 public:
  explicit Checker(const std::array<double, M::kNumParams>& k) : k_(k) {}
  Checker& Positive(int i) {
    if (status_.ok() && !(k_[i] > 0)) Fail(i, "must be > 0");
    return *this;
  }
  Checker& Range(int i, double lo, double hi, const char* what) {
    if (status_.ok() && !(k_[i] > lo && k_[i] < hi)) Fail(i, what);
    return *this;
  }
  Checker& Check(bool ok, int i, const std::string& what) {
    if (status_.ok() && !ok) Fail(i, what);
    return *this;
  }
  Status status() const { return status_; }

 private:
  void Fail(int i, const std::string& what) {
    status_ = InvalidArgument(std::string("camera model '") + M::kName + "': parameter '" +
                              M::kParamNames[i] + "' " + what + ", got " + Num(k_[i]));
  }
  const std::array<double, M::kNumParams>& k_;
  Status status_;
};

Status Validate(const std::array<double, ParaboloidModel::kNumParams>& k) {
  using M = ParaboloidModel;
  return Checker<M>(k)
      .Positive(M::kFocalRadius)
      .Range(M::kMaxFieldAngleDeg, 0, 180, "must be in (0, 180) degrees")
      .status();
}

Status Validate(const std::array<double, ParaboloidNonTelecentricModel::kNumParams>& k) {
  using M = ParaboloidNonTelecentricModel;
  return Checker<M>(k)
      .Positive(M::kFocalRadius)
      .Positive(M::kAspect)
      .Positive(M::kMirrorH)
      .Check(k[M::kPinholeDistance] > 0.5 * k[M::kMirrorH], M::kPinholeDistance,
             "must exceed mirror_h / 2 (the pinhole must lie outside the mirror's vertex)")
      .Range(M::kTiltX, -0.5, 0.5, "must be in (-0.5, 0.5) radians")
      .Range(M::kTiltY, -0.5, 0.5, "must be in (-0.5, 0.5) radians")
      .Range(M::kMaxFieldAngleDeg, 0, 170, "must be in (0, 170) degrees")
      .status();
}

Status Validate(const std::array<double, MeiModel::kNumParams>& k) {
  using M = MeiModel;
  return Checker<M>(k)
      .Positive(M::kFx)
      .Positive(M::kFy)
      .Check(k[M::kXi] >= 0, M::kXi, "must be >= 0")
      .Range(M::kMaxFieldAngleDeg, 0, 180, "must be in (0, 180) degrees")
      .status();
}

Status Validate(const std::array<double, PinholeRadTanModel::kNumParams>& k) {
  using M = PinholeRadTanModel;
  return Checker<M>(k).Positive(M::kFx).Positive(M::kFy).status();
}

template <typename M>
Result<std::unique_ptr<CameraModel>> Create(const CameraSpec& spec) {
  const std::string where = std::string("camera model '") + M::kName + "'";
  std::array<double, M::kNumParams> k = M::kDefaults;
  for (const auto& [name, value] : spec.parameters) {
    int index = -1;
    for (int i = 0; i < M::kNumParams; ++i) {
      if (name == M::kParamNames[i]) index = i;
    }
    if (index < 0) {
      return InvalidArgument(where + ": unknown parameter '" + name +
                             "' (expected one of: " + Join(M::kParamNames) + ")");
    }
    if (!std::isfinite(value)) {
      return InvalidArgument(where + ": parameter '" + name + "' must be finite, got " +
                             Num(value));
    }
    k[index] = value;
  }
  for (int i = 0; i < M::kNumParams; ++i) {
    if (std::isnan(k[i])) {
      return InvalidArgument(where + ": missing parameter '" + M::kParamNames[i] +
                             "' (it has no default)");
    }
  }
  SOI_RETURN_IF_ERROR(Validate(k));
  return std::unique_ptr<CameraModel>(std::make_unique<ModelCamera<M>>(spec.width, spec.height, k));
}

constexpr std::array<const char*, 4> kModelNames = {ParaboloidModel::kName,
                                                    ParaboloidNonTelecentricModel::kName,
                                                    MeiModel::kName, PinholeRadTanModel::kName};

}  // namespace

std::span<const char* const> CameraModelNames() {
  return kModelNames;
}

CameraSpec CameraModel::Spec() const {
  CameraSpec spec;
  spec.model = ModelName();
  spec.width = width_;
  spec.height = height_;
  const auto names = ParameterNames();
  const auto values = Parameters();
  for (size_t i = 0; i < names.size(); ++i) spec.parameters[names[i]] = values[i];
  return spec;
}

Result<std::unique_ptr<CameraModel>> CreateCameraModel(const CameraSpec& spec) {
  if (spec.format_version != CameraSpec::kFormatVersion) {
    return Unsupported("camera '" + spec.model + "': format_version " +
                       std::to_string(spec.format_version) + " is not supported (expected " +
                       std::to_string(CameraSpec::kFormatVersion) + ")");
  }
  if (spec.width <= 0 || spec.height <= 0) {
    return InvalidArgument("camera '" + spec.model + "': image size must be positive, got " +
                           std::to_string(spec.width) + " x " + std::to_string(spec.height));
  }
  if (spec.model == ParaboloidModel::kName) return Create<ParaboloidModel>(spec);
  if (spec.model == ParaboloidNonTelecentricModel::kName) {
    return Create<ParaboloidNonTelecentricModel>(spec);
  }
  if (spec.model == MeiModel::kName) return Create<MeiModel>(spec);
  if (spec.model == PinholeRadTanModel::kName) return Create<PinholeRadTanModel>(spec);
  std::string names;
  for (const char* n : kModelNames) names += std::string(names.empty() ? "" : ", ") + n;
  return InvalidArgument("unknown camera model '" + spec.model + "' (expected one of: " + names +
                         ")");
}

CameraSpec NominalParaboloidSpec(int width, int height) {
  CameraSpec spec;
  spec.model = "paraboloid";
  spec.width = width;
  spec.height = height;
  spec.parameters = {{"focal_radius", 0.5 * std::min(width, height)},
                     {"cx", 0.5 * (width - 1)},
                     {"cy", 0.5 * (height - 1)}};
  return spec;
}

Result<CameraSpec> ResizedCameraSpec(const CameraSpec& spec, int width, int height) {
  if (width <= 0 || height <= 0 || spec.width <= 0 || spec.height <= 0) {
    return InvalidArgument("resize camera: " + std::to_string(spec.width) + "x" +
                           std::to_string(spec.height) + " to " + std::to_string(width) + "x" +
                           std::to_string(height) + ": expected positive sizes");
  }
  const double fx = static_cast<double>(width) / spec.width;
  const double fy = static_cast<double>(height) / spec.height;
  if (std::abs(fx - fy) > 1e-12) {
    return InvalidArgument("resize camera: " + std::to_string(spec.width) + "x" +
                           std::to_string(spec.height) + " to " + std::to_string(width) + "x" +
                           std::to_string(height) + ": expected the same factor on both axes");
  }
  const auto names = CameraModelNames();
  if (std::find_if(names.begin(), names.end(), [&](const char* n) { return spec.model == n; }) ==
      names.end()) {
    return InvalidArgument("resize camera: unknown model \"" + spec.model + "\"");
  }
  // Every registered model names its pixel-unit parameters alike.
  CameraSpec out = spec;
  out.width = width;
  out.height = height;
  for (auto& [name, value] : out.parameters) {
    if (name == "focal_radius" || name == "fx" || name == "fy" || name == "s") {
      value *= fx;
    } else if (name == "cx" || name == "cy") {
      value = (value + 0.5) * fx - 0.5;
    }
  }
  return out;
}

}  // namespace soi::camera
