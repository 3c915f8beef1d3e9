// The navigation space of spacetime tetrahedra (Chapter 4): every video frame a point
// (camera manifold coordinates, global time); its Delaunay simplices (triangles for a 1-D camera
// manifold, tetrahedra for a 2-D one) say which frames a virtual camera is made of, and with
// what barycentric weights.
//
// The camera manifold (Section 4.1) is the cylindrical mapping of the cameras' measured
// positions about the point they were aimed at: azimuth (and for a grid, elevation) seen from
// it, in units of the rig's median neighbour spacing, so that one unit is one camera step. Time
// (Eq. 4.1, the offsets from sync.hpp) is scaled so that one unit is `frames_per_unit` frame
// periods. Synchronised cameras put every frame on exact time planes; the navspace's exact
// predicates handle those (and two cameras at one position merge into one vertex, reported).
//
// Thread-safety: immutable after Build; Locate takes a locator per caller (coherent walks).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/navspace/delaunay3.hpp"
#include "soi/host/spacetime/rig.hpp"
#include "soi/host/spacetime/sync.hpp"

namespace soi::spacetime {

struct NavigationOptions {
  double frames_per_unit = 1.0;  // frame periods in one unit of the time axis
  int manifold_dimension = 0;    // 1 or 2; 0: 2 for a rig with rows > 1, else 1
};

// A frame of the capture: camera index (into Rig::cameras), frame number, global time.
struct FrameRef {
  int camera = 0;
  int index = 0;
  double time_s = 0;  // on the reference camera's clock
};

// A virtual camera: manifold coordinates (camera units) and time (seconds, reference clock).
struct NavPoint {
  double u = 0, v = 0;
  double time_s = 0;
};

class NavigationSpace {
 public:
  // `frame_counts[c]` and `fps[c]` of every rig camera; offsets from EstimateTimeOffsets.
  static Result<NavigationSpace> Build(const Rig& rig, const std::vector<int>& frame_counts,
                                       const std::vector<double>& fps, const SyncResult& sync,
                                       const NavigationOptions& options = {});

  int manifold_dimension() const { return dim_; }
  std::size_t frame_count() const { return frames_.size(); }
  const FrameRef& frame(nav::SampleId id) const { return frames_.at(id); }
  nav::SampleId id_of(int camera, int index) const;  // kNoSample when out of range
  // Manifold coordinates of camera c (camera units).
  geom::Vec2d camera_coords(int camera) const { return cams_.at(static_cast<std::size_t>(camera)); }
  double spacing_deg() const { return spacing_deg_; }
  double time_scale() const { return time_scale_; }  // units per second
  // The time span every camera filmed (the hull's safe interior in time).
  double common_begin_s() const { return common_begin_; }
  double common_end_s() const { return common_end_; }
  std::vector<nav::Edge> edges() const;
  std::vector<nav::DuplicateMerge> duplicates() const;
  std::size_t simplex_count() const;

  // The simplex holding p and its weights (clamped onto the hull and flagged when outside).
  nav::Location Locate(const NavPoint& p) const;
  // The frame nearest to p in the navigation space.
  nav::SampleId Nearest(const NavPoint& p) const;
  // The navigation point of a frame (its camera's coordinates, its time).
  NavPoint PointOf(nav::SampleId id) const;
  std::string Describe() const;

 private:
  int dim_ = 1;
  double spacing_deg_ = 0, time_scale_ = 1, common_begin_ = 0, common_end_ = 0;
  std::vector<geom::Vec2d> cams_;
  std::vector<FrameRef> frames_;
  std::vector<nav::SampleId> first_id_;  // per camera
  std::vector<int> counts_;
  std::shared_ptr<nav::Delaunay2> d2_;
  std::shared_ptr<nav::Delaunay3> d3_;
};

}  // namespace soi::spacetime
