#include "soi/cart/daemon/control_authority.hpp"

namespace soi::cart::daemon {

Status ControlAuthority::Acquire(std::uint64_t client, const std::string& name, bool force) {
  std::lock_guard lock(mu_);
  if (client_ != 0 && client_ != client && !force)
    return FailedPrecondition("control is held by " + name_);
  client_ = client;
  name_ = name;
  return Status::Ok();
}

bool ControlAuthority::Release(std::uint64_t client) {
  std::lock_guard lock(mu_);
  if (client_ == 0 || client_ != client) return false;
  client_ = 0;
  name_.clear();
  return true;
}

bool ControlAuthority::Holds(std::uint64_t client) const {
  std::lock_guard lock(mu_);
  return client_ != 0 && client_ == client;
}

bool ControlAuthority::Held() const {
  std::lock_guard lock(mu_);
  return client_ != 0;
}

std::string ControlAuthority::holder_name() const {
  std::lock_guard lock(mu_);
  return name_;
}

Status ControlAuthority::Require(std::uint64_t client, bool* held_by_another) const {
  std::lock_guard lock(mu_);
  if (client_ != 0 && client_ == client) return Status::Ok();
  if (held_by_another != nullptr) *held_by_another = client_ != 0;
  return FailedPrecondition(client_ == 0 ? "acquire control first" : "control is held by " + name_);
}

}  // namespace soi::cart::daemon
