// Scoring a spacetime capture's estimates against the simulator's truth (docs/spacetime.md):
// evaluation only, never an input of host/spacetime. Reads DIR/truth/truth.json (written by
// soi-sim multi-video).
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/spacetime/capture.hpp"
#include "soi/host/spacetime/colour.hpp"
#include "soi/host/spacetime/sync.hpp"

namespace soi::eval {

struct SpacetimeTruthCamera {
  std::string name;
  double offset_to_reference_s = 0;
  std::array<double, 3> gain{1, 1, 1}, offset{0, 0, 0};  // camera value = gain * ref + 255 offset
  double audio_delay_s = 0;
};

struct SpacetimeProbe {
  std::filesystem::path image;
  std::vector<std::string> cameras;
  std::vector<double> weights;
  double time_reference_s = 0;
};

struct SpacetimeTruth {
  std::vector<SpacetimeTruthCamera> cameras;
  std::vector<SpacetimeProbe> probes;
  double fps = 0;
};

Result<SpacetimeTruth> LoadSpacetimeTruth(const std::filesystem::path& capture_dir);

struct OffsetScore {
  double rms_s = 0, max_s = 0;
  std::vector<double> errors_s;  // per camera, estimate - truth
  int within_3_sigma = 0;        // cameras whose error is inside 3 x their stated sigma
};
OffsetScore ScoreOffsets(const spacetime::SyncResult& sync, const SpacetimeTruth& truth);

// The estimated correction against the true one (the inverse of the simulated gain and offset),
// as the mean |difference| in 8-bit levels over v = 32 .. 224; and the same for no correction.
struct ColourScore {
  double error_levels = 0, uncorrected_levels = 0;
};
ColourScore ScoreColours(const spacetime::ColourCorrection& cc, const SpacetimeTruth& truth);

// PSNR (dB) of a rendered crop against the same crop of the truth image.
Result<double> ScoreProbe(const cv::Mat& rendered, const cv::Rect& crop, const cv::Mat& truth_rgb);

// Every probe of the truth rendered by the three methods (spacetime tetrahedra, nearest frame,
// cross-fade: the order of spacetime::Method) and scored; with `pictures`, each probe's truth |
// spacetime | nearest | cross-fade side by side.
struct ProbeScores {
  std::vector<std::array<double, 3>> db;  // per probe
  std::array<double, 3> mean_db{0, 0, 0}, mean_ms{0, 0, 0};
  int spacetime_best = 0;  // probes where spacetime tetrahedra scored highest
  std::vector<cv::Mat> pictures;
};
Result<ProbeScores> ScoreSpacetimeProbes(const spacetime::SpacetimeCapture& capture,
                                         const SpacetimeTruth& truth,
                                         const spacetime::SpacetimeRenderOptions& options,
                                         bool pictures);

}  // namespace soi::eval
