// Options of the libgpiod backend: pure, built with or without libgpiod.
#include <algorithm>
#include <cctype>
#include <string_view>

#include "soi/cart/gpio/gpiod_lines.hpp"

namespace soi::cart::gpio {

namespace {

constexpr std::array<std::string_view, 3> kInputKeys = {"estop", "bumper_front", "bumper_rear"};
constexpr std::array<std::string_view, 3> kOutputKeys = {"status_led", "beeper", "fiducial_lights"};

bool AllDigits(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

LineOptions ParseLine(const config::Node& n, bool output) {
  LineOptions l;
  if (!n.defined() || n.IsNull()) return l;
  if (output) {
    n.ExpectMap({"line", "active_low", "default"});
  } else {
    n.ExpectMap({"line", "active_low", "bias"});
  }
  if (!n.IsMap()) return l;
  l.configured = true;
  const config::Node line = n.Required("line", "a line offset (0, 1, ...) or a line name");
  if (line.defined()) {
    if (!line.IsScalar()) {
      line.ErrorExpected("a line offset (0, 1, ...) or a line name");
    } else if (const std::string text = line.yaml().Scalar(); AllDigits(text)) {
      l.offset = static_cast<int>(line.AsInteger(0, 65535, 0));
    } else {
      l.name = line.AsString();
    }
  }
  l.active_low = n.Bool("active_low", false);
  if (output) {
    l.default_value = n.Bool("default", false);
  } else {
    l.bias = n.Enum<Bias>("bias",
                          {{"as-is", Bias::kAsIs},
                           {"disabled", Bias::kDisabled},
                           {"pull-up", Bias::kPullUp},
                           {"pull-down", Bias::kPullDown}},
                          Bias::kAsIs);
  }
  return l;
}

}  // namespace

std::string LineOptions::Describe() const {
  return offset >= 0 ? std::to_string(offset) : "'" + name + "'";
}

Status GpiodOptions::Validate() const {
  if (chip.empty()) return InvalidArgument("gpio.chip: empty, expected a chip name, path or label");
  if (debounce_ms < 0 || debounce_ms > 1000) {
    return InvalidArgument("gpio.debounce_ms: " + std::to_string(debounce_ms) +
                           ", expected 0..1000");
  }
  if (!inputs[0].configured)
    return InvalidArgument("gpio.estop: missing; the e-stop line is required");
  struct Used {
    std::string_view key;
    const LineOptions* line;
  };
  std::vector<Used> used;
  for (std::size_t i = 0; i < 3; ++i) {
    if (inputs[i].configured) used.push_back({kInputKeys[i], &inputs[i]});
    if (outputs[i].configured) used.push_back({kOutputKeys[i], &outputs[i]});
  }
  for (std::size_t i = 0; i < used.size(); ++i) {
    const LineOptions& a = *used[i].line;
    if (a.offset < 0 && a.name.empty())
      return InvalidArgument("gpio." + std::string(used[i].key) + ".line: missing");
    for (std::size_t j = 0; j < i; ++j) {
      const LineOptions& b = *used[j].line;
      if ((a.offset >= 0 && a.offset == b.offset) || (a.offset < 0 && a.name == b.name)) {
        return InvalidArgument("gpio." + std::string(used[i].key) + ".line: " + a.Describe() +
                               " is already gpio." + std::string(used[j].key));
      }
    }
  }
  return Status::Ok();
}

GpiodOptions ParseGpiodOptions(const config::Node& node) {
  GpiodOptions o;
  node.ExpectMap({"type", "chip", "consumer", "debounce_ms", "estop", "bumper_front", "bumper_rear",
                  "status_led", "beeper", "fiducial_lights"});
  if (!node.IsMap()) return o;
  if (node.Has("type") && node["type"].AsString() != "gpiod")
    node["type"].ErrorExpected("'gpiod' (this section is read by the libgpiod backend)");
  o.chip = node.String("chip", o.chip);
  o.consumer = node.String("consumer", o.consumer);
  o.debounce_ms = static_cast<int>(node.Integer("debounce_ms", 0, 1000, o.debounce_ms));
  for (std::size_t i = 0; i < 3; ++i) {
    o.inputs[i] = ParseLine(node[kInputKeys[i]], false);
    o.outputs[i] = ParseLine(node[kOutputKeys[i]], true);
  }
  if (!o.inputs[0].configured) node.Required("estop", "the e-stop line {line: ...}");
  return o;
}

}  // namespace soi::cart::gpio
