// The small SVG/HTML writer every host report uses (calibration, error model, planning,
// tracking, the demo): self-contained pages, escaping, inline SVG histograms and line plots,
// and files written through a rename. Pure functions; thread-safe.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::report {

// The size of every plot (pixels) and its margin for labels.
inline constexpr int kPlotWidth = 640, kPlotHeight = 280, kPlotMargin = 50;

std::string HtmlEscape(const std::string& s);
// A complete HTML document: the title as heading, `body` as is.
std::string HtmlPage(const std::string& title, const std::string& body);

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

// Writes a file through a temporary and a rename; errors name the path.
Status WriteTextFile(const std::filesystem::path& path, const std::string& text);

}  // namespace soi::report
