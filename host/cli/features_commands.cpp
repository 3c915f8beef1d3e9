// `soi features RUN --out FILE [--poses bundle.json] [options]`: feature globalization over a
// capture run (docs/features.md), the features file the renderer's feature warp reads. The work
// is host/features; this opens the run, decodes its frames as grey, prints the stages' figures.
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/run/run.hpp"
#include "soi/host/features/features_file.hpp"
#include "soi/host/features/globalize.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "features";

struct FeaturesArgs {
  std::string run, out, poses;
  int step = 1;
  std::size_t max_images = 0;
  bool single_path = false;
  features::GlobalizeOptions o;
};

void Run(FeaturesArgs& a) {
  run::PoseSource ps;
  ps.bundle_json = a.poses;
  ps.step = a.step;
  auto opened = run::OpenRun(a.run, ps);
  if (!opened.ok()) Fail(kCommand, kExitCannotOpen, opened.status().ToString());
  run::Run& r = *opened;
  if (r.poses.size() < 2) {
    Fail(kCommand, kExitCorrupt,
         a.run + ": " + std::to_string(r.poses.size()) +
             " frames with a pose; globalization needs at least two");
  }
  if (a.max_images > 0 && r.poses.size() > a.max_images) {
    // Evenly thinned to at most max_images (every k-th frame).
    const std::size_t k = (r.poses.size() + a.max_images - 1) / a.max_images;
    std::vector<run::FramePose> kept;
    for (std::size_t i = 0; i < r.poses.size(); i += k) kept.push_back(r.poses[i]);
    r.poses = std::move(kept);
  }
  std::vector<features::FeatureImage> images;
  features::FeaturesFile file;
  for (const run::FramePose& p : r.poses) {
    const geom::Vec3d t = p.T_world_camera.translation();
    images.push_back({static_cast<nav::SampleId>(p.index), p.T_world_camera, {t.x(), t.y()}});
    file.images.push_back({static_cast<nav::SampleId>(p.index), p.frame_number});
  }
  const features::ImageLoader load = [&](std::size_t i) -> Result<image::Image> {
    const run::FramePose& p = r.poses[i];
    auto bytes = r.reader->ReadFrame(p.index);
    if (!bytes.ok()) return bytes.status();
    image::JpegDecodeOptions jo;
    jo.output = image::JpegDecodeOptions::Output::kGray8;
    auto img = image::DecodeJpeg(*bytes, jo);
    if (!img.ok()) {
      return img.status().WithContext(a.run + ": frame " + std::to_string(p.frame_number));
    }
    return img;
  };
  a.o.merge = !a.single_path;
  std::unique_ptr<ProgressReporter> progress;  // made when the source count is known
  features::GlobalizeStats st;
  const auto t0 = std::chrono::steady_clock::now();
  auto set = features::Globalize(*r.camera, images, load, a.o, &st,
                                 [&](std::size_t done, std::size_t total) {
                                   if (!progress) {
                                     progress = std::make_unique<ProgressReporter>(
                                         "features: sources", static_cast<std::int64_t>(total));
                                   }
                                   progress->Set(static_cast<std::int64_t>(done));
                                 });
  if (progress) progress->Finish();
  if (!set.ok()) Fail(kCommand, ExitCodeFor(set.status()), set.status().message());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  file.set = std::move(*set);
  if (Status s = features::WriteFeatures(a.out, file); !s.ok()) {
    Fail(kCommand, kExitOutputError, s.message());
  }
  std::printf("soi features: %zu images, %zu sources, %zu corners, %zu tracks (%zu KLT steps)\n",
              st.images, st.sources, st.detected, st.tracks, st.steps);
  std::printf(
      "  tracks stopped: %zu at the rim, %zu drift, %zu texture, %zu appearance, %zu "
      "geometry\n",
      st.stopped_rim, st.stopped_drift, st.stopped_texture, st.stopped_appearance,
      st.stopped_geometry);
  std::printf(
      "  %zu candidate pairs, %zu merges (%zu refused), %zu global features, %zu "
      "triangulated\n",
      st.candidate_pairs, st.merges, st.refused_merges, st.labels, st.triangulated);
  std::printf(
      "  %.1f s (detect %.1f, track %.1f, label %.1f, triangulate %.1f; %zu decodes): "
      "%.1f min per 1000 images\n",
      seconds, st.seconds_detect, st.seconds_track, st.seconds_label, st.seconds_triangulate,
      st.decodes, seconds / 60.0 * 1000.0 / static_cast<double>(st.images));
  std::printf("wrote %s\n", a.out.c_str());
}

}  // namespace

void RegisterFeaturesCommands(CLI::App& app) {
  auto a = std::make_shared<FeaturesArgs>();
  features::GlobalizeOptions& o = a->o;
  CLI::App* cmd = app.add_subcommand(
      "features", "Globalize features over a capture run for the feature warp (docs/features.md)");
  cmd->add_option("run", a->run, "A capture dataset directory")->required();
  cmd->add_option("--out", a->out, "The features file to write")->required();
  cmd->add_option("--poses", a->poses, "Poses from a bundle.json (default: live poses)");
  cmd->add_option("--step", a->step, "Every step-th frame (default 1)")->check(CLI::PositiveNumber);
  cmd->add_option("--max-images", a->max_images,
                  "Every k-th frame, k chosen for at most this many images (default: all)");
  cmd->add_option("--source-spacing", o.source_spacing_m,
                  "Sources (detection images) at least this far apart, m (default 0.3)");
  cmd->add_option("--per-source", o.features_per_source, "Corners per source (default 400)");
  cmd->add_option("--radius", o.radius_m, "Propagation radius around a source, m (default 1.2)");
  cmd->add_option("--max-hops", o.max_hops, "Propagation steps at most (default 40)");
  cmd->add_option("--epsilon", o.epsilon_px,
                  "Two tracks within this many px in one image may be one feature (default 1)");
  cmd->add_option("--fb-max", o.fb_max_px, "Forward-backward error limit, px (default 0.5)");
  cmd->add_option("--min-ncc", o.min_ncc,
                  "A step's window correlates with the source's at least this (default 0.9)");
  cmd->add_option("--max-residual", o.max_residual_px,
                  "Triangulation RMS residual limit, px (default 0.4)");
  cmd->add_flag("--single-path", a->single_path,
                "no labelling: every KLT track its own feature (the baseline)");
  cmd->callback([a] { Run(*a); });
}

}  // namespace soi::cli
