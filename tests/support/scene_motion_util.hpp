// A scene of one object with a motion, for the motion tests.
#pragma once

#include "soi/common/scene/scene.hpp"

namespace soi::scene::testing {

inline Scene OneObject(const Motion& m, const geom::SE3d& pose = {}) {
  Scene s;
  Object o;
  o.name = "thing";
  o.pose = pose;
  o.motion = m;
  s.objects.push_back(o);
  return s;
}

}  // namespace soi::scene::testing
