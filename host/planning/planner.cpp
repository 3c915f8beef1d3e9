#include "soi/host/planning/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "soi/common/core/parallel.hpp"
#include "soi/common/fiducial/visibility.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/errormodel/error_model.hpp"

namespace soi::planning {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Candidates keep this far from a wall's end: an inner corner's other wall would hide them from
// half the room, an outer corner's edge would cut the tag.
constexpr double kCornerClearance = 0.1;

scene::TagFamily FamilyOf(const std::string& name) {
  return name == "tagStandard41h12" ? scene::TagFamily::kTagStandard41h12
                                    : scene::TagFamily::kTag36h11;
}

// One viewpoint's view of the candidates: what it sees and each sighting's error-model input.
struct Sighting {
  int candidate;
  errormodel::BearingObs obs;
};
using View = std::vector<Sighting>;

// Runs fn(i) for i in [0, n) on `threads` threads until fn returns false; true when none did.
bool AllOf(std::size_t n, int threads, const std::function<bool(std::size_t)>& fn) {
  return ParallelFor(n, threads,
                     [&](int, std::size_t i) {
                       return fn(i) ? Status::Ok() : FailedPrecondition("stopped");
                     })
      .ok();
}

class Planner {
 public:
  Planner(const scene::Scene& scene, const camera::CameraModel& camera,
          std::vector<Candidate> candidates, std::vector<Vec2d> viewpoints, const PlannerOptions& o)
      : candidates_(std::move(candidates)), viewpoints_(std::move(viewpoints)), o_(o) {
    std::vector<scene::Fiducial> fids = ToFiducials(candidates_, All(), o_);
    auto map = fiducial::FiducialMap::FromFiducials(fids);
    fiducial::VisibilityOptions vo;
    vo.min_footprint_px = o_.min_footprint_px;
    const scene::FloorPlan plan(scene);
    if (map.ok()) {
      map_ = std::move(*map);
      const fiducial::VisibilityPredictor predictor(map_, plan.walls(), camera, vo,
                                                    plan.occluders());
      views_.resize(viewpoints_.size());
      seen_by_.resize(candidates_.size());
      AllOf(viewpoints_.size(), o_.threads, [&](std::size_t v) {
        std::vector<fiducial::PredictedTag> tags;
        const geom::SE3d T(Eigen::Quaterniond::Identity(),
                           Vec3d(viewpoints_[v].x(), viewpoints_[v].y(), o_.camera_height_m));
        predictor.Predict(T, &tags);
        for (const fiducial::PredictedTag& t : tags) {
          const double eps = errormodel::AngularBound(camera, t.centre_px, o_.pixel_bound_px);
          if (!std::isfinite(eps)) continue;
          views_[v].push_back(
              {t.map_index,
               {candidates_[static_cast<std::size_t>(t.map_index)].position, t.direction, eps}});
        }
        return true;
      });
      for (std::size_t v = 0; v < views_.size(); ++v) {
        for (const Sighting& s : views_[v])
          seen_by_[static_cast<std::size_t>(s.candidate)].push_back(v);
      }
    }
  }

  std::vector<int> All() const {
    std::vector<int> all(candidates_.size());
    std::iota(all.begin(), all.end(), 0);
    return all;
  }
  const std::vector<Candidate>& candidates() const { return candidates_; }
  const std::vector<Vec2d>& viewpoints() const { return viewpoints_; }
  const std::vector<std::size_t>& seen_by(int c) const {
    return seen_by_[static_cast<std::size_t>(c)];
  }

  // The viewpoint's result with the candidates in `mask`; with `quick`, the bound stops as soon
  // as it is known to miss the target.
  ViewpointResult At(std::size_t v, const std::vector<bool>& mask, bool quick) const {
    ViewpointResult r;
    r.position = viewpoints_[v];
    std::vector<errormodel::BearingObs> obs;
    for (const Sighting& s : views_[v])
      if (mask[static_cast<std::size_t>(s.candidate)]) obs.push_back(s.obs);
    r.visible = static_cast<int>(obs.size());
    r.bound_m = kInf;
    if (r.visible < std::max(2, o_.min_visible)) return r;
    errormodel::ErrorModelOptions eo;
    eo.fiducial_bound_m = o_.fiducial_bound_m;
    if (quick) eo.give_up_beyond_m = o_.target_bound_m;
    const errormodel::RegionBound b =
        errormodel::BoundRegion(r.position, o_.camera_height_m, obs, eo);
    if (b.bounded) r.bound_m = b.bound_m;
    r.ok = b.bounded && b.bound_m <= o_.target_bound_m;
    return r;
  }

  // With `quick`, a viewpoint's bound stops at the target (enough to say whether it meets it).
  Placement Evaluate(const std::vector<int>& chosen, const std::vector<bool>& left_out,
                     bool quick = false) const {
    std::vector<bool> mask(candidates_.size(), false);
    for (int c : chosen) mask[static_cast<std::size_t>(c)] = true;
    Placement p;
    p.chosen = chosen;
    p.viewpoints.resize(viewpoints_.size());
    AllOf(viewpoints_.size(), o_.threads, [&](std::size_t v) {
      p.viewpoints[v] = At(v, mask, quick);
      return true;
    });
    std::vector<double> bounds;
    p.meets = true;
    for (std::size_t v = 0; v < viewpoints_.size(); ++v) {
      if (!left_out.empty() && left_out[v]) {
        ++p.unachievable;
        continue;
      }
      p.meets = p.meets && p.viewpoints[v].ok;
      bounds.push_back(p.viewpoints[v].bound_m);
    }
    if (!bounds.empty()) {
      std::sort(bounds.begin(), bounds.end());
      p.worst_bound_m = bounds.back();
      p.median_bound_m = bounds[bounds.size() / 2];
    }
    return p;
  }

 private:
  std::vector<Candidate> candidates_;
  std::vector<Vec2d> viewpoints_;
  PlannerOptions o_;
  fiducial::FiducialMap map_;
  std::vector<View> views_;
  std::vector<std::vector<std::size_t>> seen_by_;
};

}  // namespace

Status PlannerOptions::Validate() const {
  auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  if (!positive(target_bound_m)) return InvalidArgument("plan.target_bound_m: expected > 0");
  if (min_visible < 2 || min_visible > 64)
    return InvalidArgument("plan.min_visible " + std::to_string(min_visible) + ": expected 2..64");
  if (!positive(pixel_bound_px)) return InvalidArgument("plan.pixel_bound_px: expected > 0");
  if (!(fiducial_bound_m >= 0) || !std::isfinite(fiducial_bound_m))
    return InvalidArgument("plan.fiducial_bound_m: expected >= 0");
  if (!(candidate_spacing_m >= 0.05) || !std::isfinite(candidate_spacing_m))
    return InvalidArgument("plan.candidate_spacing_m: expected >= 0.05");
  if (mount_heights_m.empty()) return InvalidArgument("plan.mount_heights_m: expected a height");
  for (double h : mount_heights_m)
    if (!positive(h)) return InvalidArgument("plan.mount_heights_m: expected heights > 0");
  if (!positive(tag_size_m)) return InvalidArgument("plan.tag_size_m: expected > 0");
  if (!(mount_depth_m >= 0 && mount_depth_m <= 0.2))
    return InvalidArgument("plan.mount_depth_m: expected 0..0.2 m");
  if (family != "tag36h11" && family != "tagStandard41h12")
    return InvalidArgument("plan.family '" + family + "': expected tag36h11 or tagStandard41h12");
  if (!(viewpoint_spacing_m >= 0.02) || !std::isfinite(viewpoint_spacing_m))
    return InvalidArgument("plan.viewpoint_spacing_m: expected >= 0.02");
  if (!positive(camera_height_m)) return InvalidArgument("plan.camera_height_m: expected > 0");
  if (!positive(min_footprint_px)) return InvalidArgument("plan.min_footprint_px: expected > 0");
  if (threads < 1 || threads > 256) return InvalidArgument("plan.threads: expected 1..256");
  return Status::Ok();
}

std::vector<Candidate> CandidatesAlongWalls(const scene::Scene& scene, const PlannerOptions& o) {
  const scene::FloorPlan plan(scene);
  std::vector<Candidate> out;
  // Whether an obstacle stands in front of the tag's face higher than its lower edge (a cabinet
  // against the wall): such a place is no place for a tag.
  const auto covered = [&](const Vec2d& front, double bottom_z) {
    for (const scene::Occluder& occ : plan.occluders())
      if (occ.top_z > bottom_z && scene::Locate(occ.footprint, front) != scene::Where::kOutside)
        return true;
    return false;
  };
  // A wall between two rooms is an edge of both: its candidates once.
  const auto known = [&](const Vec3d& p, const Vec3d& n) {
    for (const Candidate& c : out)
      if ((c.position - p).norm() < 1e-6 && c.normal.dot(n) > 0.999) return true;
    return false;
  };
  const std::vector<scene::Segment>& walls = plan.walls();
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const Vec2d a = walls[w].a, b = walls[w].b;
    const double len = (b - a).norm();
    if (len < 1e-6) continue;
    const Vec2d dir = (b - a) / len;
    // Face whichever side is inside a room (a wall between rooms gets both sides).
    for (const Vec2d& n : {Vec2d(-dir.y(), dir.x()), Vec2d(dir.y(), -dir.x())}) {
      const int steps = static_cast<int>(std::floor(len / o.candidate_spacing_m));
      const double start = 0.5 * (len - steps * o.candidate_spacing_m);
      for (int k = 0; k <= steps; ++k) {
        const double s = start + k * o.candidate_spacing_m;
        if (s < kCornerClearance || s > len - kCornerClearance) continue;
        // On the wall plane, the face out by the mounting depth (scene::Fiducial::mount_depth).
        const Vec2d p = a + s * dir + o.mount_depth_m * n;
        if (plan.RoomAt(p + 0.05 * n) < 0) continue;
        for (double h : o.mount_heights_m) {
          const Vec3d pos(p.x(), p.y(), h), nrm(n.x(), n.y(), 0);
          if (covered(p + 0.05 * n, h - 0.5 * o.tag_size_m) || known(pos, nrm)) continue;
          out.push_back({pos, nrm, static_cast<int>(w), s});
        }
      }
    }
  }
  return out;
}

std::vector<Vec2d> ViewpointGrid(const scene::Scene& scene, const PlannerOptions& o) {
  const scene::FloorPlan plan(scene);
  const Eigen::AlignedBox3d box = plan.Bounds();
  std::vector<Vec2d> out;
  if (box.isEmpty()) return out;
  const double s = o.viewpoint_spacing_m;
  for (double y = box.min().y() + 0.5 * s; y < box.max().y(); y += s) {
    for (double x = box.min().x() + 0.5 * s; x < box.max().x(); x += s)
      if (plan.IsWalkable({x, y})) out.emplace_back(x, y);
  }
  return out;
}

std::vector<scene::Fiducial> ToFiducials(const std::vector<Candidate>& candidates,
                                         const std::vector<int>& chosen, const PlannerOptions& o) {
  std::vector<scene::Fiducial> out;
  int id = 0;
  for (int c : chosen) {
    const Candidate& k = candidates[static_cast<std::size_t>(c)];
    scene::Fiducial f;
    f.family = FamilyOf(o.family);
    f.id = id++;
    f.pose = calib::TagPoseFromNormal(k.position, k.normal);
    f.size = o.tag_size_m;
    f.mount_depth = o.mount_depth_m;
    out.push_back(f);
  }
  return out;
}

Placement Evaluate(const scene::Scene& scene, const camera::CameraModel& camera,
                   const std::vector<Candidate>& candidates, const std::vector<int>& chosen,
                   const std::vector<Vec2d>& viewpoints, const PlannerOptions& o,
                   const std::vector<bool>& left_out) {
  const Planner p(scene, camera, candidates, viewpoints, o);
  return p.Evaluate(chosen, left_out);
}

Result<FiducialCheck> CheckSceneFiducials(const scene::Scene& scene,
                                          const camera::CameraModel& camera,
                                          const PlannerOptions& o) {
  SOI_RETURN_IF_ERROR(o.Validate());
  if (scene.fiducials.empty())
    return FailedPrecondition("fiducial check: scene '" + scene.name + "' has no fiducials");
  std::vector<Candidate> candidates;
  std::vector<int> chosen;
  for (const scene::Fiducial& f : scene.fiducials) {
    chosen.push_back(static_cast<int>(candidates.size()));
    candidates.push_back({f.pose.translation(), f.normal(), -1, 0});
  }
  const std::vector<Vec2d> viewpoints = ViewpointGrid(scene, o);
  if (viewpoints.empty()) return FailedPrecondition("fiducial check: no walkable viewpoint");
  // The scene's own tags keep their sizes: the planner's model takes one size for all, so the
  // check runs with the smallest (the conservative choice).
  PlannerOptions po = o;
  po.tag_size_m = scene.fiducials.front().size;
  for (const scene::Fiducial& f : scene.fiducials) po.tag_size_m = std::min(po.tag_size_m, f.size);
  FiducialCheck c;
  c.placement = Evaluate(scene, camera, candidates, chosen, viewpoints, po);
  for (const ViewpointResult& v : c.placement.viewpoints) {
    ++c.viewpoints;
    if (v.visible == 0) ++c.none;
    if (v.visible == 1) ++c.one;
    if (v.visible >= 2) ++c.two_or_more;
    if (v.ok) ++c.within_target;
  }
  return c;
}

Result<PlanResult> PlanFiducials(const scene::Scene& scene, const camera::CameraModel& camera,
                                 const PlannerOptions& o, const ProgressFn& progress) {
  SOI_RETURN_IF_ERROR(o.Validate());
  const auto t0 = std::chrono::steady_clock::now();
  PlanResult res;
  res.candidates = CandidatesAlongWalls(scene, o);
  if (res.candidates.empty()) return FailedPrecondition("plan: the scene has no wall to mount on");
  if (res.candidates.size() > 587) {
    return InvalidArgument("plan: " + std::to_string(res.candidates.size()) +
                           " candidates, more ids than tag36h11 has (587): raise "
                           "candidate_spacing_m or use fewer mount heights");
  }
  std::vector<Vec2d> viewpoints = ViewpointGrid(scene, o);
  if (viewpoints.empty()) return FailedPrecondition("plan: no walkable viewpoint");
  if (progress) progress("visibility", 0, viewpoints.size());
  const Planner planner(scene, camera, res.candidates, viewpoints, o);

  // Every candidate: which viewpoints can meet the constraints at all.
  const std::vector<int> all = planner.All();
  const Placement full = planner.Evaluate(all, {}, true);
  std::vector<bool> left_out(viewpoints.size(), false);
  for (std::size_t v = 0; v < viewpoints.size(); ++v) left_out[v] = !full.viewpoints[v].ok;

  // Removal in priority order: the most widely seen first.
  std::vector<int> order = all;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return planner.seen_by(a).size() > planner.seen_by(b).size();
  });
  std::vector<bool> mask(res.candidates.size(), true);
  for (int pass = 0; pass < 3; ++pass) {
    bool changed = false;
    std::size_t tried = 0;
    for (int c : order) {
      if (progress) progress("removal pass " + std::to_string(pass + 1), ++tried, order.size());
      if (!mask[static_cast<std::size_t>(c)]) continue;
      mask[static_cast<std::size_t>(c)] = false;
      const std::vector<std::size_t>& affected = planner.seen_by(c);
      const bool still = AllOf(affected.size(), o.threads, [&](std::size_t i) {
        const std::size_t v = affected[i];
        return left_out[v] || planner.At(v, mask, true).ok;
      });
      if (still) {
        changed = true;
      } else {
        mask[static_cast<std::size_t>(c)] = true;
      }
    }
    if (!changed) break;
  }
  std::vector<int> chosen;
  for (int c : all)
    if (mask[static_cast<std::size_t>(c)]) chosen.push_back(c);
  res.planned = planner.Evaluate(chosen, left_out);

  // Uniform: every k-th candidate along each wall side (and every height), the largest k that
  // meets the constraints.
  for (int k = 1; k <= 64; ++k) {
    std::vector<int> uni;
    for (int c : all) {
      const Candidate& cd = res.candidates[static_cast<std::size_t>(c)];
      const int slot = static_cast<int>(std::lround(cd.along / o.candidate_spacing_m));
      if (slot % k == 0) uni.push_back(c);
    }
    if (progress) progress("uniform", static_cast<std::size_t>(k), 64);
    if (!planner.Evaluate(uni, left_out, true).meets) break;
    res.uniform.chosen = uni;
    res.uniform_step = k;
  }
  if (res.uniform_step > 0) res.uniform = planner.Evaluate(res.uniform.chosen, left_out);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace soi::planning
