// Which fiducials the camera should see from a pose, and where (the paper's prediction from the
// floor plan and the current estimate): 2-D sight lines against the walls, range limits, the
// tag facing the camera, and every corner projecting inside the image through the camera model.
// Immutable after construction; Predict is const and safe from several threads.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/scene/floor.hpp"

namespace soi::fiducial {

// The smallest tag the live tracker finds 95 % of the time: shortest projected edge, px, as
// detection_limit_bench measures it at 512 and at 1024 px (docs/fiducial-planning.md). The
// planner plans for it; the no-fix diagnosis names tags below it.
inline constexpr double kReliableFootprintPx = 14.0;

// A tag's footprint: the shortest edge of its quad in the image, px.
double QuadFootprint(const std::array<geom::Vec2d, 4>& corners);

struct VisibilityOptions {
  double min_range_m = 0.2;
  double max_range_m = 15.0;
  // Largest angle between the tag's normal and the direction to the camera.
  double max_view_angle_rad = 1.22;  // 70 degrees
  // Predicted tags whose shortest projected edge is below this are left out.
  double min_footprint_px = 4.0;
};

struct PredictedTag {
  int map_index = -1;
  geom::Vec3d direction;               // unit ray to the tag centre, camera frame
  geom::Vec2d centre_px;               // projected centre, full-frame pixels
  std::array<geom::Vec2d, 4> corners;  // projected corners (tag frame (-,-), (+,-), (+,+), (-,+))
  double footprint_px = 0;             // shortest projected edge
  double range_m = 0;
};

class VisibilityPredictor {
 public:
  // `walls` block sight (scene::FloorPlan::walls()), and so do `occluders` in 3-D (the objects,
  // FloorPlan::occluders()); the camera is cloned.
  VisibilityPredictor(const FiducialMap& map, std::vector<scene::Segment> walls,
                      const camera::CameraModel& camera, VisibilityOptions options = {},
                      std::vector<scene::Occluder> occluders = {});

  // Clears `out` and fills it (its capacity is reused: no allocation once it has grown).
  void Predict(const geom::SE3d& T_world_camera, std::vector<PredictedTag>* out) const;

  // Whether the line from the camera to fiducial `map_index` is clear of the walls (on the floor
  // plan) and of the occluders (in 3-D).
  bool SightLineClear(const geom::Vec3d& camera_position, int map_index) const;

  const FiducialMap& map() const { return *map_; }
  const camera::CameraModel& camera() const { return *camera_; }
  const VisibilityOptions& options() const { return options_; }
  const std::vector<scene::Segment>& walls() const { return walls_; }
  const std::vector<scene::Occluder>& occluders() const { return occluders_; }

 private:
  const FiducialMap* map_;
  std::vector<scene::Segment> walls_;
  std::vector<scene::Occluder> occluders_;
  std::unique_ptr<camera::CameraModel> camera_;
  VisibilityOptions options_;
};

}  // namespace soi::fiducial
