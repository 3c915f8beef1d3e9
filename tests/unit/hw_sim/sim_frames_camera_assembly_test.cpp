// The simulator's mirror assembly: a typical one deviates from the nominal paraboloid by a few
// pixels (enough that a cart must calibrate, little enough that the nominal spec still tracks),
// the draw is reproducible per seed, and the ideal one is the nominal spec itself.
#include <gtest/gtest.h>

#include "soi/common/camera/camera_compare.hpp"
#include "soi/hw_sim/frames/camera_assembly.hpp"
#include "soi/hw_sim/frames/frame_stream.hpp"

namespace soi::sim {
namespace {

TEST(CameraAssembly, TypicalDeviatesByAFewPixelsAndIsReproducible) {
  const camera::CameraSpec nominal = camera::NominalParaboloidSpec(512, 512);
  double worst = 0, sum = 0;
  const int kSeeds = 20;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const Result<camera::CameraSpec> a = AssembleCamera(nominal, AssemblyTolerances{}, seed);
    ASSERT_TRUE(a.ok()) << a.status().ToString();
    EXPECT_EQ(a->model, "paraboloid_nontelecentric");
    const Result<camera::CameraSpec> again = AssembleCamera(nominal, AssemblyTolerances{}, seed);
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(a->parameters, again->parameters);
    const Result<camera::CameraDifference> d = camera::CompareCameras(nominal, *a);
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    EXPECT_GT(d->directions, 2000);
    worst = std::max(worst, d->max_px);
    sum += d->rms_px;
    EXPECT_GT(d->rms_px, 0.3) << "seed " << seed << ": no deviation worth calibrating";
  }
  const double mean = sum / kSeeds;
  RecordProperty("mean_rms_px", std::to_string(mean));
  RecordProperty("worst_px", std::to_string(worst));
  // About 1 % of the image width: a few degrees of bearing near the horizon.
  EXPECT_GT(mean, 2.0);
  EXPECT_LT(mean, 10.0);
  EXPECT_LT(worst, 30.0);
  // Seeds draw different assemblies.
  EXPECT_NE(AssembleCamera(nominal, AssemblyTolerances{}, 1)->parameters,
            AssembleCamera(nominal, AssemblyTolerances{}, 2)->parameters);
}

TEST(CameraAssembly, IdealIsTheNominalSpec) {
  const camera::CameraSpec nominal = camera::NominalParaboloidSpec(640, 480);
  const Result<camera::CameraSpec> a = AssembleCamera(nominal, AssemblyTolerances::Ideal(), 7);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->model, "paraboloid");
  EXPECT_EQ(a->parameters, nominal.parameters);
  EXPECT_DOUBLE_EQ(camera::CompareCameras(nominal, *a)->max_px, 0.0);
}

TEST(CameraAssembly, ErrorsNameWhatIsWrong) {
  camera::CameraSpec pinhole;
  pinhole.model = "pinhole_radtan";
  pinhole.width = pinhole.height = 64;
  EXPECT_NE(AssembleCamera(pinhole, {}, 1).status().message().find("ideal paraboloid"),
            std::string::npos);
  AssemblyTolerances t;
  t.focal_frac = -1;
  EXPECT_NE(AssembleCamera(camera::NominalParaboloidSpec(64, 64), t, 1)
                .status()
                .message()
                .find("focal_frac"),
            std::string::npos);
  t = {};
  t.pinhole_distance_m = 0.03;
  EXPECT_NE(t.Validate().message().find("pinhole_distance_m"), std::string::npos);
  EXPECT_FALSE(ParseAssembly("perfect").ok());
  EXPECT_TRUE(ParseAssembly("ideal")->IsIdeal());
  EXPECT_FALSE(ParseAssembly("typical")->IsIdeal());
}

}  // namespace
}  // namespace soi::sim
