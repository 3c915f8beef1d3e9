// Plan files: JSON for the console and for resume, with a hash of what the cart drives.
#include "soi/cart/motion/plan_io.hpp"

#include <fmt/format.h>

#include <bit>
#include <cstring>

#include "json_fields.hpp"
#include "soi/common/core/atomic_file.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"

namespace soi::cart::motion {
namespace {

using namespace json_fields;  // NOLINT(google-build-using-namespace)

// FNV-1a, 64 bits: stable across builds and machines (std::hash is not).
struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void Bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  }
  void Double(double v) {
    if (v == 0) v = 0;  // -0 and +0 hash alike
    const auto bits = std::bit_cast<std::uint64_t>(v);
    Bytes(&bits, sizeof bits);
  }
  void Int(std::int64_t v) { Bytes(&v, sizeof v); }
  void Point(const Vec2d& p) {
    Double(p.x());
    Double(p.y());
  }
};

Json Ring(const Polygon2& ring) {
  Json out = Json::array();
  for (const Vec2d& p : ring) out.push_back(PointJson(p));
  return out;
}

Polygon2 ReadRing(const Json& v, const std::string& path) {
  if (!v.is_array()) throw FieldError(path + ": expected an array of points");
  Polygon2 ring;
  for (std::size_t i = 0; i < v.size(); ++i)
    ring.push_back(Point(v[i], fmt::format("{}[{}]", path, i)));
  if (ring.size() < 3) throw FieldError(path + ": a ring needs at least 3 points");
  return ring;
}

}  // namespace

std::uint64_t PlanHash(const coverage::ZigzagPlan& plan) {
  Fnv f;
  f.Double(plan.options.row_spacing);
  f.Double(plan.row_angle);
  for (const coverage::RegionPolygon& rp : plan.region) {
    f.Int(static_cast<std::int64_t>(rp.outer.size()));
    for (const Vec2d& p : rp.outer) f.Point(p);
    for (const Polygon2& h : rp.holes) {
      f.Int(static_cast<std::int64_t>(h.size()));
      for (const Vec2d& p : h) f.Point(p);
    }
  }
  for (const coverage::DenseArea& a : plan.options.dense_areas) {
    f.Double(a.row_spacing);
    f.Int(static_cast<std::int64_t>(a.area.size()));
    for (const Vec2d& p : a.area) f.Point(p);
  }
  f.Int(static_cast<std::int64_t>(plan.rows.size()));
  for (const coverage::ZigzagRow& r : plan.rows) {
    f.Point(r.start);
    f.Point(r.end);
    f.Int(r.cell);
    f.Int(r.dense_area);
  }
  for (const auto& t : plan.transitions) {
    f.Int(static_cast<std::int64_t>(t.size()));
    for (const Vec2d& p : t) f.Point(p);
  }
  return f.h;
}

std::string PlanHashHex(const coverage::ZigzagPlan& plan) {
  return fmt::format("{:016x}", PlanHash(plan));
}

std::string PlanToJson(const coverage::ZigzagPlan& plan) {
  const coverage::ZigzagOptions& o = plan.options;
  Json j;
  j["format_version"] = kZigzagPlanFormatVersion;
  j["kind"] = "soi.zigzag_plan";
  j["hash"] = PlanHashHex(plan);
  Json opt = {{"row_spacing", o.row_spacing},
              {"wall_margin", o.wall_margin},
              {"angle_candidates", o.angle_candidates},
              {"speed", o.speed},
              {"transit_speed", o.transit_speed},
              {"max_accel", o.max_accel},
              {"turn_rate", o.turn_rate},
              {"turn_accel", o.turn_accel},
              {"coverage_radius", o.coverage_radius}};
  if (o.row_angle) opt["row_angle"] = *o.row_angle;
  if (!o.dense_areas.empty()) {
    Json dense = Json::array();
    for (const coverage::DenseArea& a : o.dense_areas)
      dense.push_back({{"name", a.name}, {"area", Ring(a.area)}, {"row_spacing", a.row_spacing}});
    opt["dense_areas"] = dense;
  }
  j["options"] = opt;
  j["row_angle"] = plan.row_angle;
  Json region = Json::array();
  for (const coverage::RegionPolygon& rp : plan.region) {
    Json holes = Json::array();
    for (const Polygon2& h : rp.holes) holes.push_back(Ring(h));
    region.push_back({{"outer", Ring(rp.outer)}, {"holes", holes}});
  }
  j["region"] = region;
  Json cells = Json::array();
  for (const coverage::ZigzagCell& c : plan.cells) {
    cells.push_back({{"first_row", c.first_row}, {"row_count", c.row_count}, {"area", c.area}});
  }
  j["cells"] = cells;
  Json rows = Json::array();
  for (const coverage::ZigzagRow& r : plan.rows) {
    Json row = {{"start", PointJson(r.start)}, {"end", PointJson(r.end)}, {"cell", r.cell}};
    if (r.dense_area >= 0) row["dense_area"] = r.dense_area;
    rows.push_back(std::move(row));
  }
  j["rows"] = rows;
  Json transitions = Json::array();
  for (const auto& t : plan.transitions) {
    Json path = Json::array();
    for (const Vec2d& p : t) path.push_back(PointJson(p));
    transitions.push_back(path);
  }
  j["transitions"] = transitions;
  const coverage::ZigzagStats& s = plan.stats;
  j["stats"] = {{"input_area", s.input_area},
                {"planned_area", s.planned_area},
                {"unreachable_area", s.unreachable_area},
                {"covered_fraction", s.covered_fraction},
                {"covered_fraction_of_input", s.covered_fraction_of_input},
                {"row_length", s.row_length},
                {"transition_length", s.transition_length},
                {"path_length", s.path_length},
                {"turn_angle", s.turn_angle},
                {"duration_s", s.duration_s},
                {"rows", s.rows},
                {"cells", s.cells},
                {"dense_rows", s.dense_rows}};
  return j.dump(1);
}

Result<coverage::ZigzagPlan> PlanFromJson(std::string_view text, const std::string& name) {
  Json j = Json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    // Parse again with exceptions only to learn the byte of the error.
    try {
      const Json again = Json::parse(text.begin(), text.end());
      (void)again;
    } catch (const nlohmann::json::parse_error& e) {
      return ParseError(fmt::format("{}: not JSON at byte {}: {}", name, e.byte, e.what()));
    }
    return ParseError(name + ": not JSON");
  }
  try {
    const long long version = Integer(j, "", "format_version", 0, 1 << 30);
    if (version != kZigzagPlanFormatVersion) {
      return Unsupported(
          fmt::format("{}: plan format_version {} is not supported (this build reads {})", name,
                      version, kZigzagPlanFormatVersion));
    }
    if (String(j, "", "kind") != "soi.zigzag_plan") {
      throw FieldError("kind: expected \"soi.zigzag_plan\"");
    }
    coverage::ZigzagPlan plan;
    const Json& o = Get(j, "", "options");
    coverage::ZigzagOptions& opt = plan.options;
    opt.row_spacing = Number(o, "options", "row_spacing");
    opt.wall_margin = Number(o, "options", "wall_margin");
    opt.angle_candidates = static_cast<int>(Integer(o, "options", "angle_candidates", 1, 360));
    opt.speed = Number(o, "options", "speed");
    opt.transit_speed = Number(o, "options", "transit_speed");
    opt.max_accel = Number(o, "options", "max_accel");
    opt.turn_rate = Number(o, "options", "turn_rate");
    opt.turn_accel = Number(o, "options", "turn_accel");
    opt.coverage_radius = Number(o, "options", "coverage_radius");
    if (o.contains("row_angle")) opt.row_angle = Number(o, "options", "row_angle");
    if (o.contains("dense_areas")) {
      const Json& dense = Array(o, "options", "dense_areas");
      for (std::size_t i = 0; i < dense.size(); ++i) {
        const std::string path = fmt::format("options.dense_areas[{}]", i);
        coverage::DenseArea a;
        a.name = String(dense[i], path, "name");
        a.area = ReadRing(Get(dense[i], path, "area"), path + ".area");
        a.row_spacing = Number(dense[i], path, "row_spacing");
        opt.dense_areas.push_back(std::move(a));
      }
    }
    if (Status st = opt.Validate(); !st.ok()) throw FieldError("options: " + st.message());
    plan.row_angle = Number(j, "", "row_angle");
    const Json& region = Array(j, "", "region");
    for (std::size_t i = 0; i < region.size(); ++i) {
      const std::string path = fmt::format("region[{}]", i);
      coverage::RegionPolygon rp;
      rp.outer = ReadRing(Get(region[i], path, "outer"), path + ".outer");
      const Json& holes = Array(region[i], path, "holes");
      for (std::size_t h = 0; h < holes.size(); ++h) {
        rp.holes.push_back(ReadRing(holes[h], fmt::format("{}.holes[{}]", path, h)));
      }
      plan.region.push_back(std::move(rp));
    }
    const Json& cells = Array(j, "", "cells");
    const Json& rows = Array(j, "", "rows");
    const auto nrows = static_cast<long long>(rows.size());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const std::string path = fmt::format("cells[{}]", i);
      coverage::ZigzagCell c;
      c.first_row = static_cast<int>(Integer(cells[i], path, "first_row", 0, nrows));
      c.row_count = static_cast<int>(Integer(cells[i], path, "row_count", 0, nrows - c.first_row));
      c.area = Number(cells[i], path, "area");
      plan.cells.push_back(c);
    }
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const std::string path = fmt::format("rows[{}]", i);
      coverage::ZigzagRow r;
      r.start = Point(Get(rows[i], path, "start"), path + ".start");
      r.end = Point(Get(rows[i], path, "end"), path + ".end");
      r.cell = static_cast<int>(
          Integer(rows[i], path, "cell", 0,
                  std::max<long long>(0, static_cast<long long>(cells.size()) - 1)));
      if (rows[i].contains("dense_area")) {
        r.dense_area = static_cast<int>(Integer(
            rows[i], path, "dense_area", 0, static_cast<long long>(opt.dense_areas.size()) - 1));
      }
      plan.rows.push_back(r);
    }
    const Json& transitions = Array(j, "", "transitions");
    if (!plan.rows.empty() && transitions.size() != plan.rows.size() - 1) {
      throw FieldError(fmt::format("transitions: expected {} (one between each two rows), got {}",
                                   plan.rows.size() - 1, transitions.size()));
    }
    for (std::size_t i = 0; i < transitions.size(); ++i) {
      const std::string path = fmt::format("transitions[{}]", i);
      if (!transitions[i].is_array() || transitions[i].size() < 2) {
        throw FieldError(path + ": expected a path of at least 2 points");
      }
      std::vector<Vec2d> t;
      for (std::size_t k = 0; k < transitions[i].size(); ++k) {
        t.push_back(Point(transitions[i][k], fmt::format("{}[{}]", path, k)));
      }
      plan.transitions.push_back(std::move(t));
    }
    const Json& s = Get(j, "", "stats");
    coverage::ZigzagStats& st = plan.stats;
    st.input_area = Number(s, "stats", "input_area");
    st.planned_area = Number(s, "stats", "planned_area");
    st.unreachable_area = Number(s, "stats", "unreachable_area");
    st.covered_fraction = Number(s, "stats", "covered_fraction");
    st.covered_fraction_of_input = Number(s, "stats", "covered_fraction_of_input");
    st.row_length = Number(s, "stats", "row_length");
    st.transition_length = Number(s, "stats", "transition_length");
    st.path_length = Number(s, "stats", "path_length");
    st.turn_angle = Number(s, "stats", "turn_angle");
    st.duration_s = Number(s, "stats", "duration_s");
    st.rows = static_cast<int>(Integer(s, "stats", "rows", 0, nrows));
    st.cells =
        static_cast<int>(Integer(s, "stats", "cells", 0, static_cast<long long>(cells.size())));
    if (s.contains("dense_rows"))
      st.dense_rows = static_cast<int>(Integer(s, "stats", "dense_rows", 0, nrows));
    const std::string hash = String(j, "", "hash");
    if (hash != PlanHashHex(plan)) {
      return Corrupt(
          fmt::format("{}: the plan's content does not match its hash (stored {}, computed {}): "
                      "the file was edited or damaged",
                      name, hash, PlanHashHex(plan)));
    }
    return plan;
  } catch (const FieldError& e) {
    return ParseError(fmt::format("{}: {}", name, e.what()));
  } catch (const nlohmann::json::exception& e) {
    return ParseError(fmt::format("{}: {}", name, e.what()));
  }
}

Status SavePlan(const std::filesystem::path& path, const coverage::ZigzagPlan& plan) {
  return WriteFileAtomically(path, PlanToJson(plan));
}

Result<coverage::ZigzagPlan> LoadPlan(const std::filesystem::path& path) {
  SOI_ASSIGN_OR_RETURN(std::string text, ReadWholeFile(path));
  return PlanFromJson(text, path.string());
}

}  // namespace soi::cart::motion
