// The HAL lifecycle every backend shares: transitions in order, a failed hook leaves kError,
// Cleanup is the way out, and cyclic calls refuse an inactive device with its name.
#include <gtest/gtest.h>

#include <vector>

#include "soi/common/hal/device.hpp"

namespace soi::hal {
namespace {

// A device whose hooks record calls and fail on request.
class RecordingDevice final : public Device {
 public:
  std::string name() const override { return "test:dev0"; }
  std::vector<std::string> calls;
  bool fail_activate = false;
  Status Cycle() {
    SOI_RETURN_IF_ERROR(RequireActive("cycle"));
    return Status::Ok();
  }

 protected:
  Status OnConfigure() override { return Record("configure"); }
  Status OnActivate() override {
    if (fail_activate) return Unavailable("/dev/ttyUSB0: no such device");
    return Record("activate");
  }
  Status OnDeactivate() override { return Record("deactivate"); }
  Status OnCleanup() override { return Record("cleanup"); }

 private:
  Status Record(const char* what) {
    calls.emplace_back(what);
    return Status::Ok();
  }
};

TEST(HalDevice, NormalLifecycle) {
  RecordingDevice d;
  EXPECT_EQ(d.state(), DeviceState::kUnconfigured);
  ASSERT_TRUE(d.Configure().ok());
  EXPECT_FALSE(d.Cycle().ok());
  ASSERT_TRUE(d.Activate().ok());
  EXPECT_TRUE(d.Cycle().ok());
  ASSERT_TRUE(d.Deactivate().ok());
  ASSERT_TRUE(d.Cleanup().ok());
  EXPECT_EQ(d.calls, (std::vector<std::string>{"configure", "activate", "deactivate", "cleanup"}));
}

TEST(HalDevice, OutOfOrderTransitionIsRefusedWithState) {
  RecordingDevice d;
  const Status s = d.Activate();
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(s.message(), "test:dev0: activate needs state inactive, device is unconfigured");
  EXPECT_TRUE(d.calls.empty());
}

TEST(HalDevice, FailedHookLeavesErrorUntilCleanup) {
  RecordingDevice d;
  d.fail_activate = true;
  ASSERT_TRUE(d.Configure().ok());
  const Status s = d.Activate();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_EQ(s.message(), "test:dev0: activate: /dev/ttyUSB0: no such device");
  EXPECT_EQ(d.state(), DeviceState::kError);
  EXPECT_FALSE(d.Configure().ok());
  ASSERT_TRUE(d.Cleanup().ok());
  EXPECT_EQ(d.state(), DeviceState::kUnconfigured);
}

TEST(HalDevice, CleanupOfActiveDeviceDeactivatesFirst) {
  RecordingDevice d;
  ASSERT_TRUE(d.Configure().ok());
  ASSERT_TRUE(d.Activate().ok());
  ASSERT_TRUE(d.Cleanup().ok());
  EXPECT_EQ(d.calls, (std::vector<std::string>{"configure", "activate", "deactivate", "cleanup"}));
}

}  // namespace
}  // namespace soi::hal
