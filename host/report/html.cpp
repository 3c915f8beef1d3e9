#include "soi/host/report/html.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

namespace soi::report {

namespace {

constexpr int kW = kPlotWidth, kH = kPlotHeight, kMargin = kPlotMargin;

}  // namespace

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string HtmlPage(const std::string& title, const std::string& body, const std::string& style) {
  return fmt::format(
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{0}</title>\n<style>body{{font-"
      "family:sans-serif;margin:2em}}table{{border-collapse:collapse}}td,th{{border:1px solid "
      "#ccc;padding:2px 8px;text-align:right}}{2}</style></head>\n<body><h1>{0}</h1>\n{1}</body></"
      "html>\n",
      HtmlEscape(title), body, style);
}

namespace {

std::string Table(const std::vector<std::string>& header,
                  const std::vector<std::vector<std::string>>& rows, const std::string& css_class,
                  bool escape_cells) {
  std::string out =
      css_class.empty() ? "<table><tr>" : "<table class=\"" + HtmlEscape(css_class) + "\"><tr>";
  for (const std::string& h : header) out += "<th>" + HtmlEscape(h) + "</th>";
  out += "</tr>\n";
  for (const std::vector<std::string>& row : rows) {
    out += "<tr>";
    for (std::size_t k = 0; k < std::max(row.size(), header.size()); ++k) {
      const std::string cell = k < row.size() ? row[k] : std::string();
      out += "<td>" + (escape_cells ? HtmlEscape(cell) : cell) + "</td>";
    }
    out += "</tr>\n";
  }
  return out + "</table>\n";
}

}  // namespace

std::string HtmlTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows,
                      const std::string& css_class) {
  return Table(header, rows, css_class, true);
}

std::string HtmlMarkupTable(const std::vector<std::string>& header,
                            const std::vector<std::vector<std::string>>& rows_html,
                            const std::string& css_class) {
  return Table(header, rows_html, css_class, false);
}

std::string HtmlLink(const std::string& href, const std::string& text) {
  return "<a href=\"" + HtmlEscape(href) + "\">" + HtmlEscape(text) + "</a>";
}

std::string ImageTag(const std::string& src, const std::string& title) {
  return "<img src=\"" + HtmlEscape(src) + "\" title=\"" + HtmlEscape(title) + "\">";
}

std::string ImageFigure(const std::string& src, const std::string& title,
                        const std::string& caption, const std::string& extra) {
  std::string out = "<figure>" + ImageTag(src, title) + extra;
  if (!caption.empty()) out += "<figcaption>" + HtmlEscape(caption) + "</figcaption>";
  return out + "</figure>\n";
}

SvgCanvas::SvgCanvas(double width, double height)
    : svg_(fmt::format("<svg xmlns='http://www.w3.org/2000/svg' width='{:g}' height='{:g}' "
                       "font-family='sans-serif' font-size='12'>\n<rect width='100%' "
                       "height='100%' fill='white'/>\n",
                       width, height)) {}

void SvgCanvas::Circle(double cx, double cy, double r, const std::string& fill,
                       const std::string& stroke) {
  svg_ +=
      fmt::format("<circle cx='{:g}' cy='{:g}' r='{:g}' fill='{}'", cx, cy, r, HtmlEscape(fill));
  if (!stroke.empty()) svg_ += " stroke='" + HtmlEscape(stroke) + "'";
  svg_ += "/>\n";
}

void SvgCanvas::Rect(double x, double y, double w, double h, const std::string& fill,
                     const std::string& title) {
  svg_ += fmt::format("<rect x='{:g}' y='{:g}' width='{:g}' height='{:g}' fill='{}'", x, y, w, h,
                      HtmlEscape(fill));
  svg_ += title.empty() ? "/>\n" : "><title>" + HtmlEscape(title) + "</title></rect>\n";
}

void SvgCanvas::Line(double x1, double y1, double x2, double y2, const std::string& stroke,
                     double width) {
  svg_ += fmt::format("<line x1='{:g}' y1='{:g}' x2='{:g}' y2='{:g}' stroke='{}'", x1, y1, x2, y2,
                      HtmlEscape(stroke));
  svg_ += width > 0 ? fmt::format(" stroke-width='{:g}'/>\n", width) : std::string("/>\n");
}

void SvgCanvas::Text(double x, double y, const std::string& text, const std::string& fill,
                     const std::string& anchor) {
  svg_ += fmt::format("<text x='{:g}' y='{:g}'", x, y);
  if (!fill.empty()) svg_ += " fill='" + HtmlEscape(fill) + "'";
  if (!anchor.empty()) svg_ += " text-anchor='" + HtmlEscape(anchor) + "'";
  svg_ += ">" + HtmlEscape(text) + "</text>\n";
}

void SvgCanvas::Polyline(const std::vector<double>& x, const std::vector<double>& y,
                         const std::string& stroke, double width) {
  svg_ += fmt::format("<polyline fill='none' stroke='{}' stroke-width='{:g}' points='",
                      HtmlEscape(stroke), width);
  for (std::size_t i = 0; i < x.size() && i < y.size(); ++i)
    svg_ += fmt::format("{:g},{:g} ", x[i], y[i]);
  svg_ += "'/>\n";
}

std::string SvgCanvas::Finish() const {
  return svg_ + "</svg>\n";
}

std::string HistogramSvg(const std::vector<double>& r, const std::string& title,
                         const std::string& unit, const std::string& what) {
  constexpr int kBins = 40;
  std::vector<double> sorted;
  for (double v : r)
    if (std::isfinite(v)) sorted.push_back(v);
  std::sort(sorted.begin(), sorted.end());
  // The range covers the 99.5th percentile so one outlier does not flatten the plot.
  const double top =
      sorted.empty()
          ? 1.0
          : std::max(1e-9,
                     sorted[static_cast<size_t>(0.995 * static_cast<double>(sorted.size() - 1))]);
  std::vector<int> bins(kBins, 0);
  for (double v : sorted) {
    const int b = std::min(kBins - 1, static_cast<int>(v / top * kBins));
    ++bins[static_cast<size_t>(std::max(0, b))];
  }
  const int peak = std::max(1, *std::max_element(bins.begin(), bins.end()));
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\">\n<text x=\"{}\" "
      "y=\"20\" font-size=\"14\">{}</text>\n",
      kW, kH, kMargin, HtmlEscape(title));
  const double bw = static_cast<double>(kW - 2 * kMargin) / kBins;
  for (int b = 0; b < kBins; ++b) {
    const double h = static_cast<double>(kH - 2 * kMargin) * bins[static_cast<size_t>(b)] / peak;
    svg += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#4a7bd0\"/>\n",
        kMargin + b * bw, kH - kMargin - h, bw * 0.9, h);
  }
  const double median = sorted.empty() ? 0.0 : sorted[sorted.size() / 2];
  svg += fmt::format(
      "<text x=\"{}\" y=\"{}\" font-size=\"12\">0</text><text x=\"{}\" y=\"{}\" font-size=\"12\" "
      "text-anchor=\"end\">{:.3g} {}</text><text x=\"{}\" y=\"{}\" font-size=\"12\">{} {}, "
      "median {:.3g} {}, peak bin {}</text>\n</svg>\n",
      kMargin, kH - kMargin + 16, kW - kMargin, kH - kMargin + 16, top, HtmlEscape(unit), kMargin,
      kH - 12, sorted.size(), HtmlEscape(what), median, HtmlEscape(unit), peak);
  return svg;
}

std::string LinePlotSvg(const std::vector<PlotSeries>& series, const std::string& title,
                        const std::string& x_label, const std::string& y_label) {
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\">\n<text x=\"{}\" "
      "y=\"20\" font-size=\"14\">{}</text>\n",
      kW, kH, kMargin, HtmlEscape(title));
  double x0 = 1e300, x1 = -1e300, y1 = 0;
  for (const PlotSeries& s : series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (x0 > x1) return svg + "<text x=\"50\" y=\"60\">no data</text></svg>\n";
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= 0) y1 = 1;
  int k = 0;
  for (const PlotSeries& s : series) {
    std::string points;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      points +=
          fmt::format("{:.1f},{:.1f} ", kMargin + (kW - 2 * kMargin) * (s.x[i] - x0) / (x1 - x0),
                      kH - kMargin - (kH - 2 * kMargin) * std::max(0.0, s.y[i]) / y1);
    }
    svg += fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"{}\"/>\n", points, s.colour);
    svg += fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"12\" fill=\"{}\">{}</text>\n",
                       kW - kMargin - 160, 40 + 14 * k++, s.colour, HtmlEscape(s.name));
  }
  svg += fmt::format(
      "<text x=\"{}\" y=\"{}\" font-size=\"12\">{} {:.4g} .. {:.4g}; {} 0 .. "
      "{:.4g}</text>\n</svg>\n",
      kMargin, kH - 12, HtmlEscape(x_label), x0, x1, HtmlEscape(y_label), y1);
  return svg;
}

Status WriteTextFile(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return IoError("cannot write " + tmp.string() + ": " + std::strerror(errno));
    out << text;
    out.flush();
    if (!out) return IoError("writing " + tmp.string() + " failed: " + std::strerror(errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return IoError("renaming " + tmp.string() + " to " + path.string() + ": " + ec.message());
  return Status::Ok();
}

}  // namespace soi::report
