#include "soi/host/eval/spacetime_score.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "soi/common/image/metrics.hpp"
#include "soi/common/image/png.hpp"

namespace soi::eval {

Result<SpacetimeTruth> LoadSpacetimeTruth(const std::filesystem::path& dir) {
  const std::filesystem::path p = dir / "truth" / "truth.json";
  std::ifstream in(p);
  if (!in) return NotFound(p.string() + ": no truth (only simulated captures are scored)");
  std::stringstream ss;
  ss << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(ss.str(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return ParseError(p.string() + ": not a JSON object");
  SpacetimeTruth t;
  try {
    t.fps = j.at("fps").get<double>();
    for (const nlohmann::json& c : j.at("cameras")) {
      SpacetimeTruthCamera k;
      k.name = c.at("name").get<std::string>();
      k.offset_to_reference_s = c.at("offset_to_reference_s").get<double>();
      k.audio_delay_s = c.value("audio_delay_s", 0.0);
      for (int i = 0; i < 3; ++i) {
        k.gain[static_cast<std::size_t>(i)] =
            c.at("gain").at(static_cast<std::size_t>(i)).get<double>();
        k.offset[static_cast<std::size_t>(i)] =
            c.at("offset").at(static_cast<std::size_t>(i)).get<double>();
      }
      t.cameras.push_back(k);
    }
    for (const nlohmann::json& q : j.at("probes")) {
      SpacetimeProbe pr;
      pr.image = dir / q.at("image").get<std::string>();
      pr.cameras = q.at("cameras").get<std::vector<std::string>>();
      pr.weights = q.at("weights").get<std::vector<double>>();
      pr.time_reference_s = q.at("time_reference_s").get<double>();
      t.probes.push_back(pr);
    }
  } catch (const nlohmann::json::exception& e) {
    return ParseError(p.string() + ": " + e.what());
  }
  return t;
}

OffsetScore ScoreOffsets(const spacetime::SyncResult& sync, const SpacetimeTruth& truth) {
  OffsetScore s;
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < sync.offsets.size() && i < truth.cameras.size(); ++i) {
    const double e = sync.offsets[i].offset_s - truth.cameras[i].offset_to_reference_s;
    s.errors_s.push_back(e);
    if (i == 0) continue;  // the reference is 0 by definition
    sum += e * e;
    ++n;
    s.max_s = std::max(s.max_s, std::abs(e));
    s.within_3_sigma += std::abs(e) <= 3 * sync.offsets[i].sigma_s;
  }
  s.rms_s = n > 0 ? std::sqrt(sum / n) : 0;
  return s;
}

ColourScore ScoreColours(const spacetime::ColourCorrection& cc, const SpacetimeTruth& truth) {
  ColourScore s;
  int n = 0;
  for (std::size_t c = 0; c < cc.cameras.size() && c < truth.cameras.size(); ++c) {
    for (int ch = 0; ch < 3; ++ch) {
      const auto k = static_cast<std::size_t>(ch);
      const double g = truth.cameras[c].gain[k], o = 255 * truth.cameras[c].offset[k];
      for (double ref = 32; ref <= 224; ref += 32) {
        const double v = g * ref + o;  // what the camera recorded
        const double est = cc.cameras[c].gain[k] * v + cc.cameras[c].offset[k];
        s.error_levels += std::abs(est - ref);
        s.uncorrected_levels += std::abs(v - ref);
        ++n;
      }
    }
  }
  if (n > 0) {
    s.error_levels /= n;
    s.uncorrected_levels /= n;
  }
  return s;
}

Result<double> ScoreProbe(const cv::Mat& rendered, const cv::Rect& crop, const cv::Mat& truth) {
  if (truth.cols < crop.x + crop.width || truth.rows < crop.y + crop.height)
    return InvalidArgument(fmt::format("probe: the truth image ({} x {}) does not hold the crop",
                                       truth.cols, truth.rows));
  // Strided views: the crop of the truth is compared where it lies, without a copy.
  SOI_ASSIGN_OR_RETURN(image::ConstImageView a, image::ViewOfMat(rendered));
  SOI_ASSIGN_OR_RETURN(image::ConstImageView b, image::ViewOfMat(truth(crop)));
  SOI_ASSIGN_OR_RETURN(image::PsnrResult p, image::ComputePsnr(a, b));
  return p.psnr;
}

Result<ProbeScores> ScoreSpacetimeProbes(const spacetime::SpacetimeCapture& c,
                                         const SpacetimeTruth& truth,
                                         const spacetime::SpacetimeRenderOptions& options,
                                         bool pictures) {
  namespace st = spacetime;
  const st::Method methods[] = {st::Method::kSpacetime, st::Method::kNearest,
                                st::Method::kCrossFade};
  const st::SpacetimeRenderer renderer = c.renderer();
  ProbeScores out;
  for (std::size_t k = 0; k < truth.probes.size(); ++k) {
    const SpacetimeProbe& p = truth.probes[k];
    SOI_ASSIGN_OR_RETURN(st::NavPoint np, c.PointBetween(p.cameras, p.weights, p.time_reference_s));
    SOI_ASSIGN_OR_RETURN(image::Image ti, image::ReadPng(p.image));
    std::vector<cv::Mat> row;
    std::array<double, 3> db{};
    cv::Rect crop;
    for (std::size_t m = 0; m < 3; ++m) {
      st::SpacetimeRenderOptions o = options;
      o.method = methods[m];
      const auto t0 = std::chrono::steady_clock::now();
      Result<st::SpacetimeFrame> f = renderer.Render(np, o);
      out.mean_ms[m] +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (!f.ok()) return f.status().WithContext(fmt::format("probe {}", k));
      SOI_ASSIGN_OR_RETURN(db[m], ScoreProbe(f->rgb, f->crop, ti.AsMat()));
      out.mean_db[m] += db[m];
      crop = f->crop;
      row.push_back(f->rgb);
    }
    out.spacetime_best += db[0] >= db[1] && db[0] >= db[2];
    out.db.push_back(db);
    if (pictures) {
      row.insert(row.begin(), ti.AsMat()(crop).clone());
      cv::Mat side;
      cv::hconcat(row, side);
      out.pictures.push_back(side);
    }
  }
  const double n = std::max<double>(1, static_cast<double>(out.db.size()));
  for (std::size_t m = 0; m < 3; ++m) {
    out.mean_db[m] /= n;
    out.mean_ms[m] /= n;
  }
  return out;
}

}  // namespace soi::eval
