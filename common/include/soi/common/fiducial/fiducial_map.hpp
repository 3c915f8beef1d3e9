// The fiducial map the cart tracks against: every tag's family, id, size and pose, with a
// constant-time lookup by (family, id), and the family list whose order FiducialDetection's
// family_id indexes. Immutable after construction; safe to share between threads.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::fiducial {

inline constexpr int kCornersPerTag = 4;

// Corner k of a tag of edge `size` in the tag frame of scene::Fiducial (x right, y up, z out of
// the printed face), in the detector's order as FiducialDetection stores it: (sx, sy) * size / 2
// with (sx, sy) = (-,-), (+,-), (+,+), (-,+).
inline geom::Vec3d CornerInTag(int k, double size) {
  const double sx = (k == 1 || k == 2) ? 1.0 : -1.0;
  const double sy = k >= 2 ? 1.0 : -1.0;
  return {sx * 0.5 * size, sy * 0.5 * size, 0.0};
}

struct MappedFiducial {
  scene::TagFamily family = scene::TagFamily::kTag36h11;
  int id = 0;
  geom::SE3d pose;                 // T_world_tag (tag frame: scene/scene.hpp)
  double size = 0.16;              // edge of the square the detector finds, metres
  std::uint16_t family_index = 0;  // index into FiducialMap::families()
  geom::Vec3d centre() const { return pose.translation(); }
  // The world point a bearing aims at: the centre for corner -1, else corner 0..3.
  geom::Vec3d Point(int corner) const {
    return corner < 0 ? centre() : pose * CornerInTag(corner, size);
  }
};

class FiducialMap {
 public:
  // kInvalidArgument naming the fiducial (index, family, id) for a non-finite pose, a size
  // that is not positive, an id out of its family's range, or a repeated (family, id).
  static Result<FiducialMap> FromFiducials(std::span<const scene::Fiducial> fiducials);
  static Result<FiducialMap> FromScene(const scene::Scene& scene) {
    return FromFiducials(scene.fiducials);
  }

  const std::vector<MappedFiducial>& fiducials() const { return fiducials_; }
  std::size_t size() const { return fiducials_.size(); }
  const MappedFiducial& operator[](std::size_t i) const { return fiducials_[i]; }
  // Families in order of first appearance; FiducialDetection::family_id indexes this list.
  const std::vector<scene::TagFamily>& families() const { return families_; }
  // Index of the fiducial, or -1 when it is not in the map. No allocation.
  int Find(scene::TagFamily family, int id) const;

 private:
  std::vector<MappedFiducial> fiducials_;
  std::vector<scene::TagFamily> families_;
  // Per family (scene::TagFamily value), map index by id (-1: none).
  std::array<std::vector<int>, 2> by_id_;
};

}  // namespace soi::fiducial
