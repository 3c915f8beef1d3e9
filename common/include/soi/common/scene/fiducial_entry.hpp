// A fiducial entry in the scene file's syntax, for every file that lists tags: the scene itself
// and a surveyed fiducial map (fiducial/survey.hpp). docs/scene-format.md specifies the fields.
#pragma once

#include <span>
#include <string_view>

#include "soi/common/config/yaml.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::scene {

// A tag's frame from the normal it faces: x horizontal to the viewer's right, y = z x x (a floor
// or ceiling tag takes x from the world's x axis).
geom::SE3d TagPoseFromNormal(const Vec3d& position, const Vec3d& normal);

// {family, id, position, normal | quaternion, size, mount}. `extra_keys` are the caller's own
// keys, which the caller reads; errors are recorded on `n`'s document.
Fiducial ReadFiducial(const config::Node& n, std::span<const std::string_view> extra_keys = {});

}  // namespace soi::scene
