#include "soi/cart/backends/sim/sim_gpio_client.hpp"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <limits>
#include <utility>

namespace soi::sim {

namespace pb = ::soi::v1::sim;
using hal::InputLine;
using hal::OutputLine;

namespace {
constexpr int kMeasureRoundTrips = 16;
}  // namespace

Result<SimTimeMap> SimTimeMap::Measure(SimLink& client, const Clock& cart_clock) {
  SimTimeMap m;
  if (client.hello().lockstep) return m;
  // The offset's error is at most half the round trip, so the quickest of a few round trips
  // wins (a busy machine can stretch one to tens of milliseconds).
  std::int64_t best_rtt = std::numeric_limits<std::int64_t>::max();
  for (int i = 0; i < kMeasureRoundTrips; ++i) {
    const std::int64_t before = cart_clock.NowNs();
    SOI_ASSIGN_OR_RETURN(const std::int64_t sim_now, client.Now());
    const std::int64_t after = cart_clock.NowNs();
    if (after - before < best_rtt) {
      best_rtt = after - before;
      m.offset_ns_ = before + (after - before) / 2 - sim_now;
    }
  }
  // A cart clock that already reads simulator time (soi-cartd's clock: sim) measures an offset
  // of zero within the round trip's error: take it as exactly zero, so stamps from every device
  // agree with the cart's clock instead of differing by their maps' separate errors.
  if (std::abs(m.offset_ns_) <= best_rtt) m.offset_ns_ = 0;
  return m;
}

SimDeviceOptions ParseSimDeviceOptions(const config::Node& node) {
  SimDeviceOptions o;
  node.ExpectMap({"type", "socket", "reply_timeout_ms"});
  if (!node.IsMap()) return o;
  if (node.Has("type") && node["type"].AsString() != "sim")
    node["type"].ErrorExpected("'sim' (this section is read by the simulator backend)");
  o.socket = node.String("socket");
  o.reply_timeout_ms =
      static_cast<int>(node.Integer("reply_timeout_ms", 10, 600000, o.reply_timeout_ms));
  return o;
}

SimGpioClient::SimGpioClient(SimDeviceOptions options, Clock& clock)
    : o_(std::move(options)), clock_(clock) {}

SimGpioClient::~SimGpioClient() = default;

Status SimGpioClient::OnConfigure() {
  auto c = SimLink::Connect(o_.socket, "sim-gpio", std::chrono::milliseconds(o_.reply_timeout_ms));
  if (!c.ok()) return Unavailable("" + c.status().message());
  client_ = std::move(c).value();
  auto map = SimTimeMap::Measure(*client_, clock_);
  Status s = map.ok() ? client_->SubscribeGpio() : map.status();
  if (!s.ok()) {
    client_.reset();
    return s;
  }
  map_ = *map;
  return Status::Ok();
}

Status SimGpioClient::OnActivate() {
  queued_.clear();
  // Edges from before Activate are history: the levels read now replace them.
  SOI_RETURN_IF_ERROR(client_->TakeEvents(std::chrono::milliseconds(0)).status());
  SOI_ASSIGN_OR_RETURN(const pb::GpioState g, client_->GetGpio());
  if (g.inputs_size() < 3)
    return Corrupt("gpio state with " + std::to_string(g.inputs_size()) + " inputs, expected 3");
  // Edges sent between the drain and the reply are already in that state: Collect drops an
  // event that repeats the level it knows, so none is lost or doubled.
  for (int i = 0; i < 3; ++i) level_[static_cast<std::size_t>(i)] = g.inputs(i);
  queued_.push_back({InputLine::kEstop, g.inputs(0), clock_.NowNs()});
  return Status::Ok();
}

Status SimGpioClient::OnDeactivate() {
  queued_.clear();
  Status first;
  for (OutputLine l : {OutputLine::kStatusLed, OutputLine::kBeeper, OutputLine::kFiducialLights}) {
    const Status s =
        client_->SetGpioOutput(static_cast<pb::OutputLine>(static_cast<int>(l)), false);
    if (first.ok() && !s.ok()) first = s;
  }
  return first;
}

Status SimGpioClient::OnCleanup() {
  queued_.clear();
  client_.reset();
  return Status::Ok();
}

Result<bool> SimGpioClient::ReadInput(InputLine line) {
  SOI_RETURN_IF_ERROR(RequireActive("read_input"));
  auto g = client_->GetGpio();
  if (!g.ok()) return g.status().WithContext(name());
  const int i = static_cast<int>(line);
  if (i >= g->inputs_size())
    return Corrupt(name() + ": gpio state has no input " + std::to_string(i));
  return g->inputs(i);
}

Status SimGpioClient::WriteOutput(OutputLine line, bool on) {
  SOI_RETURN_IF_ERROR(RequireActive("write_output"));
  const Status s = client_->SetGpioOutput(static_cast<pb::OutputLine>(static_cast<int>(line)), on);
  return s.ok() ? s : s.WithContext(name());
}

Status SimGpioClient::Collect(std::chrono::milliseconds timeout) {
  auto events = client_->TakeEvents(timeout);
  if (!events.ok()) return Unavailable(name() + ": " + events.status().message());
  for (const pb::Event& e : *events) {
    if (!e.has_gpio()) continue;
    const int line = static_cast<int>(e.gpio().line());
    if (line < 0 || line > 2) continue;  // a newer simulator's line this cart does not have
    bool& level = level_[static_cast<std::size_t>(line)];
    if (e.gpio().active() == level) continue;
    level = e.gpio().active();
    queued_.push_back({static_cast<InputLine>(line), level, map_.ToCart(e.gpio().stamp_ns())});
  }
  return Status::Ok();
}

Status SimGpioClient::WaitEvents(std::int64_t timeout_ns, std::vector<hal::GpioEvent>* events) {
  SOI_RETURN_IF_ERROR(RequireActive("wait_events"));
  if (queued_.empty()) {
    const auto ms = std::chrono::ceil<std::chrono::milliseconds>(
        std::chrono::nanoseconds(std::max<std::int64_t>(timeout_ns, 0)));
    SOI_RETURN_IF_ERROR(Collect(ms));
  } else {
    SOI_RETURN_IF_ERROR(Collect(std::chrono::milliseconds(0)));
  }
  events->insert(events->end(), queued_.begin(), queued_.end());
  queued_.clear();
  return Status::Ok();
}

}  // namespace soi::sim
