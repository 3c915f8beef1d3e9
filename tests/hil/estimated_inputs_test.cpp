// The office and the gallery's hall, end to end on what a real cart and host would have: the
// simulator renders through a typical mirror assembly and the cart knows only the mirror's nominal
// spec and a surveyed map with its blunders. A coarse calibration zigzag and `soi calibrate
// intrinsics` give the camera; the capture states it; `soi bundle` adjusts the cart's own fixes
// against the survey prior; `soi error-model --method covariance` bounds each pose. The truth
// (truth.csv, the camera truth, survey-truth.csv) only scores, against the goals of
// docs/calibration.md and docs/error-model.md: bundle poses within 1 cm and 0.2 deg RMS, every
// mis-recorded tag flagged, the bound valid in at least 99.9 % of frames with a median bound / true
// error of at most 4.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <utility>

#include "temp_path.hpp"

namespace {

namespace fs = std::filesystem;

int Shell(const std::string& cmd, const fs::path& log) {
  return std::system((cmd + " > " + log.string() + " 2>&1").c_str());
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

nlohmann::json Json(const fs::path& p) {
  return nlohmann::json::parse(Slurp(p));
}

// Calibration zigzag, calibration, capture, bundle and bound on one scene; `run_args` says where
// and how densely the capture goes.
void CalibrateBundleAndBound(const std::string& scene, const std::string& run_args,
                             int min_frames) {
  const fs::path root = soi::sim::hil::TempPath("soi_estimated_inputs_" + scene);
  fs::create_directories(root);
  const std::string capture =
      std::string(SOI_SIM_CAPTURE) + " --scene " + scene + " --size 512 --threads 2 ";
  const std::string soi = std::string(SOI_CLI) + " ";
  // Calibration: rows 0.5 m apart with the nominal spec, then the fit.
  ASSERT_EQ(Shell(capture + "--spacing 0.5 --camera-truth " + (root / "true.yaml").string() +
                      " --out " + (root / "cal").string(),
                  root / "cal.log"),
            0)
      << Slurp(root / "cal.log");
  ASSERT_EQ(Shell(soi + "calibrate intrinsics " + (root / "cal" / "dataset").string() + " --out " +
                      (root / "intrinsics").string(),
                  root / "intrinsics.log"),
            0)
      << Slurp(root / "intrinsics.log");
  ASSERT_TRUE(fs::exists(root / "intrinsics" / "camera.yaml"));
  // The capture, its live poses the cart's fixes with the calibrated camera.
  ASSERT_EQ(
      Shell(capture + run_args + " --intrinsics " + (root / "intrinsics" / "camera.yaml").string() +
                " --out " + (root / "run").string(),
            root / "run.log"),
      0)
      << Slurp(root / "run.log");
  const fs::path dataset = root / "run" / "dataset";
  ASSERT_EQ(Shell(soi + "bundle " + dataset.string() + " --covariance-frames -1 --out " +
                      (root / "bundle").string(),
                  root / "bundle.log"),
            0)
      << Slurp(root / "bundle.log");
  const fs::path bundle = root / "bundle" / "bundle.json";
  ASSERT_EQ(
      Shell(soi + "eval poses " + dataset.string() + " --truth " +
                (root / "run" / "truth.csv").string() + " --poses " + bundle.string() + " --json",
            root / "eval.json"),
      0)
      << Slurp(root / "eval.json");
  const nlohmann::json eval = Json(root / "eval.json");
  ::testing::Test::RecordProperty("bundle_position_rms_mm",
                                  std::to_string(eval["position_rms_m"].get<double>() * 1e3));
  EXPECT_LE(eval["position_rms_m"].get<double>(), 0.01);
  EXPECT_LE(eval["heading_rms_deg"].get<double>(), 0.2);
  EXPECT_GE(eval["frames"].get<int>(), min_frames);
  // Every tag the survey mis-recorded is one the bundle says disagrees with it.
  std::set<int> flagged;
  const nlohmann::json bundle_json = Json(bundle);
  for (const auto& q : bundle_json["summary"]["prior_outliers"]) flagged.insert(q["id"].get<int>());
  std::istringstream survey(Slurp(root / "run" / "survey-truth.csv"));
  std::string line;
  std::getline(survey, line);  // header
  int blunders = 0;
  while (std::getline(survey, line)) {
    std::istringstream f(line);
    std::string family, id, pos, normal, blunder;
    std::getline(f, family, ',');
    std::getline(f, id, ',');
    std::getline(f, pos, ',');
    std::getline(f, normal, ',');
    std::getline(f, blunder, ',');
    if (blunder != "1") continue;
    ++blunders;
    EXPECT_TRUE(flagged.count(std::stoi(id))) << "mis-recorded tag " << id << " not flagged";
  }
  EXPECT_GE(blunders, 1);
  EXPECT_LE(flagged.size(), static_cast<std::size_t>(blunders) + 1) << "tags flagged wrongly";
  // The error bound from the run's own covariances.
  ASSERT_EQ(Shell(soi + "error-model " + dataset.string() + " --method covariance --poses " +
                      bundle.string() + " --truth " + (root / "run" / "truth.csv").string() +
                      " --out " + (root / "em").string(),
                  root / "em.log"),
            0)
      << Slurp(root / "em.log");
  const nlohmann::json em = Json(root / "em" / "error_model.json")["summary"];
  ::testing::Test::RecordProperty("bound_over_true_median",
                                  std::to_string(em["bound_over_true_error_median"].get<double>()));
  EXPECT_GE(em["true_error_within_bound"].get<double>(), 0.999);
  EXPECT_LE(em["bound_over_true_error_median"].get<double>(), 4.0);
  if (::testing::Test::HasFailure()) {
    std::printf("the run is kept in %s\n", root.c_str());
  } else {
    fs::remove_all(root);
  }
}

TEST(EstimatedInputs, OfficeMeetsItsGoals) {
  CalibrateBundleAndBound("office", "--spacing 0.2", 140);
}

// The gallery's hall (the quick demo runs in the office; the gallery is the second scene).
TEST(EstimatedInputs, GalleryHallMeetsItsGoals) {
  CalibrateBundleAndBound("gallery", "--spacing 0.25 --region 0.4 0.4 6.6 4.6", 400);
}

}  // namespace
