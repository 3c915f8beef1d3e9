// Object motion in dynamic scenes (Scene::capabilities.dynamic): where every object is at a
// given scene time. The simulator renders a dynamic scene's frames from SceneAt(scene, t); the
// host never reads it (its cameras' videos are all it has). Pure functions; thread-safe.
#pragma once

#include <cstddef>
#include <vector>

#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::scene {

// T_world_object of objects[index] at scene time t (seconds): its own Motion composed with its
// parents' (ValidateScene guarantees that parents exist and form no cycle).
geom::SE3d ObjectPoseAt(const Scene& scene, std::size_t index, double t);

// Every object's T_world_object at time t, in one pass over the parent chains (what
// ObjectPoseAt gives each, bit for bit on a valid scene).
std::vector<geom::SE3d> ObjectPosesAt(const Scene& scene, double t);

// T_parent_object of one object at time t: its keys (or Object::pose without keys), then its
// spin; its parent's motion aside.
geom::SE3d LocalPoseAt(const Object& object, double t);

// A copy of the scene with every object at its pose at time t (motions kept, so SceneAt of the
// result at the same t is the same scene).
// Object::pose then holds T_world_object; an object whose motion had no keys gets one key at
// t = 0 holding its former Object::pose, so its motion stays the same function of time.
Scene SceneAt(const Scene& scene, double t);

// Whether anything in the scene moves (an object with keys or spin, or riding on one that does).
bool SceneMoves(const Scene& scene);

// The time after which nothing changes any more (the largest key time), or 0 for a scene that
// holds still; +infinity when a motion repeats (a period) or spins forever.
double MotionEnd(const Scene& scene);

}  // namespace soi::scene
