#include "soi/host/eval/plan_verify.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/fiducial/pose_from_bearings.hpp"
#include "soi/host/errormodel/error_model.hpp"
#include "soi/host/planning/planner.hpp"
#include "soi/hw_sim/truth/truth_renderer.hpp"

namespace soi::planning {

Result<VerifyResult> VerifyPlan(const scene::Scene& planned, const camera::CameraModel& camera,
                                const VerifyOptions& o, const VerifyProgressFn& progress) {
  SOI_RETURN_IF_ERROR(o.Validate());
  const auto t0 = std::chrono::steady_clock::now();
  SOI_ASSIGN_OR_RETURN(auto map, fiducial::FiducialMap::FromScene(planned));
  SOI_ASSIGN_OR_RETURN(auto renderer, sim::TruthRenderer::Create(planned));
  fiducial::TrackerOptions to;
  to.min_decision_margin = o.min_decision_margin;
  to.detector_threads = o.threads;
  SOI_ASSIGN_OR_RETURN(auto tracker, fiducial::FiducialTracker::Create(map, {}, camera, to));
  const geom::SE3d mount = geom::SE3d::Translation({0, 0, o.camera_height_m});
  fiducial::PoseFromBearings solver(map, mount);

  PlannerOptions grid;
  grid.viewpoint_spacing_m = o.viewpoint_spacing_m;
  const std::vector<Vec2d> points = ViewpointGrid(planned, grid);
  if (points.empty()) return FailedPrecondition("verify: no walkable viewpoint");

  // Headings drawn at random: a plan must hold whichever way the cart faces.
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> heading(-M_PI, M_PI);
  errormodel::ErrorModelOptions eo;
  eo.fiducial_bound_m = o.fiducial_bound_m;
  sim::TruthSettings ro;
  ro.samples_per_pixel = o.samples_per_pixel;
  ro.threads = o.threads;
  ro.seed = o.seed;

  VerifyResult r;
  std::vector<double> ratios;
  int meets = 0, within = 0;
  for (std::size_t k = 0; k < points.size(); ++k) {
    VerifiedViewpoint v;
    v.position = points[k];
    v.heading = heading(rng);
    const geom::SE3d T_true =
        geom::LiftToSE3(geom::SE2d{v.position.x(), v.position.y(), v.heading}, 0.0) * mount;
    sim::TruthImage frame;
    SOI_RETURN_IF_ERROR(renderer->Render(camera, T_true, ro, &frame));
    fiducial::TrackResult det;
    SOI_RETURN_IF_ERROR(tracker->DetectFullFrame(frame.rgb, o.decimation, &det));
    v.detected = static_cast<int>(det.bearings.size());
    auto est = solver.Estimate(det.bearings);
    if (est.ok()) {
      v.estimated = true;
      ++r.estimated;
      const geom::SE3d T_est = geom::LiftToSE3(est->pose, 0.0) * mount;
      std::vector<errormodel::BearingObs> obs;
      for (std::size_t i = 0; i < det.bearings.size(); ++i) {
        const fiducial::Bearing& b = det.bearings[i];
        const auto& d = det.detections[i];
        obs.push_back(
            {map[static_cast<std::size_t>(b.map_index)].centre(), T_est.rotation() * b.direction,
             errormodel::AngularBound(camera, {d.centre[0], d.centre[1]}, o.pixel_bound_px)});
      }
      const errormodel::RegionBound rb =
          errormodel::BoundRegion(T_est.translation().head<2>(), T_est.translation().z(), obs, eo);
      v.true_error_m = (T_est.translation() - T_true.translation()).head<2>().norm();
      if (rb.bounded) {
        ++r.bounded;
        v.bound_m = rb.bound_m;
        v.meets = rb.bound_m <= o.target_bound_m;
        v.within = v.true_error_m <= rb.bound_m;
        meets += v.meets;
        within += v.within;
        ratios.push_back(rb.bound_m / std::max(v.true_error_m, 1e-6));
      }
    }
    r.viewpoints.push_back(v);
    if (progress) progress(k + 1, points.size());
  }
  r.fraction_meets = static_cast<double>(meets) / static_cast<double>(points.size());
  r.fraction_within = r.bounded > 0 ? static_cast<double>(within) / r.bounded : 0.0;
  if (!ratios.empty()) {
    std::nth_element(ratios.begin(),
                     ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2), ratios.end());
    r.bound_over_true_error_median = ratios[ratios.size() / 2];
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace soi::planning
