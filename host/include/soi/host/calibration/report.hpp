// Results of the calibration suite as JSON and as a self-contained HTML report (inline SVG: the
// residual histogram and the cost against time). Pure functions; thread-safe.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/calibration/bundle.hpp"
#include "soi/host/calibration/intrinsics.hpp"
#include "soi/host/report/html.hpp"

namespace soi::calib {

nlohmann::json IntrinsicsToJson(const IntrinsicsResult& result);
nlohmann::json BundleToJson(const CalibrationProblem& problem, const BundleResult& result);

// A histogram of |reprojection error| (pixels) as an SVG element.
std::string ResidualHistogramSvg(const std::vector<double>& residuals_px, const std::string& title);
// Cost (log scale) against time as an SVG element, one polyline per stage name.
std::string CostHistorySvg(const std::vector<CostSample>& history, const std::string& title);

std::string IntrinsicsReportHtml(const IntrinsicsResult& result);
std::string BundleReportHtml(const BundleResult& result);

}  // namespace soi::calib
