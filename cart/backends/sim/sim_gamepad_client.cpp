#include "soi/cart/backends/sim/sim_gamepad_client.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace soi::sim {

namespace pb = ::soi::v1::sim;

SimGamepadClient::SimGamepadClient(SimDeviceOptions options, Clock& clock)
    : o_(std::move(options)), clock_(clock) {}

SimGamepadClient::~SimGamepadClient() = default;

Status SimGamepadClient::OnConfigure() {
  auto c =
      SimLink::Connect(o_.socket, "sim-gamepad", std::chrono::milliseconds(o_.reply_timeout_ms));
  if (!c.ok()) return Unavailable("" + c.status().message());
  auto map = SimTimeMap::Measure(*c.value(), clock_);
  if (!map.ok()) return map.status();
  client_ = std::move(c).value();
  map_ = *map;
  return Status::Ok();
}

Status SimGamepadClient::OnCleanup() {
  client_.reset();
  return Status::Ok();
}

Status SimGamepadClient::Poll(hal::GamepadState* state) {
  SOI_RETURN_IF_ERROR(RequireActive("poll"));
  auto g = client_->GetGamepad();
  if (!g.ok()) return Unavailable(name() + ": " + g.status().message());
  if (g->axes_size() != 0 && g->axes_size() != 4) {
    return Corrupt(name() + ": gamepad state with " + std::to_string(g->axes_size()) +
                   " axes, expected 4");
  }
  hal::GamepadState s;
  s.connected = g->connected();
  s.stamp_ns = map_.ToCart(g->stamp_ns());
  for (int i = 0; i < g->axes_size(); ++i) {
    const double a = g->axes(i);
    s.axes[static_cast<std::size_t>(i)] = std::isfinite(a) ? std::clamp(a, -1.0, 1.0) : 0.0;
  }
  s.buttons = g->buttons();
  // A disconnected pad holds nothing, whatever was last set.
  s.deadman = s.connected && g->deadman();
  *state = s;
  return Status::Ok();
}

}  // namespace soi::sim
