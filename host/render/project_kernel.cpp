// Batched projection of proxy points into a source camera (warp_kernel.hpp).
#include <immintrin.h>

#include "blend_kernel.hpp"
#include "warp_kernel.hpp"

namespace soi::render::detail {

static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "points are packed xyz triples");

void ProjectPointsScalar(const SourceGrid& s, bool at_infinity, const Eigen::Vector3f* p,
                         std::size_t n, float* sx, float* sy) {
  for (std::size_t i = 0; i < n; ++i) ProjectInto(s, at_infinity, p[i], sx + i, sy + i);
}

__attribute__((target("avx2,fma"))) void ProjectPointsAvx2(const SourceGrid& s, bool at_infinity,
                                                           const Eigen::Vector3f* p, std::size_t n,
                                                           float* sx, float* sy) {
  const SourceProjector& pr = s.projector;
  if (!pr.paraboloid) {
    ProjectPointsScalar(s, at_infinity, p, n, sx, sy);
    return;
  }
  const Eigen::Matrix3f& R = s.R_camera_world;
  __m256 r[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[i][j] = _mm256_set1_ps(R(i, j));
  }
  const Eigen::Vector3f t = at_infinity ? Eigen::Vector3f::Zero() : s.t_camera_world;
  const __m256 tx = _mm256_set1_ps(t.x()), ty = _mm256_set1_ps(t.y()), tz = _mm256_set1_ps(t.z());
  const __m256 focal = _mm256_set1_ps(static_cast<float>(pr.focal_radius));
  const __m256 cx = _mm256_set1_ps(static_cast<float>(pr.cx));
  const __m256 cy = _mm256_set1_ps(static_cast<float>(pr.cy));
  const __m256 tmax2 = _mm256_set1_ps(static_cast<float>(pr.tmax2));
  const __m256 zero = _mm256_setzero_ps(), lo = _mm256_set1_ps(-0.5f);
  const __m256 u_max = _mm256_set1_ps(static_cast<float>(pr.camera->width()) - 0.5f);
  const __m256 v_max = _mm256_set1_ps(static_cast<float>(pr.camera->height()) - 0.5f);
  const __m256 nan = _mm256_set1_ps(kNaN);
  const __m256i xyz = _mm256_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21);
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const float* b = p[i].data();
    const __m256 x = _mm256_i32gather_ps(b, xyz, 4);
    const __m256 y = _mm256_i32gather_ps(b + 1, xyz, 4);
    const __m256 z = _mm256_i32gather_ps(b + 2, xyz, 4);
    const __m256 qx =
        _mm256_fmadd_ps(r[0][2], z, _mm256_fmadd_ps(r[0][1], y, _mm256_fmadd_ps(r[0][0], x, tx)));
    const __m256 qy =
        _mm256_fmadd_ps(r[1][2], z, _mm256_fmadd_ps(r[1][1], y, _mm256_fmadd_ps(r[1][0], x, ty)));
    const __m256 qz =
        _mm256_fmadd_ps(r[2][2], z, _mm256_fmadd_ps(r[2][1], y, _mm256_fmadd_ps(r[2][0], x, tz)));
    const __m256 r2 = _mm256_fmadd_ps(qy, qy, _mm256_mul_ps(qx, qx));
    const __m256 norm = _mm256_sqrt_ps(_mm256_fmadd_ps(qz, qz, r2));
    // |q| - z: two non-negative terms for the lower hemisphere, no cancellation.
    const __m256 denom = _mm256_sub_ps(norm, qz);
    __m256 ok = _mm256_and_ps(_mm256_cmp_ps(norm, zero, _CMP_GT_OQ),
                              _mm256_cmp_ps(denom, zero, _CMP_GT_OQ));
    ok = _mm256_and_ps(
        ok, _mm256_cmp_ps(r2, _mm256_mul_ps(_mm256_mul_ps(tmax2, denom), denom), _CMP_LE_OQ));
    const __m256 scale = _mm256_div_ps(focal, denom);
    const __m256 u = _mm256_fmadd_ps(scale, qx, cx), v = _mm256_fmadd_ps(scale, qy, cy);
    ok = _mm256_and_ps(
        ok, _mm256_and_ps(_mm256_cmp_ps(u, lo, _CMP_GE_OQ), _mm256_cmp_ps(v, lo, _CMP_GE_OQ)));
    ok = _mm256_and_ps(ok, _mm256_and_ps(_mm256_cmp_ps(u, u_max, _CMP_LE_OQ),
                                         _mm256_cmp_ps(v, v_max, _CMP_LE_OQ)));
    _mm256_storeu_ps(sx + i, _mm256_blendv_ps(nan, u, ok));
    _mm256_storeu_ps(sy + i, _mm256_blendv_ps(nan, v, ok));
  }
  ProjectPointsScalar(s, at_infinity, p + i, n - i, sx + i, sy + i);
}

void ProjectPoints(const SourceGrid& s, bool at_infinity, const Eigen::Vector3f* p, std::size_t n,
                   float* sx, float* sy) {
  if (HaveAvx2()) {
    ProjectPointsAvx2(s, at_infinity, p, n, sx, sy);
  } else {
    ProjectPointsScalar(s, at_infinity, p, n, sx, sy);
  }
}

}  // namespace soi::render::detail
