#include "soi/host/render/path_file.hpp"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace soi::render {

namespace {

// Column indices of a CSV path.
enum Column { kT, kX, kY, kYaw, kPitch, kFov, kColumns };
constexpr const char* kNames[kColumns] = {"t_s", "x", "y", "yaw_deg", "pitch_deg", "fov_deg"};
// Bounded so a hostile file cannot ask for unbounded memory.
constexpr std::size_t kMaxPoints = 10'000'000;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = line.find(',', start);
    out.push_back(Trim(line.substr(start, end == std::string_view::npos ? end : end - start)));
    if (end == std::string_view::npos) return out;
    start = end + 1;
  }
}

bool ParseNumber(std::string_view s, double* v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*v);
}

// Range checks shared by both forms; `where` names the line or node.
Status CheckPoint(const PathPoint& p, const PathPoint* previous, const std::string& where) {
  if (p.t_s && previous != nullptr && previous->t_s && *p.t_s < *previous->t_s) {
    return ParseError(where + ": field t_s: times must not decrease (" + std::to_string(*p.t_s) +
                      " after " + std::to_string(*previous->t_s) + ")");
  }
  if (p.fov_deg && !(*p.fov_deg > 0 && *p.fov_deg < 180))
    return ParseError(where + ": field fov_deg: expected a value in (0, 180)");
  if (p.pitch_deg && !(std::abs(*p.pitch_deg) < 90))
    return ParseError(where + ": field pitch_deg: expected a value in (-90, 90)");
  return Status::Ok();
}

}  // namespace

bool PathFile::timed() const {
  for (const PathPoint& p : points) {
    if (!p.t_s) return false;
  }
  return !points.empty();
}

bool PathFile::has_views() const {
  for (const PathPoint& p : points) {
    if (!p.yaw_deg) return false;
  }
  return !points.empty();
}

Result<PathFile> ParsePathCsv(std::string_view text, const std::string& source) {
  PathFile out;
  int column[kColumns];  // field index of each column, -1 when absent
  std::size_t fields = 0;
  bool have_layout = false;
  std::size_t line_no = 0;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = Trim(text.substr(start, end - start));
    start = end + 1;
    ++line_no;
    if (line.empty() || line.front() == '#') {
      if (end == text.size()) break;
      continue;
    }
    const std::string where = source + ":" + std::to_string(line_no);
    const std::vector<std::string_view> f = Split(line);
    double first = 0;
    if (!have_layout) {
      have_layout = true;
      std::fill(std::begin(column), std::end(column), -1);
      if (!ParseNumber(f[0], &first)) {
        // A header: each field a column name, x and y required.
        for (std::size_t i = 0; i < f.size(); ++i) {
          int c = 0;
          while (c < kColumns && f[i] != kNames[c]) ++c;
          if (c == kColumns) {
            return ParseError(where + ": header field " + std::to_string(i + 1) + " '" +
                              std::string(f[i]) +
                              "': expected one of t_s, x, y, yaw_deg, pitch_deg, fov_deg");
          }
          if (column[c] >= 0)
            return ParseError(where + ": header: column " + kNames[c] + " appears twice");
          column[c] = static_cast<int>(i);
        }
        if (column[kX] < 0 || column[kY] < 0)
          return ParseError(where + ": header: expected columns x and y");
        fields = f.size();
        if (end == text.size()) break;
        continue;
      }
      if (f.size() == 2) {
        column[kX] = 0;
        column[kY] = 1;
      } else if (f.size() == kColumns) {
        for (int c = 0; c < kColumns; ++c) column[c] = c;
      } else {
        return ParseError(where +
                          ": expected x,y or t_s,x,y,yaw_deg,pitch_deg,fov_deg (2 or 6 "
                          "fields, or a header naming the columns), found " +
                          std::to_string(f.size()) + " fields");
      }
      fields = f.size();
    }
    if (f.size() != fields) {
      return ParseError(where + ": expected " + std::to_string(fields) + " fields, found " +
                        std::to_string(f.size()));
    }
    double v[kColumns];
    for (int c = 0; c < kColumns; ++c) {
      if (column[c] < 0) continue;
      const std::string_view s = f[static_cast<std::size_t>(column[c])];
      if (!ParseNumber(s, &v[c])) {
        return ParseError(where + ": field " + kNames[c] + ": expected a finite number, got '" +
                          std::string(s.substr(0, 40)) + "'");
      }
    }
    PathPoint p;
    p.x = v[kX];
    p.y = v[kY];
    if (column[kT] >= 0) p.t_s = v[kT];
    if (column[kYaw] >= 0) p.yaw_deg = v[kYaw];
    if (column[kPitch] >= 0) p.pitch_deg = v[kPitch];
    if (column[kFov] >= 0) p.fov_deg = v[kFov];
    if (Status s = CheckPoint(p, out.points.empty() ? nullptr : &out.points.back(), where);
        !s.ok()) {
      return s;
    }
    if (out.points.size() >= kMaxPoints)
      return ParseError(where + ": more than " + std::to_string(kMaxPoints) + " points");
    out.points.push_back(p);
    if (end == text.size()) break;
  }
  if (out.points.empty()) return ParseError(source + ": no points (expected at least one x,y)");
  return out;
}

namespace {

// The path of a loaded document; yaml-cpp may throw on shapes it did not expect (a key that
// names no node, say): the caller turns that into a parse error too.
Result<PathFile> PathFromYaml(const YAML::Node& root, const std::string& source) {
  if (!root.IsMap()) {
    return ParseError(source +
                      ": expected a map {format_version: 1, points} or a walk_path section");
  }
  PathFile out;
  YAML::Node pts;
  std::string node;
  if (root["walk_path"]) {
    const YAML::Node wp = root["walk_path"];
    if (!wp.IsMap()) return ParseError(source + ": walk_path: expected a map {speed, points}");
    if (wp["speed"]) {
      double speed = 0;
      try {
        speed = wp["speed"].as<double>();
      } catch (const YAML::Exception&) {
        return ParseError(source + ": walk_path.speed: expected a number");
      }
      if (!(speed > 0) || !std::isfinite(speed))
        return ParseError(source + ": walk_path.speed: expected a positive number");
      out.speed_m_s = speed;
    }
    pts = wp["points"];
    node = "walk_path.points";
  } else {
    int version = 0;
    try {
      version = root["format_version"] ? root["format_version"].as<int>() : 0;
    } catch (const YAML::Exception&) {
      version = -1;
    }
    if (version != 1) return ParseError(source + ": format_version: expected 1");
    pts = root["points"];
    node = "points";
  }
  if (!pts || !pts.IsSequence() || pts.size() == 0)
    return ParseError(source + ": " + node + ": expected a list of [x, y]");
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::string where = source + ": " + node + "[" + std::to_string(i) + "]";
    const YAML::Node p = pts[i];
    if (!p.IsSequence() || p.size() != 2) return ParseError(where + ": expected [x, y]");
    PathPoint q;
    try {
      q.x = p[0].as<double>();
      q.y = p[1].as<double>();
    } catch (const YAML::Exception&) {
      return ParseError(where + ": expected two numbers");
    }
    if (!std::isfinite(q.x) || !std::isfinite(q.y))
      return ParseError(where + ": expected finite numbers");
    out.points.push_back(q);
  }
  return out;
}

}  // namespace

Result<PathFile> ParsePathYaml(std::string_view text, const std::string& source) {
  try {
    return PathFromYaml(YAML::Load(std::string(text)), source);
  } catch (const YAML::Exception& e) {
    return ParseError(source + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

Result<PathFile> ReadPathFile(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext != ".csv" && ext != ".yaml" && ext != ".yml")
    return Unsupported("path file " + path.string() + ": expected a .csv, .yaml or .yml file");
  std::ifstream f(path, std::ios::binary);
  if (!f) return NotFound("path file " + path.string() + ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  if (ext == ".csv") return ParsePathCsv(ss.str(), path.string());
  return ParsePathYaml(ss.str(), path.string());
}

Status WritePathCsv(const std::filesystem::path& path, const std::vector<PathPoint>& points) {
  std::ofstream f(path, std::ios::trunc);
  if (!f) return IoError("cannot write " + path.string());
  f.precision(9);
  f << "t_s,x,y,yaw_deg,pitch_deg,fov_deg\n";
  for (const PathPoint& p : points) {
    f << p.t_s.value_or(0) << ',' << p.x << ',' << p.y << ',' << p.yaw_deg.value_or(0) << ','
      << p.pitch_deg.value_or(0) << ',' << p.fov_deg.value_or(60) << '\n';
  }
  f.close();
  if (!f) return IoError("writing " + path.string() + " failed");
  return Status::Ok();
}

}  // namespace soi::render
