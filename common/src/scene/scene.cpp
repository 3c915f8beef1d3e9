#include "soi/common/scene/scene.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "parents.hpp"
#include "soi/common/scene/motion.hpp"

namespace soi::scene {
namespace {

// How far a wall-mounted fiducial's centre may be from the wall line (paint, tape, rounding).
constexpr double kWallTolerance = 0.01;

struct Problems {
  const Scene& scene;
  std::vector<std::string> list;
  static constexpr std::size_t kMax = 50;
  bool full() const { return list.size() >= kMax; }
  void Add(const std::string& path, const std::string& message) {
    if (!full()) {
      list.push_back(config::LocatedMessage(scene.file.empty() ? "scene" : scene.file,
                                            scene.locations, path, message));
    }
  }
};

std::string Xy(const Vec2d& p) {
  return fmt::format("({}, {})", p.x(), p.y());
}

void CheckMaterialRef(Problems& pr, const std::string& path, const std::string& name) {
  if (pr.scene.FindMaterial(name)) return;
  std::vector<std::string_view> names;
  for (const auto& m : pr.scene.materials) names.push_back(m.name);
  std::string msg = "unknown material '" + name + "'";
  const std::string near = config::NearestWord(name, names);
  if (!near.empty()) msg += " (did you mean '" + near + "'?)";
  pr.Add(path, msg);
}

// Parents, keys, periods and spins, and what moves against what the scene declares
// (docs/scene-format.md, "Motion").
void CheckMotion(Problems& pr) {
  const Scene& scene = pr.scene;
  const std::size_t n = scene.objects.size();
  const detail::ParentTree tree = detail::ParentsOf(scene);
  std::vector<std::string_view> names;
  for (const auto& o : scene.objects) names.push_back(o.name);
  for (std::size_t i = 0; i < n; ++i) {
    const Motion& m = scene.objects[i].motion;
    const std::string path = fmt::format("objects[{}].motion", i);
    // (Suggestions cost a pass over every name: none once the list is full.)
    if (!m.parent.empty() && tree.named[i] < 0 && !pr.full()) {
      std::string msg = "unknown parent object '" + m.parent + "'";
      const std::string near = config::NearestWord(m.parent, names);
      if (!near.empty()) msg += " (did you mean '" + near + "'?)";
      pr.Add(path + ".parent", msg);
    }
    if (tree.named[i] >= 0 && tree.parent[i] < 0) {
      // The link that closes a cycle: name every object on it.
      std::string cycle = scene.objects[i].name;
      int at = tree.named[i];
      for (std::size_t step = 0; at >= 0 && static_cast<std::size_t>(at) != i && step < n; ++step) {
        cycle += " -> " + scene.objects[static_cast<std::size_t>(at)].name;
        at = tree.named[static_cast<std::size_t>(at)];
      }
      pr.Add(path + ".parent", "parents form a cycle: " + cycle + " -> " + scene.objects[i].name);
    }
    for (std::size_t k = 0; k < m.keys.size(); ++k) {
      const double t = m.keys[k].t;
      const std::string kp = fmt::format("{}.keys[{}].t", path, k);
      if (!std::isfinite(t)) {
        pr.Add(kp, "key time must be a finite number of seconds");
      } else if (k > 0 && !(t > m.keys[k - 1].t)) {
        pr.Add(kp, fmt::format("key times must increase strictly: {} s after {} s", t,
                               m.keys[k - 1].t));
      }
    }
    if (!(std::isfinite(m.period) && m.period >= 0)) {
      pr.Add(path + ".period", "period must be a finite number of seconds > 0");
    } else if (m.period > 0 && m.keys.size() < 2) {
      pr.Add(path + ".period", "a period repeats keys: give at least two");
    } else if (m.period > 0) {
      const double span = m.keys.back().t - m.keys.front().t;
      if (m.period < span) {
        pr.Add(path + ".period",
               fmt::format("period {} s is shorter than the keys' span ({} s, first to last key)",
                           m.period, span));
      }
    }
    if (!std::isfinite(m.spin_rate)) {
      pr.Add(path + ".spin.rate", "spin rate must be finite");
    } else if (m.spin_rate != 0 && !(std::abs(m.spin_axis.norm() - 1) < 1e-9)) {
      pr.Add(path + ".spin.axis", "spin axis must be a unit vector");
    }
  }
  // An object moves when its own motion does or it rides on one that moves.
  std::vector<char> moving(n, 0);
  for (const std::size_t i : tree.order) {
    const int p = tree.parent[i];
    moving[i] = scene.objects[i].motion.moves() || (p >= 0 && moving[static_cast<std::size_t>(p)]);
    // A close-up is captured from still views of a still object.
    if (moving[i] && scene.objects[i].close_up) {
      pr.Add(fmt::format("objects[{}].close_up", i), "a moving object cannot be a close-up object");
    }
  }
  const bool moves = SceneMoves(scene);
  if (scene.capabilities.dynamic && !moves) {
    pr.Add("capabilities.dynamic",
           "declares a dynamic scene, but nothing moves (no object has motion keys or a spin)");
  }
  if (!scene.capabilities.dynamic && moves) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!scene.objects[i].motion.moves()) continue;
      pr.Add(fmt::format("objects[{}].motion", i),
             "the object moves, but the scene does not declare capabilities.dynamic: true");
      break;
    }
  }
}

}  // namespace

std::string_view TagFamilyName(TagFamily family) {
  return family == TagFamily::kTag36h11 ? "tag36h11" : "tagStandard41h12";
}

int TagFamilySize(TagFamily family) {
  return family == TagFamily::kTag36h11 ? 587 : 2115;
}

const Material* Scene::FindMaterial(const std::string& material_name) const {
  for (const auto& m : materials) {
    if (m.name == material_name) return &m;
  }
  return nullptr;
}

std::vector<Vec3d> Object::HullPoints(const geom::SE3d& T_world_object) const {
  std::vector<Vec3d> local;
  constexpr int kRing = 16;
  switch (shape) {
    case Shape::kBox:
      for (int i = 0; i < 8; ++i) {
        local.emplace_back((i & 1 ? 0.5 : -0.5) * size.x(), (i & 2 ? 0.5 : -0.5) * size.y(),
                           i & 4 ? size.z() : 0.0);
      }
      break;
    case Shape::kCylinder:
    case Shape::kSphere: {
      // A ring circumscribing the circle, so the polygon contains the round shape.
      const double r = radius / std::cos(M_PI / kRing);
      const double z0 = shape == Shape::kSphere ? -radius : 0.0;
      const double z1 = shape == Shape::kSphere ? radius : height;
      for (int k = 0; k < kRing; ++k) {
        const double a = 2 * M_PI * k / kRing;
        local.emplace_back(r * std::cos(a), r * std::sin(a), z0);
        local.emplace_back(r * std::cos(a), r * std::sin(a), z1);
      }
      break;
    }
    case Shape::kMesh: local = vertices; break;
  }
  for (auto& p : local) p = T_world_object * p;
  return local;
}

// ---------------------------------------------------------------- FloorPlan

std::vector<DoorwayOpening> DoorwayOpenings(const Scene& scene) {
  std::vector<DoorwayOpening> openings;
  for (const auto& room : scene.rooms) {
    const std::size_t n = room.floor.size();
    for (const auto& d : room.doorways) {
      if (d.wall >= n) continue;
      const Vec2d a = room.floor[d.wall], b = room.floor[(d.wall + 1) % n];
      const double len = (b - a).norm();
      if (len <= 0) continue;
      const Vec2d u = (b - a) / len;
      openings.push_back({a + u * d.offset, a + u * std::min(len, d.offset + d.width), d.height});
    }
  }
  return openings;
}

FloorPlan::FloorPlan(const Scene& scene) : scene_(&scene) {
  std::vector<Segment> openings;
  for (const DoorwayOpening& o : DoorwayOpenings(scene)) openings.push_back({o.a, o.b});
  // Each room edge minus every opening lying on it.
  for (const auto& room : scene.rooms) {
    const std::size_t n = room.floor.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2d a = room.floor[i], b = room.floor[(i + 1) % n];
      const double len = (b - a).norm();
      if (len <= kFloorEps) continue;
      const Vec2d u = (b - a) / len;
      std::vector<std::pair<double, double>> cuts;
      for (const auto& o : openings) {
        const Segment edge{a, b};
        auto off_line = [&](const Vec2d& p) {
          return std::abs((p - a).x() * u.y() - (p - a).y() * u.x()) > 1e-6;
        };
        if (off_line(o.a) || off_line(o.b)) continue;
        double s0 = (o.a - a).dot(u), s1 = (o.b - a).dot(u);
        if (s0 > s1) std::swap(s0, s1);
        s0 = std::max(s0, 0.0);
        s1 = std::min(s1, len);
        if (s1 > s0) cuts.emplace_back(s0, s1);
        (void)edge;
      }
      std::sort(cuts.begin(), cuts.end());
      double at = 0;
      for (const auto& [c0, c1] : cuts) {
        if (c0 > at + kFloorEps) walls_.push_back({a + u * at, a + u * c0});
        at = std::max(at, c1);
      }
      if (len > at + kFloorEps) walls_.push_back({a + u * at, b});
    }
  }
  // Objects where they stand at t = 0 (a still object at Object::pose exactly; one riding on
  // a parent at its world pose).
  const std::vector<geom::SE3d> rest = ObjectPosesAt(scene, 0.0);
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    std::vector<Vec2d> xy;
    Occluder occ{
        {}, std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    for (const auto& p : o.HullPoints(rest[i])) {
      xy.emplace_back(p.x(), p.y());
      occ.bottom_z = std::min(occ.bottom_z, p.z());
      occ.top_z = std::max(occ.top_z, p.z());
    }
    Polygon2 hull = ConvexHull(std::move(xy));
    if (hull.size() < 3) continue;
    if (o.obstacle) obstacles_.push_back(hull);
    occ.footprint = std::move(hull);
    occluders_.push_back(std::move(occ));
  }
  for (const auto& room : scene.rooms) {
    for (const auto& p : room.floor) {
      bounds_.extend(Vec3d(p.x(), p.y(), 0));
      bounds_.extend(Vec3d(p.x(), p.y(), room.wall_height));
    }
  }
  for (const auto& f : scene.fiducials) bounds_.extend(f.pose.translation());
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    for (const auto& p : scene.objects[i].HullPoints(rest[i])) bounds_.extend(p);
  }
}

int FloorPlan::RoomAt(const Vec2d& p) const {
  for (std::size_t i = 0; i < scene_->rooms.size(); ++i) {
    if (Locate(scene_->rooms[i].floor, p) != Where::kOutside) return static_cast<int>(i);
  }
  return -1;
}

double FloorPlan::DistanceToNearestWall(const Vec2d& p) const {
  double best = INFINITY;
  for (const auto& w : walls_) best = std::min(best, DistanceToSegment(p, w));
  return best;
}

bool FloorPlan::IsWalkable(const Vec2d& p) const {
  const Walkable& w = scene_->walkable;
  if (w.is_explicit()) {
    if (Locate(w.outer, p) == Where::kOutside) return false;
    for (const auto& h : w.holes) {
      if (Locate(h, p) == Where::kInside) return false;
    }
    return true;
  }
  if (RoomAt(p) < 0) return false;
  // Tolerance so that a point exactly at the margin (as authored) counts as walkable.
  const double margin = w.margin - kFloorEps;
  if (w.margin > 0 && DistanceToNearestWall(p) < margin) return false;
  for (const auto& ob : obstacles_) {
    if (Locate(ob, p) == Where::kInside) return false;
    if (w.margin > 0 && DistanceToBoundary(ob, p) < margin) return false;
  }
  return true;
}

bool FloorPlan::Visible(const Vec2d& a, const Vec2d& b) const {
  return SightLineClear(a, b, walls_);
}

Proxy ProxyFromRooms(const Scene& scene, const Vec3d& offset) {
  Proxy p;
  const FloorPlan plan(scene);
  auto add = [&](const Vec3d& v) {
    p.vertices.push_back(v + offset);
    return static_cast<int>(p.vertices.size() - 1);
  };
  // Wall quads up to the tallest room whose edge carries the piece.
  for (const auto& w : plan.walls()) {
    double h = 0;
    for (const auto& room : scene.rooms) {
      if (Locate(room.floor, (w.a + w.b) * 0.5) == Where::kBoundary)
        h = std::max(h, room.wall_height);
    }
    if (h <= 0) continue;
    const int a0 = add({w.a.x(), w.a.y(), 0}), b0 = add({w.b.x(), w.b.y(), 0});
    const int a1 = add({w.a.x(), w.a.y(), h}), b1 = add({w.b.x(), w.b.y(), h});
    p.triangles.push_back({a0, b0, b1});
    p.triangles.push_back({a0, b1, a1});
  }
  for (const auto& room : scene.rooms) {
    const auto tris = TriangulatePolygon(room.floor);
    for (const auto& t : tris) {
      const auto& f = room.floor;
      auto v = [&](int i, double z) {
        const Vec2d& q = f[static_cast<std::size_t>(i)];
        return add({q.x(), q.y(), z});
      };
      p.triangles.push_back({v(t[0], 0), v(t[1], 0), v(t[2], 0)});  // floor faces up
      p.triangles.push_back({v(t[0], room.wall_height), v(t[2], room.wall_height),
                             v(t[1], room.wall_height)});  // ceiling faces down
    }
  }
  return p;
}

// ---------------------------------------------------------------- validation

Status ValidateScene(const Scene& scene) {
  Problems pr{scene, {}};
  if (scene.rooms.empty()) pr.Add("rooms", "a scene needs at least one room");
  std::set<std::string> room_names;
  for (std::size_t i = 0; i < scene.rooms.size(); ++i) {
    const Room& r = scene.rooms[i];
    const std::string path = fmt::format("rooms[{}]", i);
    if (!room_names.insert(r.name).second)
      pr.Add(path + ".name", "duplicate room name '" + r.name + "'");
    std::string why;
    if (!IsSimplePolygon(r.floor, &why)) {
      pr.Add(path + ".floor", "floor polygon is not simple: " + why);
    } else if (SignedArea(r.floor) < 0) {
      pr.Add(path + ".floor", "floor polygon is clockwise; list its vertices counter-clockwise");
    }
    if (!(r.wall_height > 0)) pr.Add(path + ".walls.height", "wall height must be > 0 metres");
    CheckMaterialRef(pr, path + ".walls.material", r.wall_material);
    CheckMaterialRef(pr, path + ".floor_material", r.floor_material);
    CheckMaterialRef(pr, path + ".ceiling_material", r.ceiling_material);
    for (std::size_t k = 0; k < r.doorways.size(); ++k) {
      const Doorway& d = r.doorways[k];
      const std::string dp = fmt::format("{}.doorways[{}]", path, k);
      if (d.wall >= r.floor.size()) {
        pr.Add(dp + ".wall", fmt::format("wall {} does not exist (the floor has {} walls)", d.wall,
                                         r.floor.size()));
        continue;
      }
      const double len = (r.floor[(d.wall + 1) % r.floor.size()] - r.floor[d.wall]).norm();
      if (d.offset + d.width > len + kFloorEps) {
        pr.Add(dp, fmt::format("doorway [{}, {}] m runs past the end of wall {} ({} m long)",
                               d.offset, d.offset + d.width, d.wall, len));
      }
      if (d.height > r.wall_height + kFloorEps) {
        pr.Add(dp + ".height", fmt::format("doorway height {} m exceeds the wall height {} m",
                                           d.height, r.wall_height));
      }
    }
  }
  const FloorPlan plan(scene);
  std::set<std::pair<int, int>> tag_ids;
  for (std::size_t i = 0; i < scene.fiducials.size(); ++i) {
    const Fiducial& f = scene.fiducials[i];
    const std::string path = fmt::format("fiducials[{}]", i);
    if (!tag_ids.insert({static_cast<int>(f.family), f.id}).second) {
      pr.Add(path + ".id",
             fmt::format("duplicate id {} in family {}", f.id, TagFamilyName(f.family)));
    }
    if (f.id < 0 || f.id >= TagFamilySize(f.family)) {
      pr.Add(path + ".id", fmt::format("id {} is outside {} (0..{})", f.id, TagFamilyName(f.family),
                                       TagFamilySize(f.family) - 1));
    }
    if (!(f.size > 0)) pr.Add(path + ".size", "size must be > 0 metres");
    const Vec3d p = f.pose.translation();
    const Vec2d xy(p.x(), p.y());
    if (f.mount == Mount::kWall) {
      bool on_wall = false;
      for (const auto& r : scene.rooms) {
        const double d = DistanceToBoundary(r.floor, xy);
        if (std::abs(d - f.mount_depth) <= kWallTolerance && p.z() >= -kFloorEps &&
            p.z() <= r.wall_height + kFloorEps) {
          on_wall = true;
        }
      }
      if (!on_wall) {
        pr.Add(path + ".position",
               fmt::format("wall-mounted fiducial at ({}, {}, {}) is not on a wall of any room "
                           "(its face {} m out of the wall (mount_depth) within {} m, between "
                           "floor and wall top)",
                           p.x(), p.y(), p.z(), f.mount_depth, kWallTolerance));
      }
    } else {
      const int room = plan.RoomAt(xy);
      if (room < 0 || p.z() < 0 ||
          p.z() > scene.rooms[static_cast<std::size_t>(room)].wall_height + kFloorEps) {
        pr.Add(path + ".position",
               fmt::format("free fiducial at ({}, {}, {}) is not inside any room", p.x(), p.y(),
                           p.z()));
      }
    }
  }
  std::set<std::string> object_names;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    const std::string path = fmt::format("objects[{}]", i);
    if (!object_names.insert(o.name).second)
      pr.Add(path + ".name", "duplicate object name '" + o.name + "'");
    CheckMaterialRef(pr, path + ".material", o.material);
    if (o.shape == Shape::kBox && !(o.size.array() > 0).all())
      pr.Add(path + ".size", "box sizes must be > 0");
    if ((o.shape == Shape::kCylinder || o.shape == Shape::kSphere) && !(o.radius > 0)) {
      pr.Add(path + ".radius", "radius must be > 0");
    }
    if (o.shape == Shape::kMesh) {
      if (o.faces.empty()) pr.Add(path + ".faces", "a mesh needs at least one face");
      for (std::size_t k = 0; k < o.faces.size(); ++k) {
        for (int v : o.faces[k]) {
          if (v < 0 || static_cast<std::size_t>(v) >= o.vertices.size()) {
            pr.Add(fmt::format("{}.faces[{}]", path, k),
                   fmt::format("vertex index {} out of range (the mesh has {})", v,
                               o.vertices.size()));
          }
        }
      }
    }
  }
  CheckMotion(pr);
  if (scene.proxy) {
    for (std::size_t k = 0; k < scene.proxy->triangles.size(); ++k) {
      for (int v : scene.proxy->triangles[k]) {
        if (v < 0 || static_cast<std::size_t>(v) >= scene.proxy->vertices.size()) {
          pr.Add("proxy", fmt::format("triangle {} has vertex index {} out of range", k, v));
        }
      }
    }
  }
  if (scene.walkable.is_explicit()) {
    std::string why;
    if (!IsSimplePolygon(scene.walkable.outer, &why))
      pr.Add("walkable.outer", "not simple: " + why);
    for (std::size_t k = 0; k < scene.walkable.holes.size(); ++k) {
      if (!IsSimplePolygon(scene.walkable.holes[k], &why)) {
        pr.Add(fmt::format("walkable.holes[{}]", k), "not simple: " + why);
      }
    }
  }
  if (scene.walk_path && pr.list.empty()) {
    for (std::size_t k = 0; k < scene.walk_path->points.size(); ++k) {
      const Vec2d& q = scene.walk_path->points[k];
      if (!plan.IsWalkable(q)) {
        pr.Add(fmt::format("walk_path.points[{}]", k), Xy(q) + " is not in the walkable region");
      }
    }
  }
  for (std::size_t k = 0; k < scene.dense_capture.size(); ++k) {
    const DenseCaptureArea& a = scene.dense_capture[k];
    std::string why;
    if (!IsSimplePolygon(a.area, &why)) {
      pr.Add(fmt::format("dense_capture[{}].area", k), "not a simple polygon: " + why);
    } else if (pr.list.empty()) {
      Vec2d mean = Vec2d::Zero();
      bool walkable = false;
      for (const Vec2d& q : a.area) {
        mean += q / static_cast<double>(a.area.size());
        walkable = walkable || plan.IsWalkable(q);
      }
      if (!walkable && !plan.IsWalkable(mean)) {
        pr.Add(fmt::format("dense_capture[{}].area", k),
               "'" + a.name + "' has no corner and no centre in the walkable region");
      }
    }
  }
  // Declared capabilities against the content.
  const Capabilities& c = scene.capabilities;
  if (c.has_proxy && !scene.proxy)
    pr.Add("capabilities.proxy", "declares a proxy, but there is no proxy section");
  if (!c.has_proxy && scene.proxy)
    pr.Add("capabilities.proxy", "declares no proxy, but there is a proxy section");
  bool any_close_up = false;
  for (const auto& o : scene.objects) any_close_up |= o.close_up;
  if (c.close_up_objects && !any_close_up) {
    pr.Add("capabilities.close_up_objects",
           "declares close-up objects, but no object has close_up: true");
  }
  for (std::size_t i = 0; i < scene.fiducials.size(); ++i) {
    const TagFamily fam = scene.fiducials[i].family;
    const FiducialKind kind =
        fam == TagFamily::kTag36h11 ? FiducialKind::kTag36h11 : FiducialKind::kTagStandard41h12;
    if (kind != c.fiducials) {
      pr.Add(fmt::format("fiducials[{}].family", i),
             fmt::format("family {} differs from the scene's declared fiducial kind",
                         TagFamilyName(fam)));
    }
  }
  if (pr.list.empty()) return Status::Ok();
  std::string msg;
  for (const auto& m : pr.list) msg += (msg.empty() ? "" : "\n") + m;
  return InvalidArgument(msg);
}

std::size_t DenseCaptureAreaAt(const std::vector<DenseCaptureArea>& areas, const Vec2d& p) {
  std::size_t k = 0;
  while (k < areas.size() && Locate(areas[k].area, p) == Where::kOutside) ++k;
  return k;
}

}  // namespace soi::scene
