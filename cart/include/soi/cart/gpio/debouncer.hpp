// Software debounce of one digital input, fed with the line's edges (kernel-stamped) and asked
// for a verdict at a later time.
//
// Rule: a change of level is reported only once the line has held the new level for
// `debounce_ns` since its last edge; the change is stamped with the first edge of the burst that
// led to it (the moment the contact first moved). A burst that settles back on the reported
// level (a glitch shorter than the debounce time) reports nothing. A line that never settles
// reports nothing until it does.
//
// Pure and deterministic (no clock of its own: times are passed in). Not thread-safe: a plain
// value type.
#pragma once

#include <cstdint>
#include <optional>

namespace soi::cart::gpio {

struct DebouncedChange {
  bool level = false;         // the new stable (logical) level
  std::int64_t stamp_ns = 0;  // the first edge of the burst
};

class Debouncer {
 public:
  Debouncer() = default;
  explicit Debouncer(std::int64_t debounce_ns, bool initial_level = false)
      : debounce_ns_(debounce_ns < 0 ? 0 : debounce_ns),
        stable_(initial_level),
        raw_(initial_level) {}

  // Forgets any burst in progress and takes `level` as the stable level.
  void Reset(bool level);

  // The line was seen at `level` at `t_ns` (an edge event; a repeated level still counts as an
  // edge, since the event means the contact moved). Edges older than the last one are taken
  // in arrival order.
  void OnEdge(bool level, std::int64_t t_ns);

  // The change that became stable by `now_ns`, if any; a settled glitch is dropped here.
  std::optional<DebouncedChange> Poll(std::int64_t now_ns);

  // When the burst in progress settles (the earliest time Poll can report), if any.
  std::optional<std::int64_t> deadline_ns() const;

  bool stable_level() const { return stable_; }
  bool raw_level() const { return raw_; }
  // Bursts that settled back without a change (glitches ignored).
  std::uint64_t glitches() const { return glitches_; }
  std::int64_t debounce_ns() const { return debounce_ns_; }

 private:
  std::int64_t debounce_ns_ = 0;
  bool stable_ = false;
  bool raw_ = false;
  bool in_burst_ = false;
  std::int64_t first_edge_ns_ = 0;
  std::int64_t last_edge_ns_ = 0;
  std::uint64_t glitches_ = 0;
};

}  // namespace soi::cart::gpio
