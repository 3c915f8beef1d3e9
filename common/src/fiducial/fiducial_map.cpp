#include "soi/common/fiducial/fiducial_map.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace soi::fiducial {
namespace {

std::string Name(std::size_t i, const scene::Fiducial& f) {
  return "fiducials[" + std::to_string(i) + "] (" + std::string(scene::TagFamilyName(f.family)) +
         " id " + std::to_string(f.id) + ")";
}

bool Finite(const geom::SE3d& p) {
  return p.translation().allFinite() && p.rotation().coeffs().allFinite();
}

}  // namespace

Result<FiducialMap> FiducialMap::FromFiducials(std::span<const scene::Fiducial> fiducials) {
  FiducialMap map;
  for (int fam = 0; fam < 2; ++fam) {
    map.by_id_[static_cast<std::size_t>(fam)].assign(
        static_cast<std::size_t>(scene::TagFamilySize(static_cast<scene::TagFamily>(fam))), -1);
  }
  for (std::size_t i = 0; i < fiducials.size(); ++i) {
    const scene::Fiducial& f = fiducials[i];
    const auto fam = static_cast<std::size_t>(f.family);
    if (fam >= map.by_id_.size()) return InvalidArgument(Name(i, f) + ": unknown tag family");
    if (!Finite(f.pose)) return InvalidArgument(Name(i, f) + ": pose is not finite");
    if (!(f.size > 0) || !std::isfinite(f.size)) {
      return InvalidArgument(Name(i, f) + ": size must be a positive number of metres, got " +
                             std::to_string(f.size));
    }
    auto& ids = map.by_id_[fam];
    if (f.id < 0 || static_cast<std::size_t>(f.id) >= ids.size()) {
      return InvalidArgument(Name(i, f) + ": id must be in 0.." + std::to_string(ids.size() - 1));
    }
    int& slot = ids[static_cast<std::size_t>(f.id)];
    if (slot >= 0) {
      return InvalidArgument(Name(i, f) + ": repeats fiducials[" + std::to_string(slot) + "]");
    }
    slot = static_cast<int>(i);
    auto it = std::find(map.families_.begin(), map.families_.end(), f.family);
    if (it == map.families_.end()) {
      map.families_.push_back(f.family);
      it = map.families_.end() - 1;
    }
    map.fiducials_.push_back(
        {f.family, f.id, f.pose, f.size, static_cast<std::uint16_t>(it - map.families_.begin())});
  }
  return map;
}

int FiducialMap::Find(scene::TagFamily family, int id) const {
  const auto fam = static_cast<std::size_t>(family);
  if (fam >= by_id_.size() || id < 0) return -1;
  const auto& ids = by_id_[fam];
  return static_cast<std::size_t>(id) < ids.size() ? ids[static_cast<std::size_t>(id)] : -1;
}

}  // namespace soi::fiducial
