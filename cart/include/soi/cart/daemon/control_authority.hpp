// Which API or console client holds control of the cart. At most one client at a time holds
// it; the others watch (docs/architecture.md, "Safety on the cart"). Taking it from another
// client needs `force`; a client that disconnects gives it up.
//
// Thread-safe: the API and console threads ask and change it; the control loop and the status
// snapshot read it.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>

#include "soi/common/core/status.hpp"

namespace soi::cart::daemon {

class ControlAuthority {
 public:
  // Grants control to `client` when nobody holds it, the client already does, or `force`.
  // On refusal, kFailedPrecondition naming the holder.
  Status Acquire(std::uint64_t client, const std::string& name, bool force);
  // Gives control up when `client` holds it; true when it did.
  bool Release(std::uint64_t client);

  bool Holds(std::uint64_t client) const;
  bool Held() const;
  // The holder's name, empty when nobody holds control.
  std::string holder_name() const;

  // Ok when `client` holds control; else kFailedPrecondition saying what to do, with
  // *held_by_another set when another client holds it (the API answers PERMISSION_DENIED then).
  Status Require(std::uint64_t client, bool* held_by_another) const;

 private:
  mutable std::mutex mu_;
  std::uint64_t client_ = 0;  // 0: nobody (client ids start at 1)
  std::string name_;
};

}  // namespace soi::cart::daemon
