// `soi export nerfstudio|colmap DATASET --out DIR [--poses bundle.json]`: a capture run as
// input for other tools (docs/export.md). The camera comes from the dataset's metadata, the
// poses from the live poses or a bundle adjustment, the fiducials (COLMAP's 3-D points) from the
// metadata or the bundle.
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/run/run.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/export/export.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "export";  // Fail's prefix: "soi export: ..."

struct ExportArgs {
  std::string dataset, out, poses;
  int step = 1;
  int quality = 92;
  int threads = 2;
  int width = 2048;     // nerfstudio
  int face_size = 512;  // colmap
};

struct Loaded {
  std::unique_ptr<dataset::DatasetReader> reader;
  std::unique_ptr<camera::CameraModel> camera;
  std::vector<run::FramePose> poses;
};

Loaded Load(const ExportArgs& a) {
  run::PoseSource source{a.poses, a.step};
  auto opened = run::OpenRun(a.dataset, source);
  if (!opened.ok()) Fail(kCommand, kExitCannotOpen, opened.status().ToString());
  Loaded l{std::move(opened->reader), std::move(opened->camera), std::move(opened->poses)};
  if (l.poses.empty()) Fail(kCommand, kExitCannotOpen, a.dataset + ": no frames to export");
  return l;
}

// Tag centres: the bundle's adjusted fiducials when --poses names a bundle, else the metadata's.
std::vector<exports::Fiducial3d> Fiducials(const ExportArgs& a, const dataset::DatasetReader& r) {
  std::vector<exports::Fiducial3d> out;
  if (!a.poses.empty()) {
    std::ifstream f(a.poses);
    const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
    if (!j.is_discarded() && j.contains("fiducials") && j["fiducials"].is_array()) {
      for (const nlohmann::json& t : j["fiducials"]) {
        if (!t.contains("id") || !t.contains("position") || !t["position"].is_array() ||
            t["position"].size() != 3) {
          Fail(kCommand, kExitCannotOpen,
               a.poses + ": fiducials: expected id and position [x, y, z]");
        }
        out.push_back({t["id"].get<int>(),
                       {t["position"][0].get<double>(), t["position"][1].get<double>(),
                        t["position"][2].get<double>()}});
      }
      return out;
    }
  }
  auto fids = calib::FiducialsFromJson(r.metadata().fiducials, a.dataset + "/metadata.json");
  if (!fids.ok()) Fail(kCommand, kExitCannotOpen, fids.status().ToString());
  for (const calib::FiducialPrior& p : *fids) out.push_back({p.id, p.T_world_tag.translation()});
  return out;
}

void Report(const char* what, const exports::ExportSummary& s, const std::string& out) {
  std::printf("%s: %zu frames, %zu images", what, s.frames, s.images);
  if (s.points > 0 || s.observations > 0)
    std::printf(", %zu points, %zu observations", s.points, s.observations);
  std::printf(" in %s\n", out.c_str());
  for (const std::string& k : s.skipped) std::printf("  skipped: %s\n", k.c_str());
}

// Runs one export with a progress bar over its frames and reports what it wrote.
void RunExport(
    const std::string& name, const ExportArgs& a, std::size_t frames,
    const std::function<Result<exports::ExportSummary>(const exports::ProgressFn&)>& run) {
  ProgressReporter progress("export " + name, static_cast<std::int64_t>(frames));
  auto s = run([&](std::size_t d, std::size_t) { progress.Set(static_cast<std::int64_t>(d)); });
  progress.Finish();
  if (!s.ok()) Fail(kCommand, kExitOutputError, s.status().ToString());
  Report(name.c_str(), *s, a.out);
}

void AddCommon(CLI::App* c, ExportArgs* a) {
  c->add_option("dataset", a->dataset, "Capture dataset directory")->required();
  c->add_option("--out", a->out, "Output directory")->required();
  c->add_option("--poses", a->poses, "bundle.json of `soi bundle` (default: the live poses)");
  c->add_option("--step", a->step, "Export every N-th frame")->check(CLI::Range(1, 1000000));
  c->add_option("--quality", a->quality, "JPEG quality")->check(CLI::Range(1, 100));
  c->add_option("--threads", a->threads, "Worker threads")->check(CLI::Range(1, 256));
}

}  // namespace

void RegisterExportCommands(CLI::App& app) {
  CLI::App* ex = app.add_subcommand("export", "Export a capture run for other tools");
  ex->require_subcommand(1);
  auto ns = std::make_shared<ExportArgs>();
  CLI::App* n = ex->add_subcommand("nerfstudio",
                                   "transforms.json (EQUIRECTANGULAR) and equirectangular frames");
  AddCommon(n, ns.get());
  n->add_option("--width", ns->width, "Equirectangular width (height is half)")
      ->check(CLI::Range(4, 16384));
  n->callback([ns] {
    Loaded l = Load(*ns);
    exports::NerfstudioOptions o;
    o.width = ns->width;
    o.jpeg_quality = ns->quality;
    o.threads = ns->threads;
    RunExport("nerfstudio", *ns, l.poses.size(), [&](const exports::ProgressFn& p) {
      return exports::ExportNerfstudio(*l.reader, *l.camera, l.poses, o, ns->out, p);
    });
  });

  auto cm = std::make_shared<ExportArgs>();
  CLI::App* c =
      ex->add_subcommand("colmap", "COLMAP text model of pinhole cube faces, fiducials as points");
  AddCommon(c, cm.get());
  c->add_option("--face-size", cm->face_size, "Cube face size in pixels (90 degrees across)")
      ->check(CLI::Range(2, 16384));
  c->callback([cm] {
    Loaded l = Load(*cm);
    exports::ColmapOptions o;
    o.face_size = cm->face_size;
    o.jpeg_quality = cm->quality;
    o.threads = cm->threads;
    const std::vector<exports::Fiducial3d> fids = Fiducials(*cm, *l.reader);
    RunExport("colmap", *cm, l.poses.size(), [&](const exports::ProgressFn& p) {
      return exports::ExportColmap(*l.reader, *l.camera, l.poses, fids, o, cm->out, p);
    });
  });
}

}  // namespace soi::cli
