// The small SVG/HTML writer every host report uses (calibration, error model, planning,
// rendering, evaluation, the demo): self-contained pages, escaping, tables, figures, inline SVG
// histograms, line plots and maps (SvgCanvas), and files written through a rename. Pure
// functions and value types; thread-safe.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::report {

// The size of every plot (pixels) and its margin for labels.
inline constexpr int kPlotWidth = 640, kPlotHeight = 280, kPlotMargin = 50;

std::string HtmlEscape(const std::string& s);
// A complete HTML document: the title as heading, `body` as is; `style` is added to the page's
// own rules (CSS, as is).
std::string HtmlPage(const std::string& title, const std::string& body,
                     const std::string& style = "");
// A table with a header row; every cell is text (escaped). Rows shorter than the header are
// padded with empty cells. `css_class` (empty: none) names the table for a page's style and its
// tests.
std::string HtmlTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows,
                      const std::string& css_class = "");
// As HtmlTable, but the body's cells are HTML put in as they are (images, links); the header is
// text.
std::string HtmlMarkupTable(const std::vector<std::string>& header,
                            const std::vector<std::vector<std::string>>& rows_html,
                            const std::string& css_class = "");
// A link to `href` (a relative path, say) whose text is `text` (escaped).
std::string HtmlLink(const std::string& href, const std::string& text);
// An image with a title (tooltip) and an optional caption, as a <figure>; `extra` is more HTML
// inside the figure before the caption (a second image beside the first).
std::string ImageFigure(const std::string& src, const std::string& title,
                        const std::string& caption = "", const std::string& extra = "");
std::string ImageTag(const std::string& src, const std::string& title);

// An SVG drawing in page coordinates, element by element; text and titles are escaped and
// numbers written as %g (six significant digits). For maps over the floor (the error-bound and
// fiducial-plan maps).
class SvgCanvas {
 public:
  // A white background and the font every map uses.
  SvgCanvas(double width, double height);
  void Circle(double cx, double cy, double r, const std::string& fill,
              const std::string& stroke = "");
  void Rect(double x, double y, double w, double h, const std::string& fill,
            const std::string& title = "");
  // width 0: the viewer's default stroke width.
  void Line(double x1, double y1, double x2, double y2, const std::string& stroke,
            double width = 0);
  // fill and anchor (start, middle, end) empty: the defaults.
  void Text(double x, double y, const std::string& text, const std::string& fill = "",
            const std::string& anchor = "");
  // A polyline through (x[i], y[i]), unfilled.
  void Polyline(const std::vector<double>& x, const std::vector<double>& y,
                const std::string& stroke, double width);
  // The document, closed.
  std::string Finish() const;

 private:
  std::string svg_;
};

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
