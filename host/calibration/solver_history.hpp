// What the intrinsics fit and the bundle adjustment both record of a Ceres solve: the cost after
// every iteration, against the time since the solve began (the error-against-run-time figures).
#pragma once

#include <ceres/ceres.h>

#include <chrono>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "soi/host/calibration/problem.hpp"

namespace soi::calib::internal {

using SolveClock = std::chrono::steady_clock;

inline double Seconds(SolveClock::time_point since) {
  return std::chrono::duration<double>(SolveClock::now() - since).count();
}

// Appends a CostSample per iteration to `out` and tells `notify` (when set) of each.
// Not thread-safe: one solve at a time.
class HistoryCallback final : public ceres::IterationCallback {
 public:
  HistoryCallback(std::string stage, SolveClock::time_point start, std::vector<CostSample>* out,
                  const std::function<void(const CostSample&)>* notify)
      : stage_(std::move(stage)), start_(start), out_(out), notify_(notify) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    out_->push_back({stage_, s.iteration, Seconds(start_), s.cost});
    if (notify_ != nullptr && *notify_) (*notify_)(out_->back());
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::string stage_;
  SolveClock::time_point start_;
  std::vector<CostSample>* out_;
  const std::function<void(const CostSample&)>* notify_;
};

}  // namespace soi::calib::internal
