// Scene file parser: YAML -> Scene, every field located (docs/scene-format.md).
#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "soi/common/scene/fiducial_entry.hpp"
#include "soi/common/scene/motion.hpp"
#include "soi/common/scene/object_mesh.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::scene {
namespace {

using config::Node;
using config::NumberSpec;

constexpr double kDeg = M_PI / 180.0;

// Bounds on list sizes so that hostile files cannot make the loader allocate without limit.
constexpr std::size_t kMaxItems = 100000;

Vec3d Vec3(const Node& parent, std::string_view key, const NumberSpec& spec) {
  const auto v = parent.Numbers(key, spec, 3);
  return {v[0], v[1], v[2]};
}
Vec3d Vec3Or(const Node& parent, std::string_view key, const NumberSpec& spec, Vec3d def) {
  const auto v = parent.Numbers(key, spec, 3, {def.x(), def.y(), def.z()});
  return {v[0], v[1], v[2]};
}
Vec3d Color(const Node& parent, std::string_view key, const Vec3d& def) {
  return Vec3Or(parent, key, NumberSpec::Range(0, 1, "linear RGB"), def);
}

Polygon2 ReadPolygon(const Node& n) {
  Polygon2 poly;
  for (const Node& p : n.Elements(0, kMaxItems)) {
    const auto xy = p.AsNumbers(NumberSpec::Any("metres"), 2);
    poly.emplace_back(xy[0], xy[1]);
  }
  return poly;
}

// The orientation fields of an object's pose and of a motion key.
constexpr std::string_view kOrientationKeys[] = {"yaw", "quaternion", "rotation"};

// position + (yaw in degrees | quaternion [w, x, y, z] | rotation [roll, pitch, yaw] in
// degrees) for objects and motion keys.
geom::SE3d ReadObjectPose(const Node& n) {
  const Vec3d t = Vec3(n, "position", NumberSpec::Any("metres"));
  std::vector<std::string_view> given;
  for (auto k : kOrientationKeys) {
    if (n.Has(k)) given.push_back(k);
  }
  if (given.size() > 1) {
    n[given[1]].Error(fmt::format(
        "give one of yaw, quaternion [w, x, y, z] or rotation [roll, pitch, yaw], not {} and "
        "{} together",
        given[0], given[1]));
    return geom::SE3d::Translation(t);
  }
  if (n.Has("rotation")) {
    const auto rpy = n.Numbers("rotation", NumberSpec::Any("degrees"), 3);
    return geom::SE3d(geom::RotationFromYawPitchRoll(rpy[2] * kDeg, rpy[1] * kDeg, rpy[0] * kDeg),
                      t);
  }
  if (n.Has("quaternion")) {
    const auto q = n.Numbers("quaternion", NumberSpec::Any(), 4);
    const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
    if (quat.norm() < 1e-9) {
      n["quaternion"].Error("quaternion [w, x, y, z] must not be zero");
      return geom::SE3d::Translation(t);
    }
    return geom::SE3d(quat, t);
  }
  const double yaw = n.Number("yaw", NumberSpec::Any("degrees"), 0.0) * kDeg;
  return geom::SE3d::FromAngleAxis(Vec3d(0, 0, yaw), t);
}

TextureLayer ReadLayer(const Node& n) {
  n.ExpectMap({"type", "scale", "color", "weight", "octaves", "lacunarity", "gain", "aspect",
               "mortar", "seed"});
  TextureLayer l;
  l.kind = n.Enum<TextureKind>("type", {{"checker", TextureKind::kChecker},
                                        {"noise", TextureKind::kNoise},
                                        {"fbm", TextureKind::kFbm},
                                        {"bricks", TextureKind::kBricks},
                                        {"wood", TextureKind::kWoodStripes}});
  l.scale = n.Number("scale", NumberSpec::Positive("metres"));
  l.color = Color(n, "color", l.color);
  l.weight = n.Number("weight", NumberSpec::Range(0, 1), 1.0);
  l.octaves = static_cast<int>(n.Integer("octaves", 1, 12, 4));
  l.lacunarity = n.Number("lacunarity", NumberSpec::Range(1, 8), 2.0);
  l.gain = n.Number("gain", NumberSpec::Range(0, 1), 0.5);
  l.aspect = n.Number("aspect", NumberSpec::Positive(), 0.5);
  l.mortar = n.Number("mortar", NumberSpec::NonNegative("metres"), 0.01);
  l.seed = static_cast<std::uint32_t>(n.Integer("seed", 0, 0xffffffffLL, 0));
  return l;
}

Material ReadMaterial(const std::string& name, const Node& n) {
  Material m;
  m.name = name;
  if (!n.ExpectMap({"diffuse", "texture", "specular", "mirror", "transparency", "ior"})) return m;
  m.diffuse = Color(n, "diffuse", m.diffuse);
  const Node tex = n["texture"];
  if (tex.IsMap()) {
    m.texture.push_back(ReadLayer(tex));
  } else if (tex.defined() && !tex.IsNull()) {
    for (const Node& l : tex.Elements(1, 16)) m.texture.push_back(ReadLayer(l));
  }
  if (n.Has("specular")) {
    const Node s = n["specular"];
    s.ExpectMap({"exponent", "strength"});
    m.specular.exponent = s.Number("exponent", NumberSpec::Range(1, 10000));
    m.specular.strength = s.Number("strength", NumberSpec::Range(0, 1));
  }
  m.mirror = n.Number("mirror", NumberSpec::Range(0, 1, "reflectance"), 0.0);
  m.transparency = n.Number("transparency", NumberSpec::Range(0, 1, "transmittance"), 0.0);
  m.ior = n.Number("ior", NumberSpec::Range(1, 3, "index of refraction"), 1.0);
  if (m.mirror + m.transparency > 1)
    n["transparency"].Error("mirror + transparency must not exceed 1 (light is not made here)");
  return m;
}

Room ReadRoom(const Node& n, std::size_t index) {
  Room r;
  r.name = fmt::format("room{}", index);
  if (!n.ExpectMap({"name", "floor", "walls", "floor_material", "ceiling_material", "doorways"})) {
    return r;
  }
  r.name = n.String("name", r.name);
  r.floor = ReadPolygon(n.Required("floor", "a polygon [[x, y], ...]"));
  const Node walls = n.Required("walls", "a map with height and material");
  if (walls.ExpectMap({"height", "material"})) {
    r.wall_height = walls.Number("height", NumberSpec::Positive("metres"));
    r.wall_material = walls.String("material");
  }
  r.floor_material = n.String("floor_material");
  r.ceiling_material = n.String("ceiling_material");
  if (n.Has("doorways")) {
    for (const Node& d : n["doorways"].Elements(0, kMaxItems)) {
      d.ExpectMap({"wall", "offset", "width", "height"});
      Doorway door;
      door.wall = static_cast<std::size_t>(d.Integer("wall", 0, 1 << 20));
      door.offset = d.Number("offset", NumberSpec::NonNegative("metres"));
      door.width = d.Number("width", NumberSpec::Positive("metres"));
      door.height = d.Number("height", NumberSpec::Positive("metres"), r.wall_height);
      r.doorways.push_back(door);
    }
  }
  return r;
}

// An object's `motion` section: parent, keys, period, spin (docs/scene-format.md).
Motion ReadMotion(const Node& n) {
  Motion m;
  if (!n.ExpectMap({"parent", "keys", "period", "spin"})) return m;
  if (n.Has("parent")) m.parent = n.String("parent");
  if (n.Has("keys")) {
    for (const Node& k : n["keys"].Elements(1, kMaxItems)) {
      if (!k.ExpectMap({"t", "position", "yaw", "quaternion", "rotation"})) continue;
      PoseKey key;
      key.t = k.Number("t", NumberSpec::Any("seconds"));
      key.pose = ReadObjectPose(k);
      m.keys.push_back(key);
    }
  }
  m.period = n.Number("period", NumberSpec::Positive("seconds"), 0.0);
  if (n.Has("spin")) {
    const Node s = n["spin"];
    if (s.ExpectMap({"axis", "rate"})) {
      const Vec3d axis = Vec3Or(s, "axis", NumberSpec::Any(), m.spin_axis);
      if (axis.norm() < 1e-9) {
        s["axis"].Error("spin axis must not be zero");
      } else {
        m.spin_axis = axis.normalized();
      }
      m.spin_rate = s.Number("rate", NumberSpec::Any("degrees per second")) * kDeg;
    }
  }
  return m;
}

Object ReadObject(const Node& n, std::size_t index, const std::filesystem::path* base_dir) {
  Object o;
  o.name = fmt::format("object{}", index);
  if (!n.ExpectMap({"name", "shape", "position", "yaw", "quaternion", "rotation", "size", "radius",
                    "height", "vertices", "faces", "file", "material", "close_up", "obstacle",
                    "motion"})) {
    return o;
  }
  o.name = n.String("name", o.name);
  o.shape = n.Enum<Shape>("shape", {{"box", Shape::kBox},
                                    {"cylinder", Shape::kCylinder},
                                    {"sphere", Shape::kSphere},
                                    {"mesh", Shape::kMesh}});
  if (n.Has("motion")) o.motion = ReadMotion(n["motion"]);
  if (o.motion.keys.empty()) {
    o.pose = ReadObjectPose(n);
  } else {
    // The keys are the pose; a second one on the object would be ignored, so it is an error.
    if (n.Has("position")) n["position"].Error("'position' is given by the motion's keys here");
    for (auto k : kOrientationKeys) {
      if (n.Has(k)) n[k].Error(fmt::format("'{}' is given by the motion's keys here", k));
    }
    o.pose = LocalPoseAt(o, 0.0);  // the rest pose at t = 0 (parent frame when it has one)
  }
  // Each shape has its own size fields; the others are errors, so a typo cannot be ignored.
  auto forbid = [&](std::initializer_list<std::string_view> keys) {
    for (auto k : keys) {
      if (n.Has(k)) n[k].Error(fmt::format("'{}' does not apply to this shape", k));
    }
  };
  switch (o.shape) {
    case Shape::kBox:
      o.size = Vec3(n, "size", NumberSpec::Positive("metres"));
      forbid({"radius", "height", "vertices", "faces", "file"});
      break;
    case Shape::kCylinder:
      o.radius = n.Number("radius", NumberSpec::Positive("metres"));
      o.height = n.Number("height", NumberSpec::Positive("metres"));
      forbid({"size", "vertices", "faces", "file"});
      break;
    case Shape::kSphere:
      o.radius = n.Number("radius", NumberSpec::Positive("metres"));
      forbid({"size", "height", "vertices", "faces", "file"});
      break;
    case Shape::kMesh: {
      if (n.Has("file")) {
        forbid({"size", "radius", "height", "vertices", "faces"});
        const std::string rel = n.String("file");
        if (!base_dir) {
          n["file"].Error("mesh files are not read in this context (inline vertices and faces)");
        } else if (!rel.empty()) {
          const std::filesystem::path p = *base_dir / rel;
          if (p.extension() != ".obj") {
            n["file"].Error("expected a Wavefront .obj file, got '" + rel + "'");
          } else if (Result<TriangleMesh> m = ReadObj(p); !m.ok()) {
            n["file"].Error(m.status().message());
          } else {
            o.vertices = std::move(m->vertices);
            o.faces = std::move(m->faces);
          }
        }
        break;
      }
      for (const Node& v :
           n.Required("vertices", "a sequence of [x, y, z]").Elements(3, kMaxItems)) {
        const auto xyz = v.AsNumbers(NumberSpec::Any("metres"), 3);
        o.vertices.emplace_back(xyz[0], xyz[1], xyz[2]);
      }
      const auto nv = static_cast<std::int64_t>(o.vertices.size());
      for (const Node& f : n.Required("faces", "a sequence of [i, j, k]").Elements(1, kMaxItems)) {
        std::array<int, 3> face{0, 0, 0};
        const auto idx = f.Elements(3, 3);
        for (std::size_t k = 0; k < idx.size(); ++k) {
          face[k] = static_cast<int>(idx[k].AsInteger(0, std::max<std::int64_t>(nv - 1, 0)));
        }
        if (idx.size() == 3 && (face[0] == face[1] || face[1] == face[2] || face[0] == face[2])) {
          f.Error("a face needs three different vertices");
        }
        o.faces.push_back(face);
      }
      forbid({"size", "radius", "height"});
      break;
    }
  }
  o.material = n.String("material");
  o.close_up = n.Bool("close_up", false);
  o.obstacle = n.Bool("obstacle", true);
  return o;
}

Lighting ReadLighting(const Node& n) {
  Lighting l;
  if (!n.ExpectMap({"ambient", "sources"})) return l;
  if (n.Has("ambient")) {
    const Node a = n["ambient"];
    a.ExpectMap({"color", "intensity"});
    l.ambient_color = Color(a, "color", l.ambient_color);
    l.ambient_intensity = a.Number("intensity", NumberSpec::NonNegative(), l.ambient_intensity);
  }
  if (n.Has("sources")) {
    for (const Node& s : n["sources"].Elements(0, kMaxItems)) {
      Light light;
      if (!s.ExpectMap({"type", "position", "color", "intensity", "normal", "size"})) continue;
      light.kind =
          s.Enum<LightKind>("type", {{"point", LightKind::kPoint}, {"area", LightKind::kArea}});
      light.position = Vec3(s, "position", NumberSpec::Any("metres"));
      light.color = Color(s, "color", light.color);
      light.intensity = s.Number("intensity", NumberSpec::NonNegative());
      if (light.kind == LightKind::kArea) {
        light.normal = Vec3Or(s, "normal", NumberSpec::Any(), light.normal);
        if (light.normal.norm() < 1e-9) {
          s["normal"].Error("normal must not be zero");
          light.normal = Vec3d(0, 0, -1);
        }
        light.normal.normalize();
        const auto wh = s.Numbers("size", NumberSpec::Positive("metres"), 2);
        light.size = {wh[0], wh[1]};
      } else {
        for (auto k : {"normal", "size"}) {
          if (s.Has(k)) s[k].Error(fmt::format("'{}' applies to area lights only", k));
        }
      }
      l.lights.push_back(light);
    }
  }
  return l;
}

void AppendBox(Proxy& p, const Vec3d& lo, const Vec3d& hi) {
  const int base = static_cast<int>(p.vertices.size());
  for (int i = 0; i < 8; ++i) {
    p.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                            i & 4 ? hi.z() : lo.z());
  }
  // Two triangles per face, wound outward.
  static constexpr int kFaces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6},
                                        {0, 1, 4}, {1, 5, 4}, {2, 6, 3}, {3, 6, 7},
                                        {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& f : kFaces) p.triangles.push_back({base + f[0], base + f[1], base + f[2]});
}

}  // namespace

// Tag frame from a facing normal: x horizontal to the viewer's right, y = z x x.
geom::SE3d TagPoseFromNormal(const Vec3d& position, const Vec3d& normal) {
  const Vec3d z = normal.normalized();
  Vec3d x = Vec3d::UnitZ().cross(z);
  if (x.norm() < 1e-6) x = Vec3d::UnitX() - Vec3d::UnitX().dot(z) * z;  // floor / ceiling tag
  x.normalize();
  geom::Mat3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return geom::SE3d(r, position);
}

Fiducial ReadFiducial(const config::Node& n, std::span<const std::string_view> extra_keys) {
  Fiducial f;
  std::vector<std::string_view> keys = {"family",     "id",   "position", "normal",
                                        "quaternion", "size", "mount",    "mount_depth"};
  keys.insert(keys.end(), extra_keys.begin(), extra_keys.end());
  if (!n.ExpectMap(std::span<const std::string_view>(keys))) return f;
  f.family = n.Enum<TagFamily>("family", {{"tag36h11", TagFamily::kTag36h11},
                                          {"tagStandard41h12", TagFamily::kTagStandard41h12}});
  f.id = static_cast<int>(n.Integer("id", 0, TagFamilySize(f.family) - 1));
  const Vec3d p = Vec3(n, "position", NumberSpec::Any("metres"));
  if (n.Has("normal") == n.Has("quaternion")) {
    n.Error("give exactly one of normal [nx, ny, nz] or quaternion [w, x, y, z]");
    f.pose = geom::SE3d::Translation(p);
  } else if (n.Has("normal")) {
    const Vec3d normal = Vec3(n, "normal", NumberSpec::Any());
    if (normal.norm() < 1e-9) {
      n["normal"].Error("normal must not be zero");
      f.pose = geom::SE3d::Translation(p);
    } else {
      f.pose = TagPoseFromNormal(p, normal);
    }
  } else {
    const auto q = n.Numbers("quaternion", NumberSpec::Any(), 4);
    const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
    if (quat.norm() < 1e-9) {
      n["quaternion"].Error("quaternion [w, x, y, z] must not be zero");
      f.pose = geom::SE3d::Translation(p);
    } else {
      f.pose = geom::SE3d(quat, p);
    }
  }
  f.size = n.Number("size", NumberSpec::Positive("metres"));
  f.mount = n.Enum<Mount>("mount", {{"wall", Mount::kWall}, {"free", Mount::kFree}}, Mount::kWall);
  f.mount_depth = n.Number("mount_depth", NumberSpec::Range(0, 0.2, "metres"), 0.0);
  return f;
}
Result<Scene> ParseScene(std::string_view text, const std::string& name,
                         bool allow_external_files) {
  const std::filesystem::path base_dir = std::filesystem::path(name).parent_path();
  SOI_ASSIGN_OR_RETURN(config::Document doc, config::Document::LoadString(text, name));
  {
    auto version = doc.CheckFormatVersion({kSceneFormatVersion});
    if (!version.ok()) return version.status();
  }
  Scene s;
  s.file = name;
  const Node root = doc.root();
  root.ExpectMap({"format_version", "name", "capabilities", "materials", "rooms", "fiducials",
                  "objects", "lights", "proxy", "walkable", "walk_path", "dense_capture"});
  s.name = root.String("name", std::filesystem::path(name).stem().string());
  for (const auto& [key, m] : root.Required("materials", "a map of named materials").Entries()) {
    s.materials.push_back(ReadMaterial(key, m));
  }
  if (root.Has("materials") && !root["materials"].IsMap()) root["materials"].ErrorExpected("a map");
  {
    std::size_t i = 0;
    for (const Node& r : root.Required("rooms", "a sequence of rooms").Elements(1, kMaxItems)) {
      s.rooms.push_back(ReadRoom(r, i++));
    }
  }
  if (root.Has("fiducials")) {
    for (const Node& f : root["fiducials"].Elements(0, kMaxItems)) {
      s.fiducials.push_back(ReadFiducial(f));
    }
  }
  if (root.Has("objects")) {
    std::size_t i = 0;
    for (const Node& o : root["objects"].Elements(0, kMaxItems)) {
      s.objects.push_back(ReadObject(o, i++, allow_external_files ? &base_dir : nullptr));
    }
  }
  if (root.Has("lights")) s.lighting = ReadLighting(root["lights"]);
  if (root.Has("proxy")) {
    const Node p = root["proxy"];
    if (p.ExpectMap({"from_rooms", "offset", "boxes", "polygons"})) {
      Proxy proxy;
      const Vec3d offset = Vec3Or(p, "offset", NumberSpec::Any("metres"), Vec3d::Zero());
      if (p.Bool("from_rooms", false)) proxy = ProxyFromRooms(s, offset);
      if (p.Has("boxes")) {
        for (const Node& b : p["boxes"].Elements(0, kMaxItems)) {
          b.ExpectMap({"min", "max"});
          const Vec3d lo = Vec3(b, "min", NumberSpec::Any("metres"));
          const Vec3d hi = Vec3(b, "max", NumberSpec::Any("metres"));
          if (!(lo.array() < hi.array()).all()) b.Error("box min must be below max on every axis");
          AppendBox(proxy, lo + offset, hi + offset);
        }
      }
      if (p.Has("polygons")) {
        for (const Node& poly : p["polygons"].Elements(0, kMaxItems)) {
          const int base = static_cast<int>(proxy.vertices.size());
          const auto corners = poly.Elements(3, kMaxItems);
          for (const Node& c : corners) {
            const auto xyz = c.AsNumbers(NumberSpec::Any("metres"), 3);
            proxy.vertices.push_back(Vec3d(xyz[0], xyz[1], xyz[2]) + offset);
          }
          // Convex polygons (docs/scene-format.md): a fan covers them.
          for (int k = 1; k + 1 < static_cast<int>(corners.size()); ++k) {
            proxy.triangles.push_back({base, base + k, base + k + 1});
          }
        }
      }
      s.proxy = std::move(proxy);
    }
  }
  if (root.Has("walkable")) {
    const Node w = root["walkable"];
    if (w.ExpectMap({"margin", "outer", "holes"})) {
      s.walkable.margin = w.Number("margin", NumberSpec::NonNegative("metres"), s.walkable.margin);
      if (w.Has("outer")) s.walkable.outer = ReadPolygon(w["outer"]);
      if (w.Has("holes")) {
        if (!w.Has("outer")) w["holes"].Error("holes need an explicit outer polygon");
        for (const Node& h : w["holes"].Elements(0, kMaxItems))
          s.walkable.holes.push_back(ReadPolygon(h));
      }
    }
  }
  if (root.Has("walk_path")) {
    const Node w = root["walk_path"];
    if (w.ExpectMap({"points", "speed"})) {
      WalkPath path;
      path.points = ReadPolygon(w.Required("points", "a polyline [[x, y], ...]"));
      if (path.points.size() < 2 && w.Has("points")) {
        w["points"].Error("a walk path needs at least 2 points");
      }
      path.speed = w.Number("speed", NumberSpec::Positive("m/s"), path.speed);
      s.walk_path = std::move(path);
    }
  }
  if (root.Has("dense_capture")) {
    for (const Node& d : root["dense_capture"].Elements(1, kMaxItems)) {
      if (!d.ExpectMap({"name", "area", "row_spacing"})) continue;
      DenseCaptureArea a;
      a.name = d.String("name", "");
      a.area = ReadPolygon(d.Required("area", "a polygon [[x, y], ...]"));
      a.row_spacing = d.Number("row_spacing", NumberSpec::Range(0.005, 5, "metres"), a.row_spacing);
      s.dense_capture.push_back(std::move(a));
    }
  }
  // Capabilities: defaults follow the content; declared values are checked against it later.
  FiducialKind content_kind = FiducialKind::kNone;
  if (!s.fiducials.empty()) {
    content_kind = s.fiducials.front().family == TagFamily::kTag36h11
                       ? FiducialKind::kTag36h11
                       : FiducialKind::kTagStandard41h12;
  }
  bool any_close_up = false;
  for (const auto& o : s.objects) any_close_up |= o.close_up;
  s.capabilities = {false, s.proxy.has_value(), any_close_up, content_kind};
  if (root.Has("capabilities")) {
    const Node c = root["capabilities"];
    if (c.ExpectMap({"dynamic", "proxy", "close_up_objects", "fiducials"})) {
      s.capabilities.dynamic = c.Bool("dynamic", false);
      s.capabilities.has_proxy = c.Bool("proxy", s.capabilities.has_proxy);
      s.capabilities.close_up_objects = c.Bool("close_up_objects", any_close_up);
      s.capabilities.fiducials =
          c.Enum<FiducialKind>("fiducials",
                               {{"none", FiducialKind::kNone},
                                {"tag36h11", FiducialKind::kTag36h11},
                                {"tagStandard41h12", FiducialKind::kTagStandard41h12}},
                               content_kind);
    }
  }
  SOI_RETURN_IF_ERROR(doc.status());
  s.locations = doc.visited();
  SOI_RETURN_IF_ERROR(ValidateScene(s));
  return s;
}

Result<Scene> LoadScene(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return std::filesystem::exists(path) ? IoError(path.string() + ": cannot open for reading")
                                         : NotFound(path.string() + ": no such scene file");
  }
  std::ostringstream text;
  text << in.rdbuf();
  return ParseScene(text.str(), path.string());
}

}  // namespace soi::scene
