// Close-ups for AR (soi/host/vdgm/close_up.hpp) against the simulator's truth, the seed's
// figures: model-based, VDTM and VDGM+VDTM on the gallery's objects (PSNR and SSIM in the object
// region, boundary errors along the true silhouette), the PSNR cost of GrabCut masks against the
// simulator's, PSNR against the number of input images, and time per frame against object
// pixels. Poses are the simulator's (an oracle, labelled so). Pictures side by side with the
// truth (close_up_<object>.png) and close_up_bench.json next to --benchmark_out (or here).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "bench_out_dir.hpp"
#include "close_up_rig.hpp"
#include "soi/common/image/png.hpp"
#include "soi/host/report/html.hpp"

namespace {

using namespace soi;
using namespace soi::vdgm;
using testing::CloseUpRig;

struct Row {
  double psnr = 0, ssim = 0, boundary = 0, ms = 0, object_px = 0;
};

const double kUserAzimuths[] = {25.0, 115.0, 200.0, 290.0};

// Mean over the user cameras at `distance` of one method; optionally the AR images of the first.
Result<Row> Evaluate(const CloseUpRig& rig, CloseUpRenderer* r, const CloseUpOptions& o,
                     double distance, image::Image* first_ar, image::Image* first_truth) {
  Row row;
  int n = 0;
  for (double az : kUserAzimuths) {
    const geom::SE3d T =
        testing::LookAt(testing::OnSphere(rig.centre(), distance, az, 30), rig.centre());
    testing::Truth truth;
    SOI_RETURN_IF_ERROR(rig.Render(T, &truth));
    CloseUpFrame f;
    CloseUpStats st;
    SOI_RETURN_IF_ERROR(r->Render(rig.camera(), T, o, &f, &st));
    image::Image ar;
    SOI_RETURN_IF_ERROR(CloseUpRenderer::Composite(f, truth.background, &ar));
    SOI_ASSIGN_OR_RETURN(testing::Score s, testing::ScoreCloseUp(ar, f, truth));
    if (n == 0 && first_ar) {
      *first_ar = ar;
      *first_truth = truth.ar;
    }
    row.psnr += s.psnr_db;
    row.ssim += s.ssim;
    row.boundary += s.boundary_errors;
    row.ms += st.depth_ms + st.vdgm_ms + st.colour_ms;
    row.object_px += st.mesh_pixels;
    ++n;
  }
  row.psnr /= n;
  row.ssim /= n;
  row.ms /= n;
  row.object_px /= n;
  return row;
}

image::Image SideBySide(const std::vector<const image::Image*>& images) {
  const int w = images[0]->width(), h = images[0]->height();
  image::Image out(w * static_cast<int>(images.size()), h, image::PixelFormat::kRgb8);
  for (std::size_t k = 0; k < images.size(); ++k)
    for (int y = 0; y < h; ++y)
      std::copy_n(images[k]->view().row(y), 3 * w, out.view().row(y) + 3 * w * static_cast<int>(k));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Close-ups: model-based, VDTM, VDGM+VDTM against the simulator's truth"};
  std::vector<std::string> objects = {"urn", "bronze_bust", "sculpture"};
  int width = 320, height = 240;
  app.add_option("--objects", objects, "Gallery objects")->delimiter(',');
  app.add_option("--width", width);
  app.add_option("--height", height);
  app.allow_extras();
  CLI11_PARSE(app, argc, argv);
  const std::filesystem::path out = bench::BenchOutDir(argc, argv);
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  if (!scene.ok()) {
    std::fprintf(stderr, "%s\n", scene.status().ToString().c_str());
    return 1;
  }
  nlohmann::json js;
  const double f = 280.0 * width / 320;
  for (const std::string& name : objects) {
    auto rig = CloseUpRig::Create(*scene, name, width, height, f);
    if (!rig.ok()) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), rig.status().ToString().c_str());
      return 1;
    }
    sim::RoughMeshReport rep;
    auto rough = sim::DegradeMesh((*rig)->true_mesh(), sim::RoughMeshOptions{}, &rep);
    if (!rough.ok()) return 1;
    std::printf("%s: rough mesh %s; 24 views at 0.75 m, users at 0.55 m (true poses: oracle)\n",
                name.c_str(), rep.ToString().c_str());
    image::Image pics[4], truth_pic;
    auto views = (*rig)->Capture(3, 8, 0.75, 10, 60);
    if (!views.ok()) {
      std::fprintf(stderr, "%s\n", views.status().ToString().c_str());
      return 1;
    }
    auto r = CloseUpRenderer::Create(*rough, std::move(*views));
    if (!r.ok()) return 1;
    // The simulator's masks first, then the same views with GrabCut's.
    for (bool grabcut : {false, true}) {
      if (grabcut && !(*r)->MaskWithGrabCut().ok()) return 1;
      for (CloseUpMethod m :
           {CloseUpMethod::kModelBased, CloseUpMethod::kVdtm, CloseUpMethod::kVdgmVdtm}) {
        if (grabcut && m != CloseUpMethod::kVdgmVdtm) continue;  // only VDGM reads the masks
        for (int expand : {4, 0}) {
          if (m != CloseUpMethod::kVdgmVdtm && expand == 0) continue;
          CloseUpOptions o;
          o.method = m;
          o.vdgm.expand_px = expand;
          const int pic =
              m == CloseUpMethod::kVdgmVdtm ? (expand == 4 ? 2 : 3) : static_cast<int>(m);
          auto row = Evaluate(**rig, r->get(), o, 0.55, grabcut ? nullptr : &pics[pic], &truth_pic);
          if (!row.ok()) {
            std::fprintf(stderr, "%s\n", row.status().ToString().c_str());
            return 1;
          }
          const std::string label =
              std::string(CloseUpMethodName(m)) +
              (m == CloseUpMethod::kVdgmVdtm ? " expand " + std::to_string(expand) : "") +
              (grabcut ? ", GrabCut masks" : (m == CloseUpMethod::kVdgmVdtm ? ", true masks" : ""));
          std::printf(
              "  %-28s PSNR %6.2f dB  SSIM %.3f  boundary errors %6.0f  %6.1f ms/frame (%.0f "
              "object px)\n",
              label.c_str(), row->psnr, row->ssim, row->boundary, row->ms, row->object_px);
          js[name]["methods"][label] = {{"psnr_db", row->psnr},
                                        {"ssim", row->ssim},
                                        {"boundary_errors", row->boundary},
                                        {"ms", row->ms}};
        }
      }
    }
    const image::Image side = SideBySide({&truth_pic, &pics[0], &pics[1], &pics[2], &pics[3]});
    (void)image::WritePng(out / ("close_up_" + name + ".png"), side);

    // PSNR against the number of inputs (VDTM and VDGM+VDTM, true masks).
    std::printf("  inputs  vdtm PSNR / boundary   vdgm PSNR / boundary\n");
    for (int per_ring : {4, 6, 8, 12}) {
      auto fewer = (*rig)->Capture(3, per_ring, 0.75, 10, 60);
      if (!fewer.ok()) return 1;
      auto rf = CloseUpRenderer::Create(*rough, std::move(*fewer));
      if (!rf.ok()) return 1;
      Row rows[2];
      for (int k = 0; k < 2; ++k) {
        CloseUpOptions o;
        o.method = k == 0 ? CloseUpMethod::kVdtm : CloseUpMethod::kVdgmVdtm;
        auto row = Evaluate(**rig, rf->get(), o, 0.55, nullptr, nullptr);
        if (!row.ok()) return 1;
        rows[k] = *row;
      }
      std::printf("  %6d  %6.2f dB / %6.0f       %6.2f dB / %6.0f\n", 3 * per_ring, rows[0].psnr,
                  rows[0].boundary, rows[1].psnr, rows[1].boundary);
      js[name]["inputs"].push_back({{"views", 3 * per_ring},
                                    {"vdtm_psnr_db", rows[0].psnr},
                                    {"vdgm_psnr_db", rows[1].psnr},
                                    {"vdtm_boundary", rows[0].boundary},
                                    {"vdgm_boundary", rows[1].boundary}});
    }
  }
  // Time per frame against object pixels: the urn from nearer and nearer, at 640 x 480.
  {
    auto rig = CloseUpRig::Create(*scene, "urn", 640, 480, 560);
    auto rough = sim::DegradeMesh((*rig)->true_mesh(), sim::RoughMeshOptions{});
    auto views = (*rig)->Capture(3, 8, 0.75, 10, 60);
    auto r = CloseUpRenderer::Create(*rough, std::move(*views));
    if (!r.ok()) return 1;
    std::printf("time per frame against object pixels (urn, 640 x 480, VDGM+VDTM, 2 cores)\n");
    for (double d : {1.2, 0.9, 0.7, 0.55, 0.45}) {
      const geom::SE3d T =
          testing::LookAt(testing::OnSphere((*rig)->centre(), d, 40, 30), (*rig)->centre());
      CloseUpOptions o;
      CloseUpFrame fr;
      CloseUpStats st;
      double ms[3] = {0, 0, 0};
      for (int rep = 0; rep < 3; ++rep) {
        if (!(*r)->Render((*rig)->camera(), T, o, &fr, &st).ok()) return 1;
        ms[0] += st.depth_ms / 3;
        ms[1] += st.vdgm_ms / 3;
        ms[2] += st.colour_ms / 3;
      }
      std::printf(
          "  %6d object px: depth %6.1f ms, VDGM %6.1f ms, VDTM colour %6.1f ms, total %6.1f ms\n",
          st.mesh_pixels, ms[0], ms[1], ms[2], ms[0] + ms[1] + ms[2]);
      js["timing"].push_back({{"object_px", st.mesh_pixels},
                              {"depth_ms", ms[0]},
                              {"vdgm_ms", ms[1]},
                              {"colour_ms", ms[2]}});
    }
  }
  (void)report::WriteTextFile(out / "close_up_bench.json", js.dump(2) + "\n");
  std::printf(
      "wrote close_up_<object>.png (truth | model | VDTM | VDGM+VDTM | VDGM+VDTM expand 0) and "
      "close_up_bench.json to %s\n",
      out.string().c_str());
  return 0;
}
