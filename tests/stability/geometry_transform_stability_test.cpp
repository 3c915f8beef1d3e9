// Stability of rigid transforms where rounding bites: poses 10 km from the origin, angles
// near zero and near pi, long chains of compositions.
#include <gtest/gtest.h>

#include "soi/common/geometry/transform.hpp"

namespace soi::geom {
namespace {

TEST(SE3Stability, FarFromOrigin) {
  // 10 km off: double keeps ~1e-12 relative, i.e. ~1e-8 m absolute. Relative poses between
  // nearby frames must stay accurate to that level.
  const Vec3d far(1e4, -1e4, 1.5);
  const SE3d a = SE3d::FromAngleAxis(Vec3d(0, 0, 0.3), far);
  const SE3d b = SE3d::FromAngleAxis(Vec3d(0, 0, 0.31), far + Vec3d(0.0254, 0, 0));
  const SE3d rel = a.inverse() * b;
  EXPECT_NEAR(rel.translation().norm(), 0.0254, 1e-9);
  EXPECT_NEAR(SE3d::LogSO3(rel.rotation()).z(), 0.01, 1e-12);
}

TEST(SE3Stability, LongChainStaysOrthonormal) {
  SE3d acc;
  const SE3d step = SE3d::FromAngleAxis(Vec3d(1e-3, -2e-3, 3e-3), Vec3d(1e-2, 0, 0));
  for (int i = 0; i < 100000; ++i) acc = acc * step;
  const Mat3d R = acc.rotationMatrix();
  EXPECT_LT((R * R.transpose() - Mat3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(acc.rotation().norm(), 1.0, 1e-14);
}

TEST(SE3Stability, LogNearPi) {
  for (double eps : {1e-3, 1e-8, 1e-12, 0.0}) {
    const Vec3d w = Vec3d(0, 1, 0) * (M_PI - eps);
    const Vec3d back = SE3d::LogSO3(SE3d::ExpSO3(w));
    EXPECT_TRUE(back.allFinite());
    EXPECT_NEAR(back.norm(), M_PI - eps, 1e-9);
  }
}

TEST(SE3Stability, ExpTinyAngle) {
  const Vec3d w(1e-300, 0, 0);
  const auto q = SE3d::ExpSO3(w);
  EXPECT_TRUE(q.coeffs().allFinite());
  const Vec3d back = SE3d::LogSO3(q);
  EXPECT_TRUE(back.allFinite());
}

}  // namespace
}  // namespace soi::geom
