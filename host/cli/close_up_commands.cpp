// `soi close-up DIR --out OUT [--method vdgm|vdtm|model|all] [--masks grabcut|none] [--expand N]
// [--jump-edge M] [--solver NAME]`: object close-ups for AR (docs/vdgm.md) from an object capture
// directory (soi-sim object-capture writes one): foreground masks by GrabCut seeded by the rough
// mesh, the close-up renderer, every user camera's AR image written as PNG with frames.json and
// an index.html. When DIR has truth/ (the simulator's), each image is scored against the ideal AR
// image and the figures say so.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/image/png.hpp"
#include "soi/host/eval/close_up_score.hpp"
#include "soi/host/report/html.hpp"
#include "soi/host/vdgm/capture_file.hpp"
#include "soi/host/vdgm/close_up.hpp"

namespace soi::cli {
namespace {

namespace fs = std::filesystem;
constexpr const char* kCommand = "close-up";

struct CloseUpArgs {
  std::string dir, out, method = "all", masks = "grabcut", solver = "multigrid";
  int expand = 4;
  double jump_edge = 0.05;
};

Result<std::vector<std::uint8_t>> ReadMask(const fs::path& p, int w, int h) {
  SOI_ASSIGN_OR_RETURN(image::Image m, image::ReadPng(p));
  if (m.width() != w || m.height() != h || m.format() != image::PixelFormat::kGray8)
    return InvalidArgument(p.string() + ": expected a " + std::to_string(w) + "x" +
                           std::to_string(h) + " grey mask");
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      out[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] =
          m.view().row(y)[x] > 127;
  return out;
}

void Run(const CloseUpArgs& a) {
  Result<vdgm::ObjectCapture> cap = vdgm::LoadObjectCapture(a.dir);
  if (!cap.ok()) Fail(kCommand, kExitCannotOpen, cap.status().ToString());
  std::vector<vdgm::CloseUpMethod> methods;
  if (a.method == "all") {
    methods = {vdgm::CloseUpMethod::kModelBased, vdgm::CloseUpMethod::kVdtm,
               vdgm::CloseUpMethod::kVdgmVdtm};
  } else {
    Result<vdgm::CloseUpMethod> m = vdgm::ParseCloseUpMethod(a.method);
    if (!m.ok()) Fail(kCommand, kExitUsage, m.status().message());
    methods = {*m};
  }
  Result<vdgm::Solver> solver = vdgm::ParseSolver(a.solver);
  if (!solver.ok()) Fail(kCommand, kExitUsage, solver.status().message());
  if (a.masks != "grabcut" && a.masks != "none")
    Fail(kCommand, kExitUsage, "--masks " + a.masks + ": expected grabcut or none");
  auto cam = camera::CreateCameraModel(cap->camera);
  if (!cam.ok()) Fail(kCommand, kExitCannotOpen, cam.status().ToString());
  const int w = cap->camera.width, h = cap->camera.height;
  std::printf("%s: '%s', %zu views, %zu user cameras, rough mesh %zu faces; poses: %s\n",
              a.dir.c_str(), cap->object.c_str(), cap->views.size(), cap->users.size(),
              cap->rough.faces.size(), cap->poses.c_str());
  Result<std::unique_ptr<vdgm::CloseUpRenderer>> r =
      vdgm::CloseUpRenderer::Create(cap->rough, std::move(cap->views));
  if (!r.ok()) Fail(kCommand, kExitCannotOpen, r.status().ToString());
  // The inputs' foreground masks, as a user gets them.
  if (a.masks == "grabcut") {
    ProgressReporter progress("GrabCut masks", static_cast<std::int64_t>((*r)->views()));
    const Status s = (*r)->MaskWithGrabCut(8, 4, [&](int done, int) { progress.Set(done); });
    progress.Finish();
    if (!s.ok()) Fail(kCommand, kExitCannotOpen, s.ToString());
  }
  std::printf("  %d camera triangles on the sphere of directions, %d degenerate faces dropped\n",
              (*r)->triangles(), (*r)->dropped_faces());
  const fs::path truth_dir = fs::path(a.dir) / "truth";
  const bool scored = fs::exists(truth_dir);
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) Fail(kCommand, kExitOutputError, "cannot create " + a.out + ": " + ec.message());
  nlohmann::json frames = nlohmann::json::array(), summary = nlohmann::json::object();
  std::string html;
  ProgressReporter progress("close-up",
                            static_cast<std::int64_t>(cap->users.size() * methods.size()));
  for (const vdgm::CloseUpMethod m : methods) {
    const std::string name = vdgm::CloseUpMethodName(m);
    fs::create_directories(fs::path(a.out) / name, ec);
    vdgm::CloseUpOptions o;
    o.method = m;
    o.vdgm.expand_px = a.expand;
    o.vdgm.jump_edge = a.jump_edge;
    o.vdgm.solver = *solver;
    if (Status s = o.Validate(); !s.ok()) Fail(kCommand, kExitUsage, s.message());
    double psnr = 0, ssim = 0, ms = 0;
    long long boundary = 0;
    for (const vdgm::UserCamera& u : cap->users) {
      vdgm::CloseUpFrame f;
      vdgm::CloseUpStats st;
      if (Status s = (*r)->Render(**cam, u.T_world_camera, o, &f, &st); !s.ok())
        Fail(kCommand, kExitCorrupt, u.name + ": " + s.ToString());
      image::Image ar;
      if (Status s = vdgm::CloseUpRenderer::Composite(f, u.background, &ar); !s.ok())
        Fail(kCommand, kExitCorrupt, u.name + ": " + s.ToString());
      const std::string file = name + "/" + u.name + ".png";
      if (Status s = image::WritePng(fs::path(a.out) / file, ar.view()); !s.ok())
        Fail(kCommand, kExitOutputError, s.ToString());
      const double t = st.depth_ms + st.vdgm_ms + st.colour_ms;
      nlohmann::json fj = {{"method", name},
                           {"user", u.name},
                           {"file", file},
                           {"object_pixels", st.object_pixels},
                           {"blended", st.blended},
                           {"no_triangle", st.no_triangle},
                           {"occluded", st.occluded},
                           {"ms", t}};
      ms += t;
      if (scored) {
        Result<image::Image> truth = image::ReadPng(truth_dir / (u.name + "_ar.png"));
        Result<std::vector<std::uint8_t>> mask = ReadMask(truth_dir / (u.name + "_mask.png"), w, h);
        if (!truth.ok() || !mask.ok())
          Fail(kCommand, kExitCannotOpen, (truth.ok() ? mask.status() : truth.status()).ToString());
        Result<eval::CloseUpScore> s = eval::ScoreCloseUp(ar, f.alpha, *truth, *mask);
        if (!s.ok()) Fail(kCommand, kExitCorrupt, u.name + ": " + s.status().ToString());
        fj["psnr_db"] = s->psnr_db;
        fj["ssim"] = s->ssim;
        fj["boundary_errors"] = s->boundary_errors;
        psnr += s->psnr_db;
        ssim += s->ssim;
        boundary += s->boundary_errors;
      }
      frames.push_back(fj);
      progress.Add();
    }
    const double n = std::max<double>(cap->users.size(), 1);
    summary[name] = {{"mean_ms", ms / n}};
    if (scored) {
      summary[name].update(
          {{"mean_psnr_db", psnr / n}, {"mean_ssim", ssim / n}, {"boundary_errors", boundary}});
      std::printf(
          "  %-6s mean PSNR %.2f dB, SSIM %.3f, boundary errors %lld, %.0f ms per frame (against "
          "the simulator's truth)\n",
          name.c_str(), psnr / n, ssim / n, boundary, ms / n);
    } else {
      std::printf("  %-6s %.0f ms per frame (no truth/ in %s: not scored)\n", name.c_str(), ms / n,
                  a.dir.c_str());
    }
  }
  progress.Finish();
  for (const vdgm::UserCamera& u : cap->users) {
    std::string row = "<p>" + report::HtmlEscape(u.name) + "</p>\n";
    if (scored)
      row +=
          report::ImageTag(fs::relative(truth_dir / (u.name + "_ar.png"), a.out).string(), "truth");
    for (const vdgm::CloseUpMethod m : methods) {
      const std::string file = std::string(vdgm::CloseUpMethodName(m)) + "/" + u.name + ".png";
      row += report::ImageTag(file, vdgm::CloseUpMethodName(m));
    }
    html += row + "\n";
  }
  const nlohmann::json doc = {{"summary", summary},
                              {"poses", cap->poses},
                              {"masks", a.masks},
                              {"scored", scored ? "against the simulator's truth" : "no"},
                              {"frames", frames}};
  if (Status s = report::WriteTextFile(fs::path(a.out) / "frames.json", doc.dump(2) + "\n");
      !s.ok())
    Fail(kCommand, kExitOutputError, s.ToString());
  if (Status s = report::WriteTextFile(
          fs::path(a.out) / "index.html",
          report::HtmlPage("soi close-up: " + cap->object,
                           "<p>truth | " + std::string(a.method) + " (docs/vdgm.md)</p>\n" + html,
                           "img{max-width:19%;margin:2px}"));
      !s.ok())
    Fail(kCommand, kExitOutputError, s.ToString());
  std::printf("wrote %s/frames.json and index.html\n", a.out.c_str());
}

}  // namespace

void RegisterCloseUpCommands(CLI::App& app) {
  auto a = std::make_shared<CloseUpArgs>();
  CLI::App* cmd = app.add_subcommand(
      "close-up", "Object close-ups for AR from an object capture (VDGM + VDTM, docs/vdgm.md)");
  cmd->add_option("dir", a->dir, "Object capture directory (soi-sim object-capture)")->required();
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->add_option("--method", a->method, "vdgm, vdtm, model or all (default)");
  cmd->add_option("--masks", a->masks, "Input foreground masks: grabcut (default) or none");
  cmd->add_option("--expand", a->expand, "VDGM: dilations of the mesh's region (pixels)");
  cmd->add_option("--jump-edge", a->jump_edge, "VDGM: theta_JE, the depth step kept sharp (m)");
  cmd->add_option("--solver", a->solver, "VDGM: cg, jacobi, ic, multigrid (default) or eigen");
  cmd->callback([a] { Run(*a); });
}

}  // namespace soi::cli
