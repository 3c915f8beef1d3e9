#include "soi/host/planning/controller.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/camera/camera_spec_yaml.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/dataset/metadata.hpp"
#include "soi/host/report/html.hpp"

namespace soi::planning {
namespace {

// Bound colour: green (0) to red (at the target); grey where the target is not met.
std::string Colour(double v, double target) {
  if (!std::isfinite(v)) return "#999999";
  const double f = std::clamp(v / target, 0.0, 1.0);
  return fmt::format("#{:02x}{:02x}40", static_cast<int>(230 * f),
                     static_cast<int>(200 * (1 - f) + 40));
}

std::string MapSvg(const scene::Scene& sc, const PlanResult& r, const PlannerOptions& o) {
  const scene::FloorPlan plan(sc);
  const Eigen::AlignedBox3d box = plan.Bounds();
  const double w = 900, m = 40;
  const double s = (w - 2 * m) / std::max(box.sizes().x(), box.sizes().y());
  const double h = box.sizes().y() * s + 2 * m + 40;
  auto X = [&](double x) { return m + (x - box.min().x()) * s; };
  auto Y = [&](double y) { return h - 40 - m - (y - box.min().y()) * s; };
  report::SvgCanvas svg(w, h);
  const double cell = o.viewpoint_spacing_m * s;
  for (const ViewpointResult& v : r.planned.viewpoints) {
    svg.Rect(X(v.position.x()) - cell / 2, Y(v.position.y()) - cell / 2, cell, cell,
             Colour(v.bound_m, o.target_bound_m),
             fmt::format("{:g} mm, {} visible", v.bound_m * 1e3, v.visible));
  }
  for (const scene::Segment& seg : plan.walls())
    svg.Line(X(seg.a.x()), Y(seg.a.y()), X(seg.b.x()), Y(seg.b.y()), "black", 2);
  for (int c : r.uniform.chosen) {
    const auto& p = r.candidates[static_cast<std::size_t>(c)].position;
    svg.Circle(X(p.x()), Y(p.y()), 6, "none", "#1f77b4");
  }
  for (int c : r.planned.chosen) {
    const auto& p = r.candidates[static_cast<std::size_t>(c)].position;
    svg.Rect(X(p.x()) - 4, Y(p.y()) - 4, 8, 8, "black");
  }
  svg.Text(m, h - 22,
           fmt::format("pose error bound per viewpoint: green 0 to red at the {:g} mm target; "
                       "grey: not met",
                       o.target_bound_m * 1e3));
  svg.Text(m, h - 6,
           fmt::format("black squares: the plan's {} fiducials; blue circles: the uniform "
                       "placement's {}",
                       r.planned.chosen.size(), r.uniform.chosen.size()));
  return svg.Finish();
}

// The scene file with its fiducials replaced by the plan's.
Status WriteScene(const std::string& path, const scene::Scene& sc,
                  const std::vector<scene::Fiducial>& fids, const PlannerOptions& o) {
  std::string yaml;
  try {
    YAML::Node root = YAML::LoadFile(sc.file);
    YAML::Node list(YAML::NodeType::Sequence);
    for (const scene::Fiducial& f : fids) {
      YAML::Node n;
      n.SetStyle(YAML::EmitterStyle::Flow);
      n["family"] = o.family;
      n["id"] = f.id;
      const auto& p = f.pose.translation();
      const auto nrm = f.normal();
      auto r3 = [](double v) { return std::round(v * 1e4) / 1e4 + 0.0; };  // + 0.0: no "-0"
      n["position"] = std::vector<double>{r3(p.x()), r3(p.y()), r3(p.z())};
      n["normal"] = std::vector<double>{r3(nrm.x()), r3(nrm.y()), r3(nrm.z())};
      n["size"] = f.size;
      if (f.mount_depth > 0) n["mount_depth"] = f.mount_depth;
      list.push_back(n);
    }
    root["fiducials"] = list;
    // An object's mesh file is named relative to its scene: keep it found from the new place.
    if (root["objects"] && root["objects"].IsSequence()) {
      const std::filesystem::path from = std::filesystem::path(sc.file).parent_path();
      const std::filesystem::path to = std::filesystem::absolute(path).parent_path();
      for (YAML::Node obj : root["objects"]) {
        if (!obj.IsMap() || !obj["file"]) continue;
        const std::filesystem::path file = obj["file"].as<std::string>();
        if (file.is_absolute()) continue;
        obj["file"] = std::filesystem::absolute(from / file)
                          .lexically_normal()
                          .lexically_relative(to.lexically_normal())
                          .string();
      }
    }
    YAML::Emitter e;
    e.SetDoublePrecision(6);
    e << root;
    yaml = e.c_str();
  } catch (const YAML::Exception& e) {
    return ParseError(sc.file + ": " + e.what());
  }
  return report::WriteTextFile(
      path, fmt::format("# {} with fiducials placed by soi plan-fiducials (target bound {:g} m, "
                        "at least {} visible)\n{}\n",
                        sc.name, o.target_bound_m, o.min_visible, yaml));
}

nlohmann::json CheckJson(const FiducialCheck& c, const PlannerOptions& o,
                         const camera::CameraSpec& camera) {
  return {{"format", "soi-fiducial-check"},
          {"version", 1},
          {"camera", {{"model", camera.model}, {"width", camera.width}, {"height", camera.height}}},
          {"min_footprint_px", o.min_footprint_px},
          {"target_bound_m", o.target_bound_m},
          {"viewpoint_spacing_m", o.viewpoint_spacing_m},
          {"viewpoints", c.viewpoints},
          {"no_tag", c.none},
          {"one_tag", c.one},
          {"two_or_more", c.two_or_more},
          {"within_target", c.within_target},
          {"median_bound_m", c.placement.median_bound_m},
          {"enough", c.Enough()}};
}

nlohmann::json PlanJson(const PlanningRunSummary& s, const PlannerOptions& o) {
  const PlanResult& r = s.plan;
  return {{"format", "soi-fiducial-plan"},
          {"scene", s.scene_name},
          {"target_bound_m", o.target_bound_m},
          {"min_visible", o.min_visible},
          {"candidates", r.candidates.size()},
          {"viewpoints", r.planned.viewpoints.size()},
          {"viewpoints_unachievable", r.planned.unachievable},
          {"planned",
           {{"fiducials", r.planned.chosen.size()},
            {"meets", r.planned.meets},
            {"worst_bound_m", r.planned.worst_bound_m},
            {"median_bound_m", r.planned.median_bound_m}}},
          {"uniform",
           {{"every_kth_candidate", r.uniform_step},
            {"fiducials", r.uniform.chosen.size()},
            {"worst_bound_m", r.uniform.worst_bound_m},
            {"median_bound_m", r.uniform.median_bound_m}}},
          {"uniform_over_planned", s.uniform_over_planned},
          {"seconds", r.seconds}};
}

nlohmann::json VerifyJson(const VerifyResult& v, double spacing_m) {
  nlohmann::json views = nlohmann::json::array();
  for (const VerifiedViewpoint& p : v.viewpoints) {
    nlohmann::json e = {{"position", {p.position.x(), p.position.y()}},
                        {"heading_rad", p.heading},
                        {"detected", p.detected},
                        {"estimated", p.estimated},
                        {"meets", p.meets},
                        {"within", p.within}};
    if (std::isfinite(p.bound_m)) e["bound_m"] = p.bound_m;
    if (std::isfinite(p.true_error_m)) e["true_error_m"] = p.true_error_m;
    views.push_back(e);
  }
  return {{"viewpoint_spacing_m", spacing_m},
          {"viewpoints", v.viewpoints.size()},
          {"estimated", v.estimated},
          {"bounded", v.bounded},
          {"fraction_meets_target", v.fraction_meets},
          {"fraction_true_error_within_bound", v.fraction_within},
          {"bound_over_true_error_median", v.bound_over_true_error_median},
          {"seconds", v.seconds},
          {"per_viewpoint", views}};
}

std::vector<double> BoundsMm(const Placement& pl) {
  std::vector<double> v;
  for (const ViewpointResult& vp : pl.viewpoints)
    if (std::isfinite(vp.bound_m)) v.push_back(vp.bound_m * 1e3);
  return v;
}

// The report: the figures, the bound map, each placement's bound per viewpoint and the check.
std::string ReportBody(const PlanningRunSummary& s, const PlanningRunOptions& o,
                       const std::string& map_svg) {
  const PlanResult& r = s.plan;
  const auto mm = [](double m) { return std::to_string(m * 1e3); };
  std::string body =
      report::HtmlTable({"placement", "fiducials", "worst bound mm", "median bound mm"},
                        {{"planned", std::to_string(r.planned.chosen.size()),
                          mm(r.planned.worst_bound_m), mm(r.planned.median_bound_m)},
                         {"uniform (every " + std::to_string(r.uniform_step) + "-th candidate)",
                          std::to_string(r.uniform.chosen.size()), mm(r.uniform.worst_bound_m),
                          mm(r.uniform.median_bound_m)}});
  body += "<p>" +
          report::HtmlEscape(std::to_string(r.candidates.size()) + " candidates, " +
                             std::to_string(r.planned.viewpoints.size()) + " viewpoints (" +
                             std::to_string(r.planned.unachievable) + " unachievable), target " +
                             mm(o.planner.target_bound_m) + " mm; uniform / planned " +
                             std::to_string(s.uniform_over_planned) + "; " +
                             std::to_string(r.seconds) + " s.") +
          "</p>\n";
  body += "<h2>Bound over the floor</h2>\n" + map_svg;
  body +=
      report::HistogramSvg(BoundsMm(r.planned), "planned: bound per viewpoint", "mm", "viewpoints");
  body +=
      report::HistogramSvg(BoundsMm(r.uniform), "uniform: bound per viewpoint", "mm", "viewpoints");
  if (s.verified) {
    const VerifyResult& v = *s.verified;
    std::vector<double> true_mm, bound_mm;
    for (const VerifiedViewpoint& p : v.viewpoints) {
      if (std::isfinite(p.true_error_m)) true_mm.push_back(p.true_error_m * 1e3);
      if (std::isfinite(p.bound_m)) bound_mm.push_back(p.bound_m * 1e3);
    }
    body += fmt::format(
        "<h2>Verified by a rendered capture</h2>\n<p>{} viewpoints every {:.2f} m over the "
        "walkable floor, ray-traced in the planned scene, fiducials detected on the whole frame: "
        "{} posed, {} bounded; the bound meets the {:.0f} mm target at {:.1f} % of the "
        "viewpoints; the true error is within the bound at {:.1f} % of the bounded; median bound "
        "/ true error {:.2f}.</p>\n",
        v.viewpoints.size(), o.verify_spacing_m, v.estimated, v.bounded,
        o.planner.target_bound_m * 1e3, 100 * v.fraction_meets, 100 * v.fraction_within,
        v.bound_over_true_error_median);
    body +=
        report::HistogramSvg(bound_mm, "rendered capture: bound per viewpoint", "mm", "viewpoints");
    body += report::HistogramSvg(true_mm, "rendered capture: true error per viewpoint", "mm",
                                 "viewpoints");
  }
  return body;
}

}  // namespace

Status VerifyOptions::Validate() const {
  if (!(viewpoint_spacing_m > 0.01 && viewpoint_spacing_m < 100))
    return InvalidArgument("verify.viewpoint_spacing_m: expected 0.01..100 m");
  if (!(camera_height_m > 0 && camera_height_m < 10))
    return InvalidArgument("verify.camera_height_m: expected 0..10 m");
  if (!(target_bound_m > 0)) return InvalidArgument("verify.target_bound_m: expected > 0");
  if (!(pixel_bound_px > 0 && pixel_bound_px < 100))
    return InvalidArgument("verify.pixel_bound_px: expected 0..100");
  if (!(fiducial_bound_m >= 0 && fiducial_bound_m < 10))
    return InvalidArgument("verify.fiducial_bound_m: expected 0..10 m");
  if (samples_per_pixel < 1 || samples_per_pixel > 64)
    return InvalidArgument("verify.samples_per_pixel: expected 1..64");
  if (!(decimation >= 1 && decimation <= 8))
    return InvalidArgument("verify.decimation: expected 1..8");
  if (threads < 1) return InvalidArgument("verify.threads: expected at least 1");
  return Status::Ok();
}

Status PlanningRunOptions::Validate() const {
  if (scene.empty()) return InvalidArgument("scene: expected a scene file");
  if (out.empty()) return InvalidArgument("out: expected an output directory");
  SOI_RETURN_IF_ERROR(planner.Validate());
  if (!(verify_spacing_m >= 0.05 && verify_spacing_m <= 100)) {
    return InvalidArgument(
        fmt::format("verify_spacing_m: {} is not in [0.05, 100] m", verify_spacing_m));
  }
  if (verify_samples < 1 || verify_samples > 64)
    return InvalidArgument(fmt::format("verify_samples: {} is not in [1, 64]", verify_samples));
  if (verify && !verifier)
    return InvalidArgument("verifier: verify needs the check of a rendered capture");
  return Status::Ok();
}

Result<PlanningRunSummary> RunPlanning(const PlanningRunOptions& o) {
  SOI_RETURN_IF_ERROR(o.Validate());
  SOI_ASSIGN_OR_RETURN(const scene::Scene sc, scene::LoadScene(o.scene));
  camera::CameraSpec spec{
      "paraboloid", 1, 1024, 1024, {{"focal_radius", 512}, {"cx", 511.5}, {"cy", 511.5}}};
  if (!o.camera.empty() && std::filesystem::is_directory(o.camera)) {
    // A capture run: the camera its cart tracked with (metadata.json's camera_intrinsics).
    SOI_ASSIGN_OR_RETURN(const dataset::Metadata md, dataset::ReadMetadata(o.camera));
    SOI_ASSIGN_OR_RETURN(spec, camera::CameraSpecFromJson(
                                   md.camera_intrinsics,
                                   (std::filesystem::path(o.camera) / "metadata.json").string() +
                                       ": camera_intrinsics"));
  } else if (!o.camera.empty()) {
    SOI_ASSIGN_OR_RETURN(spec, camera::LoadCameraSpec(o.camera));
  }
  auto cam = camera::CreateCameraModel(spec);
  if (!cam.ok()) return Status(cam.status().code(), "camera: " + cam.status().message());
  PlanningRunSummary s;
  s.scene_name = sc.name;
  if (!sc.fiducials.empty()) {
    SOI_ASSIGN_OR_RETURN(s.check, CheckSceneFiducials(sc, **cam, o.planner));
  }
  if (o.check_only) {
    if (!s.check) return FailedPrecondition(o.scene + ": the scene has no fiducials to check");
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) return IoError("cannot create " + o.out + ": " + ec.message());
    s.json_path = o.out + "/check.json";
    SOI_RETURN_IF_ERROR(
        report::WriteTextFile(s.json_path, CheckJson(*s.check, o.planner, spec).dump(2) + "\n"));
    return s;
  }
  {
    // One progress line per stage of the planner.
    std::unique_ptr<ProgressReporter> progress;
    std::string stage;
    auto r = PlanFiducials(
        sc, **cam, o.planner, [&](const std::string& st, std::size_t done, std::size_t total) {
          if (st != stage) {
            if (progress) progress->Finish();
            stage = st;
            progress =
                std::make_unique<ProgressReporter>("plan: " + st, static_cast<std::int64_t>(total));
          }
          progress->Set(static_cast<std::int64_t>(done));
        });
    if (progress) progress->Finish();
    if (!r.ok()) return r.status();
    s.plan = std::move(*r);
  }
  const PlanResult& r = s.plan;
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (ec) return IoError("cannot create " + o.out + ": " + ec.message());
  const std::string stem = std::filesystem::path(o.scene).stem().string();
  s.scene_path = o.out + "/" + stem + "-planned.yaml";
  s.json_path = o.out + "/plan.json";
  s.svg_path = o.out + "/plan.svg";
  s.html_path = o.out + "/plan.html";
  SOI_RETURN_IF_ERROR(WriteScene(
      s.scene_path, sc, ToFiducials(r.candidates, r.planned.chosen, o.planner), o.planner));
  const std::string map_svg = MapSvg(sc, r, o.planner);
  SOI_RETURN_IF_ERROR(report::WriteTextFile(s.svg_path, map_svg));
  s.uniform_over_planned = r.planned.chosen.empty()
                               ? 0
                               : static_cast<double>(r.uniform.chosen.size()) /
                                     static_cast<double>(r.planned.chosen.size());
  nlohmann::json j = PlanJson(s, o.planner);
  if (s.check) j["scene_fiducials"] = CheckJson(*s.check, o.planner, spec);
  if (o.verify) {
    // The scene as written: what the simulator and the cart would read.
    auto planned = scene::LoadScene(s.scene_path);
    if (!planned.ok()) return planned.status();
    VerifyOptions vo;
    vo.viewpoint_spacing_m = o.verify_spacing_m;
    vo.camera_height_m = o.planner.camera_height_m;
    vo.target_bound_m = o.planner.target_bound_m;
    vo.pixel_bound_px = o.planner.pixel_bound_px;
    vo.samples_per_pixel = o.verify_samples;
    vo.threads = o.planner.threads;
    SOI_RETURN_IF_ERROR(vo.Validate());
    PlannerOptions grid;
    grid.viewpoint_spacing_m = o.verify_spacing_m;
    ProgressReporter vp("verify: rendered capture",
                        static_cast<std::int64_t>(ViewpointGrid(*planned, grid).size()));
    auto v = o.verifier(*planned, **cam, vo,
                        [&](std::size_t d, std::size_t) { vp.Set(static_cast<std::int64_t>(d)); });
    vp.Finish();
    if (!v.ok()) return v.status().WithContext(s.scene_path + ": verify");
    j["verify"] = VerifyJson(*v, o.verify_spacing_m);
    s.verified = std::move(*v);
  }
  SOI_RETURN_IF_ERROR(report::WriteTextFile(s.json_path, j.dump(2) + "\n"));
  SOI_RETURN_IF_ERROR(report::WriteTextFile(
      s.html_path, report::HtmlPage("Fiducial plan: " + sc.name, ReportBody(s, o, map_svg))));
  return s;
}

}  // namespace soi::planning
