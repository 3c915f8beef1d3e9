// Close-ups of an object for AR (ar-vdgm-vdtm, Sections 3-5): from a rough mesh and N images of
// the object with their poses and foreground masks, the image of the object at a user camera,
// to be composited over that camera's own view of the environment.
//
// Offline (Create): the rough mesh built for ray queries (Embree, raytrace::ProxyGeometry), its
// depth map at every input camera (e_n of Eq. 3), the spherical Delaunay triangulation of the
// camera positions' directions from the object's centre (navspace, CGAL) with each camera's
// incident triangles, and per-vertex colours for the model-based baseline.
//
// Online (Render), per pixel of the user camera:
//  1. the rough mesh's depth (a ray cast); kVdgmVdtm modifies it (depth_modification.hpp);
//  2. p_j regained from the depth; visibility in input n when d_nj - e_ni < theta_VC (Eq. 3; a
//     pixel where the mesh has no depth at camera n occludes nothing);
//  3. the suitable image n^ = argmax_n v_nj s_nj, s the cosine between the view directions + 1
//     (Eq. 4-5);
//  4. among the triangles incident to n^, the one the segment from t_U to p_j crosses
//     (barycentric coordinates of the crossing >= 0, Eq. 6-7), and the colour as the weighted
//     sum of the three images (Eq. 8); when no triangle is found (Eq. 9) or one of its cameras
//     does not see p_j (Eq. 10), the suitable image's colour;
//  5. only foreground pixels of the inputs contribute: a pixel's alpha is the weight of the
//     images whose mask holds it (our reading: the inputs' smooth silhouettes then bound the
//     expanded region), so the composite shows the user's background where they agree there is
//     none.
// Baselines: kModelBased (the rough mesh with its vertex colours) and kVdtm (steps 2-4 on the
// rough depth, every input pixel foreground: Debevec's VDTM per pixel, as the seed's baseline).
//
// Thread-safety: Create's result is immutable but for the VDGM warm start, so one renderer per
// user camera (thread); Render is not reentrant.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/scene/object_mesh.hpp"
#include "soi/host/vdgm/depth_modification.hpp"

namespace soi::vdgm {

struct InputView {
  camera::CameraSpec camera;
  geom::SE3d T_world_camera;
  image::Image rgb;                // kRgb8, the camera's size
  std::vector<std::uint8_t> mask;  // Omega_n: width * height, nonzero = the object; empty = all
};

enum class CloseUpMethod { kModelBased, kVdtm, kVdgmVdtm };
const char* CloseUpMethodName(CloseUpMethod m);
Result<CloseUpMethod> ParseCloseUpMethod(const std::string& name);  // model, vdtm, vdgm

struct CloseUpOptions {
  CloseUpMethod method = CloseUpMethod::kVdgmVdtm;
  ModifyOptions vdgm;          // kVdgmVdtm only
  double visibility_m = 0.01;  // theta_VC
  Status Validate() const;
};

struct CloseUpStats {
  int mesh_pixels = 0;    // the rough mesh's region at the user camera
  int object_pixels = 0;  // pixels with a colour (alpha > 0)
  int blended = 0;        // Eq. 8
  int no_triangle = 0;    // Eq. 9: the suitable image's colour
  int occluded = 0;       // Eq. 10: the suitable image's colour
  int unseen = 0;         // p_j visible in no input
  double depth_ms = 0, vdgm_ms = 0, colour_ms = 0;
  ModifyStats vdgm;
};

struct CloseUpFrame {
  image::Image rgb;          // kRgb8, the object's colour (not multiplied by alpha)
  std::vector<float> alpha;  // width * height in [0, 1]
};

class CloseUpRenderer {
 public:
  // kInvalidArgument naming the view or face: fewer than one view, a camera spec that does not
  // build, an image or mask of another size, an empty mesh (degenerate faces are dropped and
  // counted in dropped_faces()).
  static Result<std::unique_ptr<CloseUpRenderer>> Create(const scene::TriangleMesh& rough,
                                                         std::vector<InputView> views);
  ~CloseUpRenderer();

  Status Render(const camera::CameraModel& user, const geom::SE3d& T_world_user,
                const CloseUpOptions& options, CloseUpFrame* out, CloseUpStats* stats);

  // Replaces every view's mask by GrabCutMask's, seeded by the rough mesh's depth at that view
  // (computed at Create). `on_view(done, total)` reports progress.
  Status MaskWithGrabCut(int margin_px = 8, int iterations = 4,
                         const std::function<void(int, int)>& on_view = {});

  // out = alpha * frame + (1 - alpha) * background (the AR image).
  static Status Composite(const CloseUpFrame& frame, const image::Image& background,
                          image::Image* out);

  int views() const;
  int dropped_faces() const;
  // Triangles of the cameras' spherical Delaunay (0 when the directions are degenerate).
  int triangles() const;

  struct Impl;

 private:
  explicit CloseUpRenderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Omega_n as a user gets it: GrabCut (OpenCV) on the image, seeded by the rough mesh's region
// in it (where `mesh_depth` has a surface): eroded by `margin_px` probably foreground, within
// margin_px of it probably either, beyond that background.
Result<std::vector<std::uint8_t>> GrabCutMask(const image::Image& rgb, const DepthMap& mesh_depth,
                                              int margin_px = 8, int iterations = 4);

}  // namespace soi::vdgm
