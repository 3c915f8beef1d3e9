#include "soi/common/coverage/zigzag_planner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace soi::coverage {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTiny = 1e-9;  // metres: event heights closer than this are one event

// Rows run along local +x: p_local = R(-angle) (p - origin).
struct Frame {
  Vec2d origin{0, 0};
  double angle = 0;
  Vec2d ToLocal(const Vec2d& p) const {
    const double c = std::cos(angle), s = std::sin(angle);
    const Vec2d d = p - origin;
    return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
  }
  Vec2d ToWorld(const Vec2d& q) const {
    const double c = std::cos(angle), s = std::sin(angle);
    return origin + Vec2d(c * q.x() - s * q.y(), s * q.x() + c * q.y());
  }
};

struct LocalEdge {
  Vec2d lo, hi;  // lo.y < hi.y
  double XAt(double y) const {
    const double t = (y - lo.y()) / (hi.y() - lo.y());
    return lo.x() + t * (hi.x() - lo.x());
  }
};

struct Trapezoid {
  int left = 0, right = 0;  // edge indices
  double y0 = 0, y1 = 0;
  std::vector<int> up, down;
  int cell = -1;
};

struct Decomposition {
  std::vector<LocalEdge> edges;
  std::vector<Trapezoid> traps;
  std::vector<std::vector<int>> cells;  // trapezoid indices, bottom to top

  double Xl(const Trapezoid& t, double y) const { return edges[t.left].XAt(y); }
  double Xr(const Trapezoid& t, double y) const { return edges[t.right].XAt(y); }
};

std::vector<Polygon2> LocalRings(const WalkableRegion& region, const Frame& f) {
  std::vector<Polygon2> rings;
  for (const RegionPolygon& rp : region.polygons()) {
    for (const Polygon2* ring : [&] {
           std::vector<const Polygon2*> v{&rp.outer};
           for (const Polygon2& h : rp.holes) v.push_back(&h);
           return v;
         }()) {
      Polygon2 local;
      for (const Vec2d& p : *ring) local.push_back(f.ToLocal(p));
      rings.push_back(std::move(local));
    }
  }
  return rings;
}

// Trapezoids between consecutive vertex heights, joined one-to-one into cells.
Decomposition Decompose(const std::vector<Polygon2>& rings) {
  Decomposition d;
  std::vector<double> ys;
  for (const Polygon2& ring : rings) {
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Vec2d& a = ring[i];
      const Vec2d& b = ring[(i + 1) % ring.size()];
      ys.push_back(a.y());
      if (std::abs(a.y() - b.y()) <= 1e-12) continue;  // horizontal edges bound no slab
      d.edges.push_back(a.y() < b.y() ? LocalEdge{a, b} : LocalEdge{b, a});
    }
  }
  std::sort(ys.begin(), ys.end());
  std::vector<double> events;
  for (double y : ys) {
    if (events.empty() || y - events.back() > kTiny) events.push_back(y);
  }
  std::vector<int> previous;  // trapezoids of the slab below
  for (std::size_t j = 0; j + 1 < events.size(); ++j) {
    const double y0 = events[j], y1 = events[j + 1], ym = 0.5 * (y0 + y1);
    std::vector<std::pair<double, int>> hits;
    for (std::size_t e = 0; e < d.edges.size(); ++e) {
      const LocalEdge& edge = d.edges[e];
      if (edge.lo.y() < ym && edge.hi.y() > ym)
        hits.emplace_back(edge.XAt(ym), static_cast<int>(e));
    }
    std::sort(hits.begin(), hits.end());
    std::vector<int> current;
    for (std::size_t k = 0; k + 1 < hits.size(); k += 2) {
      Trapezoid t;
      t.left = hits[k].second;
      t.right = hits[k + 1].second;
      t.y0 = y0;
      t.y1 = y1;
      current.push_back(static_cast<int>(d.traps.size()));
      d.traps.push_back(t);
    }
    for (int u : current) {
      Trapezoid& up = d.traps[u];
      const double ul = d.Xl(up, y0), ur = d.Xr(up, y0);
      for (int l : previous) {
        Trapezoid& lo = d.traps[l];
        if (std::abs(lo.y1 - y0) > kTiny) continue;
        const double ll = d.Xl(lo, y0), lr = d.Xr(lo, y0);
        if (std::min(ur, lr) - std::max(ul, ll) > kTiny) {
          up.down.push_back(l);
          lo.up.push_back(u);
        }
      }
    }
    previous = std::move(current);
  }
  for (std::size_t i = 0; i < d.traps.size(); ++i) {
    Trapezoid& t = d.traps[i];
    if (t.down.size() == 1 && d.traps[t.down[0]].up.size() == 1) {
      t.cell = d.traps[t.down[0]].cell;
    } else {
      t.cell = static_cast<int>(d.cells.size());
      d.cells.emplace_back();
    }
    d.cells[t.cell].push_back(static_cast<int>(i));
  }
  return d;
}

struct LocalRow {
  double y = 0, x0 = 0, x1 = 0;
};

int RowCount(double height, double spacing) {
  return std::max(1, static_cast<int>(std::ceil(height / spacing - 1e-9)));
}

// Rows of one cell, bottom to top, centred in the cell's height.
std::vector<LocalRow> CellRows(const Decomposition& d, const std::vector<int>& cell,
                               double spacing) {
  const double y0 = d.traps[cell.front()].y0, y1 = d.traps[cell.back()].y1;
  const int n = RowCount(y1 - y0, spacing);
  const double offset = 0.5 * ((y1 - y0) - (n - 1) * spacing);
  std::vector<LocalRow> rows;
  std::size_t k = 0;
  for (int i = 0; i < n; ++i) {
    const double y = std::clamp(y0 + offset + i * spacing, y0, y1);
    while (k + 1 < cell.size() && d.traps[cell[k]].y1 < y) ++k;
    const Trapezoid& t = d.traps[cell[k]];
    double xl = d.Xl(t, y), xr = d.Xr(t, y);
    // On the line between two trapezoids, keep what both allow.
    if (k + 1 < cell.size() && std::abs(t.y1 - y) <= kTiny) {
      const Trapezoid& t2 = d.traps[cell[k + 1]];
      xl = std::max(xl, d.Xl(t2, y));
      xr = std::min(xr, d.Xr(t2, y));
    }
    if (xr < xl) xl = xr = 0.5 * (xl + xr);
    // A hair inside, so row ends are not decided by rounding on the boundary.
    const double inset = std::min(1e-7, 0.5 * (xr - xl));
    rows.push_back({y, xl + inset, xr - inset});
  }
  return rows;
}

double CellArea(const Decomposition& d, const std::vector<int>& cell) {
  double a = 0;
  for (int i : cell) {
    const Trapezoid& t = d.traps[i];
    a += 0.5 * ((d.Xr(t, t.y0) - d.Xl(t, t.y0)) + (d.Xr(t, t.y1) - d.Xl(t, t.y1))) * (t.y1 - t.y0);
  }
  return a;
}

double PlanCost(const Decomposition& d, double spacing) {
  double cost = 0;
  for (const auto& cell : d.cells) {
    cost += RowCount(d.traps[cell.back()].y1 - d.traps[cell.front()].y0, spacing);
    cost += 3;  // a cell change costs a longer transition
  }
  return cost;
}

// Time to cover `dist` from rest to rest with a trapezoidal profile.
double TrapezoidTime(double dist, double vmax, double amax) {
  if (dist <= 0) return 0;
  if (dist >= vmax * vmax / amax) return dist / vmax + vmax / amax;
  return 2 * std::sqrt(dist / amax);
}

double Heading(const Vec2d& a, const Vec2d& b) {
  return std::atan2(b.y() - a.y(), b.x() - a.x());
}

void FillStats(ZigzagPlan& plan, double input_area, double planned_area, double unreachable,
               const WalkableRegion& piece, const WalkableRegion& input) {
  const ZigzagOptions& o = plan.options;
  ZigzagStats& s = plan.stats;
  s.input_area = input_area;
  s.planned_area = planned_area;
  s.unreachable_area = unreachable;
  s.rows = static_cast<int>(plan.rows.size());
  s.cells = static_cast<int>(plan.cells.size());
  s.dense_rows = static_cast<int>(std::count_if(
      plan.rows.begin(), plan.rows.end(), [](const ZigzagRow& r) { return r.dense_area >= 0; }));
  const double radius = o.coverage_radius > 0 ? o.coverage_radius : 0.5 * o.row_spacing;
  s.covered_fraction = CoveredFraction(piece, plan.rows, radius);
  s.covered_fraction_of_input = CoveredFraction(input, plan.rows, radius);
  // Walk the whole path as straight pieces, turning in place between them.
  std::vector<std::pair<Vec2d, Vec2d>> pieces;
  std::vector<bool> is_row;
  for (std::size_t i = 0; i < plan.rows.size(); ++i) {
    pieces.emplace_back(plan.rows[i].start, plan.rows[i].end);
    is_row.push_back(true);
    if (i < plan.transitions.size()) {
      const auto& t = plan.transitions[i];
      for (std::size_t k = 0; k + 1 < t.size(); ++k) {
        pieces.emplace_back(t[k], t[k + 1]);
        is_row.push_back(false);
      }
    }
  }
  std::optional<double> heading;
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    const double len = (pieces[i].second - pieces[i].first).norm();
    if (len <= 1e-9) continue;
    (is_row[i] ? s.row_length : s.transition_length) += len;
    s.duration_s += TrapezoidTime(len, is_row[i] ? o.speed : o.transit_speed, o.max_accel);
    const double h = Heading(pieces[i].first, pieces[i].second);
    if (heading) {
      const double turn = std::abs(geom::WrapAngle(h - *heading));
      s.turn_angle += turn;
      s.duration_s += TrapezoidTime(turn, o.turn_rate, o.turn_accel);
    }
    heading = h;
  }
  s.path_length = s.row_length + s.transition_length;
}

// Greedy tour over the cells of `dec`, rows `spacing` apart, appended to `plan`: enter each
// cell at the corner nearest to where the cart is (`at`, when `have_at`; a plain pair: GCC 12
// misreads an optional<Vec2d> here), or without one at the lowest cell's bottom-left corner.
void AppendCells(const Decomposition& dec, const Frame& frame, double spacing, int dense_area,
                 bool& have_at, Vec2d& at, ZigzagPlan* out) {
  ZigzagPlan& plan = *out;
  std::vector<std::vector<LocalRow>> cell_rows;
  for (const auto& cell : dec.cells) cell_rows.push_back(CellRows(dec, cell, spacing));
  std::vector<bool> done(dec.cells.size(), false);
  for (std::size_t visited = 0; visited < dec.cells.size(); ++visited) {
    int best_cell = -1;
    bool best_top = false, best_left = true;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < dec.cells.size(); ++c) {
      if (done[c]) continue;
      const auto& rows = cell_rows[c];
      for (int top = 0; top < 2; ++top) {
        const LocalRow& r = top ? rows.back() : rows.front();
        for (int left = 0; left < 2; ++left) {
          const Vec2d entry = frame.ToWorld({left ? r.x0 : r.x1, r.y});
          // Without a start, begin at the lowest cell's bottom-left corner.
          if (!have_at && (top || !left)) continue;
          const double dd = have_at ? (entry - at).norm() : r.y * 1e3 + r.x0;
          if (dd < best_d) {
            best_d = dd;
            best_cell = static_cast<int>(c);
            best_top = top;
            best_left = left;
          }
        }
      }
    }
    done[best_cell] = true;
    auto rows = cell_rows[best_cell];
    if (best_top) std::reverse(rows.begin(), rows.end());
    ZigzagCell cell;
    cell.first_row = static_cast<int>(plan.rows.size());
    cell.row_count = static_cast<int>(rows.size());
    cell.area = CellArea(dec, dec.cells[best_cell]);
    bool left_to_right = best_left;
    for (const LocalRow& r : rows) {
      ZigzagRow row;
      row.start = frame.ToWorld({left_to_right ? r.x0 : r.x1, r.y});
      row.end = frame.ToWorld({left_to_right ? r.x1 : r.x0, r.y});
      row.cell = static_cast<int>(plan.cells.size());
      row.dense_area = dense_area;
      plan.rows.push_back(row);
      left_to_right = !left_to_right;
    }
    plan.cells.push_back(cell);
    at = plan.rows.back().end;
    have_at = true;
  }
}

}  // namespace

Status ZigzagOptions::Validate() const {
  auto bad = [](const char* field, double v, const char* want) {
    return InvalidArgument(fmt::format("zigzag options: {} = {} but must be {}", field, v, want));
  };
  if (!(row_spacing > 0.001 && row_spacing <= 5)) {
    return bad("row_spacing", row_spacing, "in (0.001, 5] metres");
  }
  if (!(wall_margin >= 0 && wall_margin <= 10))
    return bad("wall_margin", wall_margin, "in [0, 10] metres");
  if (row_angle && !std::isfinite(*row_angle))
    return bad("row_angle", *row_angle, "finite (radians)");
  if (angle_candidates < 1 || angle_candidates > 360) {
    return bad("angle_candidates", angle_candidates, "in [1, 360]");
  }
  if (!(speed > 0 && speed <= 3)) return bad("speed", speed, "in (0, 3] m/s");
  if (!(transit_speed > 0 && transit_speed <= 3)) {
    return bad("transit_speed", transit_speed, "in (0, 3] m/s");
  }
  if (!(max_accel > 0 && max_accel <= 10)) return bad("max_accel", max_accel, "in (0, 10] m/s^2");
  if (!(turn_rate > 0 && turn_rate <= 10)) return bad("turn_rate", turn_rate, "in (0, 10] rad/s");
  if (!(turn_accel > 0 && turn_accel <= 50))
    return bad("turn_accel", turn_accel, "in (0, 50] rad/s^2");
  if (!(coverage_radius >= 0 && coverage_radius <= 10)) {
    return bad("coverage_radius", coverage_radius, "in [0, 10] metres (0: half the spacing)");
  }
  for (std::size_t i = 0; i < dense_areas.size(); ++i) {
    const DenseArea& a = dense_areas[i];
    const std::string field = fmt::format("dense_areas[{}] ('{}')", i, a.name);
    if (!(a.row_spacing > 0.001 && a.row_spacing <= 5))
      return bad((field + ".row_spacing").c_str(), a.row_spacing, "in (0.001, 5] metres");
    if (a.area.size() < 3) {
      return InvalidArgument(fmt::format(
          "zigzag options: {}.area has {} points, at least 3 expected", field, a.area.size()));
    }
    for (const Vec2d& p : a.area) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y()))
        return InvalidArgument("zigzag options: " + field + ".area has a point that is not finite");
    }
  }
  return Status::Ok();
}

Result<ZigzagPlan> ZigzagPlanner::Plan(const WalkableRegion& region,
                                       std::optional<Vec2d> start) const {
  SOI_RETURN_IF_ERROR(options_.Validate());
  if (start && !(std::isfinite(start->x()) && std::isfinite(start->y()))) {
    return InvalidArgument("zigzag plan: the start point is not finite");
  }
  if (region.empty()) return InvalidArgument("zigzag plan: the walkable region is empty");
  SOI_ASSIGN_OR_RETURN(WalkableRegion planned, ShrinkRegion(region, options_.wall_margin));
  if (planned.empty()) {
    return InvalidArgument(fmt::format(
        "zigzag plan: nothing of the walkable region ({:.3f} m^2) is farther than the wall margin "
        "({} m) from its boundary",
        region.Area(), options_.wall_margin));
  }
  // The piece to cover: the one holding (or nearest to) the start, else the largest.
  const auto& polys = planned.polygons();
  std::size_t chosen = 0;
  double best = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < polys.size(); ++i) {
    const WalkableRegion one({polys[i]});
    const double score = start ? -(one.ClosestInside(*start) - *start).norm() : one.Area();
    if (score > best) {
      best = score;
      chosen = i;
    }
  }
  const WalkableRegion piece({polys[chosen]});
  const double planned_area = planned.Area();

  Frame frame;
  const Eigen::AlignedBox2d box = piece.Bounds();
  frame.origin = box.center();
  // Candidate directions: the longest edges first (walls are where rows should run), then a fan.
  std::vector<double> angles;
  if (options_.row_angle) {
    angles.push_back(*options_.row_angle);
  } else {
    std::vector<std::pair<double, double>> edges;  // (-length, angle)
    const Polygon2& outer = polys[chosen].outer;
    for (std::size_t i = 0; i < outer.size(); ++i) {
      const Vec2d d = outer[(i + 1) % outer.size()] - outer[i];
      edges.emplace_back(-d.norm(), std::atan2(d.y(), d.x()));
    }
    std::sort(edges.begin(), edges.end());
    for (std::size_t i = 0; i < std::min<std::size_t>(4, edges.size()); ++i) {
      angles.push_back(edges[i].second);
    }
    for (int k = 0; k < options_.angle_candidates; ++k)
      angles.push_back(kPi * k / options_.angle_candidates);
  }
  double best_cost = std::numeric_limits<double>::infinity();
  double best_angle = angles.front();
  for (double a : angles) {
    frame.angle = a;
    const double cost = PlanCost(Decompose(LocalRings(piece, frame)), options_.row_spacing);
    if (cost < best_cost - 1e-9) {
      best_cost = cost;
      best_angle = a;
    }
  }
  frame.angle = best_angle;
  const Decomposition dec = Decompose(LocalRings(piece, frame));
  if (dec.cells.empty()) return Internal("zigzag plan: the region decomposed into no cells");

  ZigzagPlan plan;
  plan.options = options_;
  plan.row_angle = geom::WrapAngle(best_angle);
  plan.region = piece.polygons();

  bool have_at = start.has_value();
  Vec2d at = start.value_or(Vec2d(0, 0));
  AppendCells(dec, frame, options_.row_spacing, -1, have_at, at, &plan);
  // The dense areas after the whole region, each in the same direction at its own spacing.
  for (std::size_t a = 0; a < options_.dense_areas.size(); ++a) {
    const DenseArea& area = options_.dense_areas[a];
    const std::string what = fmt::format("dense area {} ('{}')", a, area.name);
    SOI_ASSIGN_OR_RETURN(const WalkableRegion sub, IntersectRegion(piece, area.area, what));
    if (sub.empty()) {
      return InvalidArgument(fmt::format(
          "zigzag plan: {} does not meet the region the cart may drive (the walkable region "
          "less the wall margin, {:.2f} m^2 around ({:.2f}, {:.2f}))",
          what, piece.Area(), piece.Bounds().center().x(), piece.Bounds().center().y()));
    }
    for (const RegionPolygon& rp : sub.polygons()) {
      const Decomposition d = Decompose(LocalRings(WalkableRegion({rp}), frame));
      AppendCells(d, frame, area.row_spacing, static_cast<int>(a), have_at, at, &plan);
    }
  }
  for (std::size_t i = 0; i + 1 < plan.rows.size(); ++i) {
    auto path = piece.ShortestPath(plan.rows[i].end, plan.rows[i + 1].start);
    if (!path.ok()) {
      return Internal(fmt::format("zigzag plan: no transition from row {} to row {}: {}", i, i + 1,
                                  path.status().message()));
    }
    plan.transitions.push_back(std::move(path).value());
  }
  FillStats(plan, region.Area(), planned_area, planned_area - piece.Area(), piece, region);
  return plan;
}

double CoveredFraction(const WalkableRegion& region, const std::vector<ZigzagRow>& rows,
                       double radius, double resolution) {
  const double area = region.Area();
  if (area <= 0 || region.empty()) return 0;
  if (resolution <= 0) resolution = std::max(radius / 2, std::sqrt(area / 4e5));
  // Rows bucketed on a grid at least 2 radii wide, so a point's rows are in its 3x3 buckets.
  const Eigen::AlignedBox2d box = region.Bounds();
  const double g = std::max({2 * radius, resolution, 1e-3});
  const int nx = std::max(1, static_cast<int>(std::ceil(box.sizes().x() / g)) + 1);
  const int ny = std::max(1, static_cast<int>(std::ceil(box.sizes().y() / g)) + 1);
  if (static_cast<double>(nx) * ny > 4e7) return 0;
  std::vector<std::vector<int>> buckets(static_cast<std::size_t>(nx) * ny);
  auto bx = [&](double x) {
    return std::clamp(static_cast<int>(std::floor((x - box.min().x()) / g)), 0, nx - 1);
  };
  auto by = [&](double y) {
    return std::clamp(static_cast<int>(std::floor((y - box.min().y()) / g)), 0, ny - 1);
  };
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Vec2d a = rows[r].start, b = rows[r].end;
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (g / 4))));
    for (int k = 0; k <= steps; ++k) {
      const Vec2d p = a + (b - a) * (static_cast<double>(k) / steps);
      const int cx = bx(p.x()), cy = by(p.y());
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = cx + dx, y = cy + dy;
          if (x < 0 || y < 0 || x >= nx || y >= ny) continue;
          auto& bucket = buckets[static_cast<std::size_t>(y) * nx + x];
          if (bucket.empty() || bucket.back() != static_cast<int>(r))
            bucket.push_back(static_cast<int>(r));
        }
      }
    }
  }
  std::vector<scene::Segment> edges;
  for (const RegionPolygon& rp : region.polygons()) {
    auto add = [&](const Polygon2& ring) {
      for (std::size_t i = 0; i < ring.size(); ++i)
        edges.push_back({ring[i], ring[(i + 1) % ring.size()]});
    };
    add(rp.outer);
    for (const Polygon2& h : rp.holes) add(h);
  }
  const double r2 = radius * radius * (1 + 1e-9) + 1e-18;
  std::int64_t inside = 0, covered = 0;
  std::vector<double> xs;
  for (double y = box.min().y() + resolution / 2; y < box.max().y(); y += resolution) {
    // Even-odd scanline over all rings: pieces are disjoint and holes lie inside their outer.
    xs.clear();
    for (const auto& e : edges) {
      if ((e.a.y() <= y) != (e.b.y() <= y)) {
        xs.push_back(e.a.x() + (y - e.a.y()) / (e.b.y() - e.a.y()) * (e.b.x() - e.a.x()));
      }
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      const double x0 = box.min().x() +
                        resolution * (std::ceil((xs[k] - box.min().x()) / resolution - 0.5) + 0.5);
      for (double x = x0; x <= xs[k + 1]; x += resolution) {
        ++inside;
        const Vec2d p(x, y);
        const auto& bucket = buckets[static_cast<std::size_t>(by(y)) * nx + bx(x)];
        for (int r : bucket) {
          const Vec2d a = rows[r].start, d = rows[r].end - a;
          const double l2 = d.squaredNorm();
          const double t = l2 > 0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
          if ((a + t * d - p).squaredNorm() <= r2) {
            ++covered;
            break;
          }
        }
      }
    }
  }
  return inside > 0 ? static_cast<double>(covered) / static_cast<double>(inside) : 0.0;
}

}  // namespace soi::coverage
