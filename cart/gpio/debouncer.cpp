#include "soi/cart/gpio/debouncer.hpp"

namespace soi::cart::gpio {

void Debouncer::Reset(bool level) {
  stable_ = raw_ = level;
  in_burst_ = false;
}

void Debouncer::OnEdge(bool level, std::int64_t t_ns) {
  raw_ = level;
  if (!in_burst_) {
    in_burst_ = true;
    first_edge_ns_ = t_ns;
    last_edge_ns_ = t_ns;
    return;
  }
  // Kernel stamps of one line are ordered; guard anyway so a late stamp never shortens the hold.
  if (t_ns > last_edge_ns_) last_edge_ns_ = t_ns;
}

std::optional<std::int64_t> Debouncer::deadline_ns() const {
  if (!in_burst_) return std::nullopt;
  return last_edge_ns_ + debounce_ns_;
}

std::optional<DebouncedChange> Debouncer::Poll(std::int64_t now_ns) {
  if (!in_burst_ || now_ns < last_edge_ns_ + debounce_ns_) return std::nullopt;
  in_burst_ = false;
  if (raw_ == stable_) {
    ++glitches_;
    return std::nullopt;
  }
  stable_ = raw_;
  return DebouncedChange{stable_, first_edge_ns_};
}

}  // namespace soi::cart::gpio
