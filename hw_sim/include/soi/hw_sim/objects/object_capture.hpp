// `soi-sim object-capture`: an object of a scene filmed for close-ups, written as the directory
// `soi close-up` reads (docs/vdgm.md, "Object capture directory"):
//
//   capture.json          the camera, every input view's pose and image, every user camera's
//                         pose and its image of the environment (the AR background), the rough
//                         mesh's file; "poses" says where the poses come from
//   views/view_NNN.png    the input images (N pinhole cameras on rings about the object)
//   users/user_NNN.png    what each user camera sees of the environment without the object
//   rough.obj             the rough model (sim::DegradeMesh of the true mesh)
//   truth/                for scoring only: view_NNN_mask.png (the object's true silhouette in
//                         each input), user_NNN_ar.png (the ideal AR image), user_NNN_mask.png,
//                         true.obj, rough.txt (what the degradation did)
//
// The poses are the simulator's (an oracle; capture.json says so): estimated poses need the
// tracker on a turntable's fiducials, which this capture does not model yet.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/objects/rough_mesh.hpp"

namespace soi::sim {

struct ObjectCaptureOptions {
  std::string object;  // the scene object's name
  int width = 320, height = 240;
  double focal_px = 280;
  int rings = 3, per_ring = 8;  // input cameras: rings x per_ring
  double radius_m = 0.75;
  double min_elevation_deg = 10, max_elevation_deg = 60;
  int users = 8;  // user cameras on a ring between the inputs
  double user_distance_m = 0.55, user_elevation_deg = 30;
  int samples_per_pixel = 2;
  RoughMeshOptions rough;
  Status Validate() const;  // kInvalidArgument naming the field
};

// The capture's geometry, shared with the tests that render objects in process: a pinhole camera
// spec (principal point at the centre, no distortion), a camera at `eye` looking at `target`
// (OpenCV axes: +z forward, y down; world z up) and a point on a sphere about `centre`.
camera::CameraSpec PinholeSpec(int width, int height, double focal_px);
geom::SE3d LookAt(const scene::Vec3d& eye, const scene::Vec3d& target);
scene::Vec3d OnSphere(const scene::Vec3d& centre, double radius, double azimuth_deg,
                      double elevation_deg);
// The input cameras of a capture: `rings` x `per_ring` at `radius` about `centre`, looking at
// it, elevations spread over [min, max] degrees, alternate rings turned by half a step.
std::vector<geom::SE3d> RingPoses(const scene::Vec3d& centre, int rings, int per_ring,
                                  double radius, double min_elevation_deg,
                                  double max_elevation_deg);

// Errors name the object (not in the scene: the names that are), the file that could not be
// written, or the render that failed. `on_image(done, total)` reports progress.
Status CaptureObject(const scene::Scene& scene, const ObjectCaptureOptions& options,
                     const std::filesystem::path& dir,
                     const std::function<void(int, int)>& on_image = {});

}  // namespace soi::sim
