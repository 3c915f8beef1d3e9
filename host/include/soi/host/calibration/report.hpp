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

namespace soi::calib {

nlohmann::json IntrinsicsToJson(const IntrinsicsResult& result);
nlohmann::json BundleToJson(const CalibrationProblem& problem, const BundleResult& result);

// The small SVG/HTML writer every host report uses (calibration, error model, planning,
// tracking): a histogram, line plots, escaping and a self-contained page.
// A histogram of non-negative values (non-finite ones left out) as an SVG element; `what`
// names the counted items ("corners").
std::string HistogramSvg(const std::vector<double>& values, const std::string& title,
                         const std::string& unit, const std::string& what);
struct PlotSeries {
  std::string name;
  std::string colour = "#4a7bd0";
  std::vector<double> x, y;  // y >= 0 (the axis starts at 0)
};
// Polylines of y against x on one linear axis pair.
std::string LinePlotSvg(const std::vector<PlotSeries>& series, const std::string& title,
                        const std::string& x_label, const std::string& y_label);
std::string HtmlEscape(const std::string& s);
// A complete HTML document: the title as heading, `body` as is.
std::string HtmlPage(const std::string& title, const std::string& body);

// A histogram of |reprojection error| (pixels) as an SVG element.
std::string ResidualHistogramSvg(const std::vector<double>& residuals_px, const std::string& title);
// Cost (log scale) against time as an SVG element, one polyline per stage name.
std::string CostHistorySvg(const std::vector<CostSample>& history, const std::string& title);

std::string IntrinsicsReportHtml(const IntrinsicsResult& result);
std::string BundleReportHtml(const BundleResult& result);

// Writes a file through a temporary and a rename; errors name the path.
Status WriteTextFile(const std::filesystem::path& path, const std::string& text);

}  // namespace soi::calib
