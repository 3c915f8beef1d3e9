// Path files: the one format `soi render --path` and `soi walk --path` read and `soi walk
// --record` writes (docs/reconstruction.md, "Path files"). A path is a list of points on the
// capture plane, each optionally with a time and a view (heading, pitch, field of view):
//   CSV  a header naming the columns (x and y required; t_s, yaw_deg, pitch_deg, fov_deg
//        optional, any order), then one point per line; without a header, two columns are x,y
//        and six are t_s,x,y,yaw_deg,pitch_deg,fov_deg (what --record writes). `#` lines and
//        blank lines are skipped.
//   YAML {format_version: 1, points: [[x, y], ...]}, or a document with a scene-format
//        `walk_path: {speed, points}` section (a whole scene file included).
// Plain functions over values; thread-safe.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::render {

struct PathPoint {
  double x = 0, y = 0;
  std::optional<double> t_s;        // seconds from the start, non-decreasing along the path
  std::optional<double> yaw_deg;    // heading, counter-clockwise from +x
  std::optional<double> pitch_deg;  // (-90, 90), up positive
  std::optional<double> fov_deg;    // horizontal field of view, (0, 180)
};

struct PathFile {
  std::vector<PathPoint> points;
  std::optional<double> speed_m_s;  // a walk_path's walking speed, when it gives one
  // Every point has a time (a recorded walk).
  bool timed() const;
  // Every point has a heading.
  bool has_views() const;
};

// `source` names the text in messages, which give the line (CSV) or the node (YAML) and the
// field. ParseError for a malformed file; at least one point on success.
Result<PathFile> ParsePathCsv(std::string_view text, const std::string& source);
Result<PathFile> ParsePathYaml(std::string_view text, const std::string& source);
// By extension: .csv, .yaml / .yml (NotFound when it cannot be opened, Unsupported otherwise).
Result<PathFile> ReadPathFile(const std::filesystem::path& path);
// CSV with the header t_s,x,y,yaw_deg,pitch_deg,fov_deg; missing values are written as 0 (time,
// heading, pitch) or 60 (field of view).
Status WritePathCsv(const std::filesystem::path& path, const std::vector<PathPoint>& points);

}  // namespace soi::render
