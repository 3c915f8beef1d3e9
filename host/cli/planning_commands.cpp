// `soi plan-fiducials SCENE --out DIR [options]`: where to mount fiducials so every walkable
// viewpoint meets a pose error bound (host/planning, docs/fiducial-planning.md). Writes
// DIR/<scene>-planned.yaml (the scene with its fiducials replaced by the plan: what soi-sim and
// soi-cartd read), DIR/plan.json (the figures, the planned and the uniform placement) and
// DIR/plan.svg (the bound over the floor, walls and fiducials). With --verify, the plan is checked
// by a simulated capture of the planned scene (host/eval/plan_verify.hpp): frames ray-traced at
// viewpoints every --verify-spacing metres, fiducials detected, poses estimated and each bound
// compared with the true error; the figures go into plan.json and plan.html.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "soi/common/camera/camera_spec_yaml.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/calibration/report.hpp"
#include "soi/host/eval/plan_verify.hpp"
#include "soi/host/planning/planner.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "plan-fiducials";  // Fail's prefix: "soi plan-fiducials: ..."

struct Args {
  std::string scene, out, camera;
  std::string heights = "0.9,1.3";
  planning::PlannerOptions o;
  bool verify = false;
  double verify_spacing = 1.0;
  int verify_spp = 4;
};

std::string Colour(double v, double target) {
  if (!std::isfinite(v)) return "#999999";
  const double f = std::clamp(v / target, 0.0, 1.0);
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x40", static_cast<int>(230 * f),
                static_cast<int>(200 * (1 - f) + 40));
  return buf;
}

void WriteSvg(const std::string& path, const scene::Scene& sc, const planning::PlanResult& r,
              const planning::PlannerOptions& o) {
  const scene::FloorPlan plan(sc);
  const Eigen::AlignedBox3d box = plan.Bounds();
  const double w = 900, m = 40;
  const double s = (w - 2 * m) / std::max(box.sizes().x(), box.sizes().y());
  const double h = box.sizes().y() * s + 2 * m + 40;
  auto X = [&](double x) { return m + (x - box.min().x()) * s; };
  auto Y = [&](double y) { return h - 40 - m - (y - box.min().y()) * s; };
  std::ofstream f(path);
  if (!f) Fail(kCommand, kExitOutputError, "cannot write " + path);
  f << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << h
    << "' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' "
       "fill='white'/>\n";
  const double cell = o.viewpoint_spacing_m * s;
  for (const planning::ViewpointResult& v : r.planned.viewpoints)
    f << "<rect x='" << X(v.position.x()) - cell / 2 << "' y='" << Y(v.position.y()) - cell / 2
      << "' width='" << cell << "' height='" << cell << "' fill='"
      << Colour(v.bound_m, o.target_bound_m) << "'><title>" << v.bound_m * 1e3 << " mm, "
      << v.visible << " visible</title></rect>\n";
  for (const scene::Segment& seg : plan.walls())
    f << "<line x1='" << X(seg.a.x()) << "' y1='" << Y(seg.a.y()) << "' x2='" << X(seg.b.x())
      << "' y2='" << Y(seg.b.y()) << "' stroke='black' stroke-width='2'/>\n";
  for (int c : r.uniform.chosen) {
    const auto& p = r.candidates[static_cast<std::size_t>(c)].position;
    f << "<circle cx='" << X(p.x()) << "' cy='" << Y(p.y()) << "' r='6' fill='none' "
      << "stroke='#1f77b4'/>\n";
  }
  for (int c : r.planned.chosen) {
    const auto& p = r.candidates[static_cast<std::size_t>(c)].position;
    f << "<rect x='" << X(p.x()) - 4 << "' y='" << Y(p.y()) - 4
      << "' width='8' height='8' fill='black'/>\n";
  }
  f << "<text x='" << m << "' y='" << h - 22 << "'>pose error bound per viewpoint: green 0 to "
    << "red at the " << o.target_bound_m * 1e3 << " mm target; grey: not met</text>\n"
    << "<text x='" << m << "' y='" << h - 6 << "'>black squares: the plan's "
    << r.planned.chosen.size() << " fiducials; blue circles: the uniform placement's "
    << r.uniform.chosen.size() << "</text>\n</svg>\n";
}

void WriteScene(const std::string& path, const scene::Scene& sc,
                const std::vector<scene::Fiducial>& fids, const planning::PlannerOptions& o) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(sc.file);
  } catch (const YAML::Exception& e) {
    Fail(kCommand, kExitCannotOpen, sc.file + ": " + e.what());
  }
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
    list.push_back(n);
  }
  root["fiducials"] = list;
  std::ofstream f(path);
  f << "# " << sc.name << " with fiducials placed by soi plan-fiducials (target bound "
    << o.target_bound_m << " m, at least " << o.min_visible << " visible)\n"
    <<
      [&] {
        YAML::Emitter e;
        e.SetDoublePrecision(6);
        e << root;
        return std::string(e.c_str());
      }()
    << "\n";
  if (!f) Fail(kCommand, kExitOutputError, "cannot write " + path);
}

void Run(Args& a) {
  auto sc = scene::LoadScene(a.scene);
  if (!sc.ok()) Fail(kCommand, kExitCannotOpen, sc.status().ToString());
  camera::CameraSpec spec{
      "paraboloid", 1, 1024, 1024, {{"focal_radius", 512}, {"cx", 511.5}, {"cy", 511.5}}};
  if (!a.camera.empty()) {
    auto s = camera::LoadCameraSpec(a.camera);
    if (!s.ok()) Fail(kCommand, kExitCannotOpen, s.status().ToString());
    spec = *s;
  }
  auto cam = camera::CreateCameraModel(spec);
  if (!cam.ok()) Fail(kCommand, kExitCannotOpen, "camera: " + cam.status().message());
  a.o.mount_heights_m.clear();
  std::stringstream hs(a.heights);
  for (std::string t; std::getline(hs, t, ',');) {
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str()) Fail(kCommand, kExitUsage, "--heights: '" + t + "' is not a number");
    a.o.mount_heights_m.push_back(v);
  }
  if (Status s = a.o.Validate(); !s.ok()) Fail(kCommand, kExitUsage, s.message());
  std::unique_ptr<ProgressReporter> progress;
  std::string stage;
  auto r = planning::PlanFiducials(
      *sc, **cam, a.o, [&](const std::string& st, std::size_t done, std::size_t total) {
        if (st != stage) {
          if (progress) progress->Finish();
          stage = st;
          progress =
              std::make_unique<ProgressReporter>("plan: " + st, static_cast<std::int64_t>(total));
        }
        progress->Set(static_cast<std::int64_t>(done));
      });
  if (progress) progress->Finish();
  if (!r.ok()) Fail(kCommand, kExitCannotOpen, r.status().ToString());
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) Fail(kCommand, kExitOutputError, "cannot create " + a.out + ": " + ec.message());
  const std::vector<scene::Fiducial> fids =
      planning::ToFiducials(r->candidates, r->planned.chosen, a.o);
  const std::string stem = std::filesystem::path(a.scene).stem().string();
  WriteScene(a.out + "/" + stem + "-planned.yaml", *sc, fids, a.o);
  WriteSvg(a.out + "/plan.svg", *sc, *r, a.o);
  const double ratio = r->planned.chosen.empty() ? 0
                                                 : static_cast<double>(r->uniform.chosen.size()) /
                                                       r->planned.chosen.size();
  nlohmann::json j = {{"format", "soi-fiducial-plan"},
                      {"scene", sc->name},
                      {"target_bound_m", a.o.target_bound_m},
                      {"min_visible", a.o.min_visible},
                      {"candidates", r->candidates.size()},
                      {"viewpoints", r->planned.viewpoints.size()},
                      {"viewpoints_unachievable", r->planned.unachievable},
                      {"planned",
                       {{"fiducials", r->planned.chosen.size()},
                        {"meets", r->planned.meets},
                        {"worst_bound_m", r->planned.worst_bound_m},
                        {"median_bound_m", r->planned.median_bound_m}}},
                      {"uniform",
                       {{"every_kth_candidate", r->uniform_step},
                        {"fiducials", r->uniform.chosen.size()},
                        {"worst_bound_m", r->uniform.worst_bound_m},
                        {"median_bound_m", r->uniform.median_bound_m}}},
                      {"uniform_over_planned", ratio},
                      {"seconds", r->seconds}};
  std::string verify_html;
  if (a.verify) {
    // The scene as written: what the simulator and the cart would read.
    const std::string written = a.out + "/" + stem + "-planned.yaml";
    auto planned = scene::LoadScene(written);
    if (!planned.ok()) Fail(kCommand, kExitCorrupt, planned.status().ToString());
    planning::VerifyOptions vo;
    vo.viewpoint_spacing_m = a.verify_spacing;
    vo.camera_height_m = a.o.camera_height_m;
    vo.target_bound_m = a.o.target_bound_m;
    vo.pixel_bound_px = a.o.pixel_bound_px;
    vo.samples_per_pixel = a.verify_spp;
    vo.threads = a.o.threads;
    if (Status s = vo.Validate(); !s.ok()) Fail(kCommand, kExitUsage, s.message());
    planning::PlannerOptions grid;
    grid.viewpoint_spacing_m = a.verify_spacing;
    ProgressReporter vp("verify: rendered capture",
                        static_cast<std::int64_t>(planning::ViewpointGrid(*planned, grid).size()));
    auto v = planning::VerifyPlan(*planned, **cam, vo, [&](std::size_t d, std::size_t) {
      vp.Set(static_cast<std::int64_t>(d));
    });
    vp.Finish();
    if (!v.ok()) Fail(kCommand, kExitCorrupt, written + ": verify: " + v.status().ToString());
    nlohmann::json views = nlohmann::json::array();
    for (const planning::VerifiedViewpoint& p : v->viewpoints) {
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
    j["verify"] = {{"viewpoint_spacing_m", a.verify_spacing},
                   {"viewpoints", v->viewpoints.size()},
                   {"estimated", v->estimated},
                   {"bounded", v->bounded},
                   {"fraction_meets_target", v->fraction_meets},
                   {"fraction_true_error_within_bound", v->fraction_within},
                   {"bound_over_true_error_median", v->bound_over_true_error_median},
                   {"seconds", v->seconds},
                   {"per_viewpoint", views}};
    std::printf(
        "verify: %zu rendered viewpoints (%d posed, %d bounded): bound within the %.0f mm "
        "target at %.1f %%, true error within the bound at %.1f %% of the bounded, median bound "
        "/ true error %.2f; %.1f s\n",
        v->viewpoints.size(), v->estimated, v->bounded, a.o.target_bound_m * 1e3,
        100 * v->fraction_meets, 100 * v->fraction_within, v->bound_over_true_error_median,
        v->seconds);
    std::vector<double> true_mm, bound_mm;
    for (const planning::VerifiedViewpoint& p : v->viewpoints) {
      if (std::isfinite(p.true_error_m)) true_mm.push_back(p.true_error_m * 1e3);
      if (std::isfinite(p.bound_m)) bound_mm.push_back(p.bound_m * 1e3);
    }
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "<h2>Verified by a rendered capture</h2>\n<p>%zu viewpoints every %.2f m over "
                  "the walkable floor, ray-traced in the planned scene, fiducials detected on the "
                  "whole frame: %d posed, %d bounded; the bound meets the %.0f mm target at "
                  "%.1f %% of the viewpoints; the true error is within the bound at %.1f %% of "
                  "the bounded; median bound / true error %.2f.</p>\n",
                  v->viewpoints.size(), a.verify_spacing, v->estimated, v->bounded,
                  a.o.target_bound_m * 1e3, 100 * v->fraction_meets, 100 * v->fraction_within,
                  v->bound_over_true_error_median);
    verify_html = buf;
    verify_html +=
        report::HistogramSvg(bound_mm, "rendered capture: bound per viewpoint", "mm", "viewpoints");
    verify_html += report::HistogramSvg(true_mm, "rendered capture: true error per viewpoint", "mm",
                                        "viewpoints");
  }
  std::ofstream(a.out + "/plan.json") << j.dump(2) << "\n";
  std::printf(
      "plan: %zu fiducials (of %zu candidates) for %zu viewpoints at %.0f mm "
      "(%d unachievable): worst bound %.1f mm, median %.1f mm; uniform every %d-th "
      "candidate needs %zu (ratio %.2f); %.1f s\n",
      r->planned.chosen.size(), r->candidates.size(), r->planned.viewpoints.size(),
      a.o.target_bound_m * 1e3, r->planned.unachievable, r->planned.worst_bound_m * 1e3,
      r->planned.median_bound_m * 1e3, r->uniform_step, r->uniform.chosen.size(), ratio,
      r->seconds);
  {
    // The report: the figures, the bound map and each placement's bound per viewpoint.
    std::ifstream map_in(a.out + "/plan.svg");
    const std::string map_svg((std::istreambuf_iterator<char>(map_in)), {});
    const auto bounds_mm = [](const planning::Placement& pl) {
      std::vector<double> v;
      for (const planning::ViewpointResult& vp : pl.viewpoints)
        if (std::isfinite(vp.bound_m)) v.push_back(vp.bound_m * 1e3);
      return v;
    };
    std::string body =
        "<table><tr><th>placement</th><th>fiducials</th><th>worst bound mm</th><th>median "
        "bound mm</th></tr>\n";
    body += "<tr><td>planned</td><td>" + std::to_string(r->planned.chosen.size()) + "</td><td>" +
            std::to_string(r->planned.worst_bound_m * 1e3) + "</td><td>" +
            std::to_string(r->planned.median_bound_m * 1e3) + "</td></tr>\n";
    body += "<tr><td>uniform (every " + std::to_string(r->uniform_step) +
            "-th candidate)</td><td>" + std::to_string(r->uniform.chosen.size()) + "</td><td>" +
            std::to_string(r->uniform.worst_bound_m * 1e3) + "</td><td>" +
            std::to_string(r->uniform.median_bound_m * 1e3) + "</td></tr>\n</table>\n";
    body += "<p>" + std::to_string(r->candidates.size()) + " candidates, " +
            std::to_string(r->planned.viewpoints.size()) + " viewpoints (" +
            std::to_string(r->planned.unachievable) + " unachievable), target " +
            std::to_string(a.o.target_bound_m * 1e3) + " mm; uniform / planned " +
            std::to_string(ratio) + "; " + std::to_string(r->seconds) + " s.</p>\n";
    body += "<h2>Bound over the floor</h2>\n" + map_svg;
    body += report::HistogramSvg(bounds_mm(r->planned), "planned: bound per viewpoint", "mm",
                                 "viewpoints");
    body += report::HistogramSvg(bounds_mm(r->uniform), "uniform: bound per viewpoint", "mm",
                                 "viewpoints");
    body += verify_html;
    const Status w = report::WriteTextFile(a.out + "/plan.html",
                                           report::HtmlPage("Fiducial plan: " + sc->name, body));
    if (!w.ok()) Fail(kCommand, kExitOutputError, w.ToString());
  }
  std::printf("wrote %s/%s-planned.yaml, %s/plan.json, %s/plan.svg and %s/plan.html\n",
              a.out.c_str(), stem.c_str(), a.out.c_str(), a.out.c_str(), a.out.c_str());
}

}  // namespace

void RegisterPlanningCommands(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand(
      "plan-fiducials", "Place fiducials so every walkable viewpoint meets an error bound");
  c->add_option("scene", a->scene, "Scene file (walls, obstacles, walkable region)")->required();
  c->add_option("--out", a->out, "Output directory")->required();
  c->add_option("--target-bound", a->o.target_bound_m, "Error bound every viewpoint must meet (m)");
  c->add_option("--min-visible", a->o.min_visible, "Fiducials every viewpoint must see");
  c->add_option("--pixel-bound", a->o.pixel_bound_px, "Detection error bound (px)");
  c->add_option("--fiducial-bound", a->o.fiducial_bound_m, "Mounting error bound (m)");
  c->add_option("--spacing", a->o.candidate_spacing_m, "Candidate spacing along walls (m)");
  c->add_option("--heights", a->heights, "Mounting heights, comma-separated (m)");
  c->add_option("--tag-size", a->o.tag_size_m, "Tag edge (m)");
  c->add_option("--viewpoint-spacing", a->o.viewpoint_spacing_m, "Viewpoint grid spacing (m)");
  c->add_option("--camera-height", a->o.camera_height_m, "Camera height (m)");
  c->add_option("--camera", a->camera,
                "CameraSpec YAML (default: the ideal paraboloid, 1024 x 1024, focal radius 512)");
  c->add_option("--threads", a->o.threads, "Worker threads");
  c->add_flag("--verify", a->verify,
              "Check the plan by a rendered capture of the planned scene (detect, pose, bound)");
  c->add_option("--verify-spacing", a->verify_spacing, "Viewpoint spacing of the check (m)")
      ->check(CLI::Range(0.05, 100.0));
  c->add_option("--verify-samples", a->verify_spp, "Rendered samples per pixel of the check")
      ->check(CLI::Range(1, 64));
  c->callback([a] { Run(*a); });
}

}  // namespace soi::cli
