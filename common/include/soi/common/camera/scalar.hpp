// Scalar helpers shared by the camera models: the value part of a scalar that may be a
// ceres::Jet (without depending on Ceres), and a small forward-mode dual number used for exact
// derivatives inside root solves and for the models' Jacobians.
// Header-only value types; not synchronised.
#pragma once

#include <array>
#include <cmath>
#include <type_traits>

namespace soi::camera {

// The value of a scalar: itself for arithmetic types, the `a` member for ceres::Jet and Dual.
template <typename T>
inline double ScalarPart(const T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    return static_cast<double>(x);
  } else {
    return ScalarPart(x.a);
  }
}

// Forward-mode dual number with N derivative slots: a + sum_i v[i] e_i.
template <typename T, int N>
struct Dual {
  T a{};
  std::array<T, N> v{};

  Dual() = default;
  Dual(T value) : a(value) {  // NOLINT(google-explicit-constructor)
    v.fill(T(0));
  }
  // Seeds slot `i` with derivative 1 (an independent variable).
  static Dual Variable(T value, int i) {
    Dual d(value);
    d.v[static_cast<size_t>(i)] = T(1);
    return d;
  }

  Dual& operator+=(const Dual& o) { return *this = *this + o; }
  Dual& operator-=(const Dual& o) { return *this = *this - o; }
  Dual& operator*=(const Dual& o) { return *this = *this * o; }
  Dual& operator/=(const Dual& o) { return *this = *this / o; }

  friend Dual operator+(const Dual& x, const Dual& y) {
    Dual r(x.a + y.a);
    for (int i = 0; i < N; ++i) r.v[i] = x.v[i] + y.v[i];
    return r;
  }
  friend Dual operator-(const Dual& x, const Dual& y) {
    Dual r(x.a - y.a);
    for (int i = 0; i < N; ++i) r.v[i] = x.v[i] - y.v[i];
    return r;
  }
  friend Dual operator-(const Dual& x) {
    Dual r(-x.a);
    for (int i = 0; i < N; ++i) r.v[i] = -x.v[i];
    return r;
  }
  friend Dual operator*(const Dual& x, const Dual& y) {
    Dual r(x.a * y.a);
    for (int i = 0; i < N; ++i) r.v[i] = x.v[i] * y.a + x.a * y.v[i];
    return r;
  }
  friend Dual operator/(const Dual& x, const Dual& y) {
    const T inv = T(1) / y.a;
    Dual r(x.a * inv);
    for (int i = 0; i < N; ++i) r.v[i] = (x.v[i] - r.a * y.v[i]) * inv;
    return r;
  }
  friend Dual sqrt(const Dual& x) {
    using std::sqrt;
    Dual r(sqrt(x.a));
    const T k = T(0.5) / r.a;
    for (int i = 0; i < N; ++i) r.v[i] = x.v[i] * k;
    return r;
  }
  friend Dual sin(const Dual& x) {
    using std::cos;
    using std::sin;
    Dual r(sin(x.a));
    const T k = cos(x.a);
    for (int i = 0; i < N; ++i) r.v[i] = x.v[i] * k;
    return r;
  }
  friend Dual cos(const Dual& x) {
    using std::cos;
    using std::sin;
    Dual r(cos(x.a));
    const T k = -sin(x.a);
    for (int i = 0; i < N; ++i) r.v[i] = x.v[i] * k;
    return r;
  }
  friend Dual tan(const Dual& x) {
    using std::tan;
    Dual r(tan(x.a));
    const T k = T(1) + r.a * r.a;
    for (int i = 0; i < N; ++i) r.v[i] = x.v[i] * k;
    return r;
  }
  friend Dual abs(const Dual& x) { return x.a < T(0) ? -x : x; }

  friend bool operator<(const Dual& x, const Dual& y) { return x.a < y.a; }
  friend bool operator>(const Dual& x, const Dual& y) { return x.a > y.a; }
  friend bool operator<=(const Dual& x, const Dual& y) { return x.a <= y.a; }
  friend bool operator>=(const Dual& x, const Dual& y) { return x.a >= y.a; }
};

}  // namespace soi::camera
