#include "soi/cart/daemon/odometry_history.hpp"

#include <algorithm>
#include <cmath>

namespace soi::cart::daemon {

void OdometryHistory::Add(const WheelAngles& sample) {
  std::lock_guard lock(mu_);
  if (!samples_.empty() && sample.stamp_ns <= samples_.back().stamp_ns) return;
  samples_.push_back(sample);
  while (samples_.size() > 2 && samples_.back().stamp_ns - samples_.front().stamp_ns > keep_ns_)
    samples_.pop_front();
}

std::optional<WheelAngles> OdometryHistory::At(std::int64_t t_ns, bool* extrapolated) const {
  std::lock_guard lock(mu_);
  if (extrapolated) *extrapolated = false;
  if (samples_.empty()) return std::nullopt;
  if (t_ns <= samples_.front().stamp_ns) return samples_.front();
  if (t_ns >= samples_.back().stamp_ns) {
    if (extrapolated) *extrapolated = t_ns > samples_.back().stamp_ns;
    return samples_.back();
  }
  const auto it =
      std::lower_bound(samples_.begin(), samples_.end(), t_ns,
                       [](const WheelAngles& s, std::int64_t t) { return s.stamp_ns < t; });
  const WheelAngles& b = *it;
  const WheelAngles& a = *std::prev(it);
  const double f =
      static_cast<double>(t_ns - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
  WheelAngles r;
  r.stamp_ns = t_ns;
  r.left_rad = a.left_rad + f * (b.left_rad - a.left_rad);
  r.right_rad = a.right_rad + f * (b.right_rad - a.right_rad);
  r.left_counts =
      a.left_counts + std::llround(f * static_cast<double>(b.left_counts - a.left_counts));
  r.right_counts =
      a.right_counts + std::llround(f * static_cast<double>(b.right_counts - a.right_counts));
  return r;
}

std::optional<WheelAngles> OdometryHistory::Latest() const {
  std::lock_guard lock(mu_);
  if (samples_.empty()) return std::nullopt;
  return samples_.back();
}

std::size_t OdometryHistory::size() const {
  std::lock_guard lock(mu_);
  return samples_.size();
}

}  // namespace soi::cart::daemon
