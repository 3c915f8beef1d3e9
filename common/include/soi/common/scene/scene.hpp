// The scene model shared by the simulator (truth), the cart (floor plan, fiducial map) and the
// host (proxy, floor plan). Scene files are YAML, specified in docs/scene-format.md.
//
// Units: metres, radians inside the model (scene files write angles in degrees); world frame
// x east, y north, z up, floor at z = 0 (geometry/transform.hpp).
// Scene is a plain value type (not synchronised); FloorPlan is immutable after construction
// and safe to query from many threads.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/config/yaml.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/floor.hpp"
#include "soi/common/scene/stages.hpp"

namespace soi::scene {

inline constexpr int kSceneFormatVersion = 1;

// ---------------------------------------------------------------- materials

enum class TextureKind { kChecker, kNoise, kFbm, kBricks, kWoodStripes };

// One procedural layer; a material stacks layers at several scales (bricks at 0.25 m with fBm
// grime at 2 cm, say), each blending its colour over the result with `weight`.
struct TextureLayer {
  TextureKind kind = TextureKind::kChecker;
  double scale = 0.1;       // metres: checker square, noise cell, brick length, stripe period
  Vec3d color{0, 0, 0};     // the layer's second colour (linear RGB in [0, 1])
  double weight = 1.0;      // blend weight in [0, 1]
  int octaves = 4;          // fbm
  double lacunarity = 2.0;  // fbm: scale ratio between octaves
  double gain = 0.5;        // fbm: amplitude ratio between octaves
  double aspect = 0.5;      // bricks: brick height / length; wood: ring irregularity
  double mortar = 0.01;     // bricks: mortar width, metres
  std::uint32_t seed = 0;   // noise, fbm, wood
};

struct Specular {
  double exponent = 0;  // Blinn-Phong exponent
  double strength = 0;  // 0 = no highlight
};

struct Material {
  std::string name;
  Vec3d diffuse{0.8, 0.8, 0.8};
  std::vector<TextureLayer> texture;
  Specular specular;
  double mirror = 0;  // reflectance in [0, 1]; 0 = not a mirror
  // Glass: the fraction of light passing through (0 = opaque), bent by Snell's law with the
  // index of refraction `ior` (1 = a thin, unbending sheet).
  double transparency = 0;
  double ior = 1.0;
};

// ---------------------------------------------------------------- rooms

// An opening in wall `wall` of a room (the edge from floor[wall] to floor[wall + 1]), starting
// `offset` metres from floor[wall] along the wall. It also opens any wall of another room lying
// on the same line (a shared wall is declared once).
struct Doorway {
  std::size_t wall = 0;
  double offset = 0;
  double width = 0.9;
  double height = 2.0;
};

struct Room {
  std::string name;
  Polygon2 floor;  // counter-clockwise, metres
  double wall_height = 2.5;
  std::string wall_material, floor_material, ceiling_material;
  std::vector<Doorway> doorways;
};

// ---------------------------------------------------------------- fiducials, objects, lights

enum class TagFamily { kTag36h11, kTagStandard41h12 };
std::string_view TagFamilyName(TagFamily family);
int TagFamilySize(TagFamily family);  // number of codes: ids are 0 .. size-1

enum class Mount { kWall, kFree };

// Tag frame: origin at the tag centre, z the facing normal (out of the printed face), x to the
// right of a viewer facing the tag, y up the tag. pose = T_world_tag.
struct Fiducial {
  TagFamily family = TagFamily::kTag36h11;
  int id = 0;
  geom::SE3d pose;
  double size = 0.16;  // edge of the black square, metres
  Mount mount = Mount::kWall;
  // How far the printed face stands out of its wall (a mounting plate, a frame), metres: the
  // position is the face's centre, this far from the wall plane. 0 for a tag printed or glued
  // flat on the wall.
  double mount_depth = 0.0;
  Vec3d normal() const { return pose.rotate(Vec3d::UnitZ()); }
};

enum class Shape { kBox, kCylinder, kSphere, kMesh };

// How an object moves in a dynamic scene (scene files: an object's `motion` section,
// docs/scene-format.md). Its pose at scene time t (seconds) relative to its parent frame (the
// world, or the moving frame of the object named `parent`) is the keyframes' interpolation
// (linear on translation, slerp on rotation; held before the first and after the last key, or
// repeated with `period` when that is > 0), or Object::pose when there are no keys, then turned
// by spin_rate * t about spin_axis through the object's origin. Evaluated by ObjectPoseAt
// (motion.hpp).
struct PoseKey {
  double t = 0;     // seconds of scene time
  geom::SE3d pose;  // T_parent_object
};

struct Motion {
  std::string parent;         // "" = the world
  std::vector<PoseKey> keys;  // strictly increasing t
  double period = 0;          // > 0: the keys repeat every `period` seconds
  Vec3d spin_axis{0, 0, 1};   // unit, object frame
  double spin_rate = 0;       // radians per second

  // Whether the object's pose changes with time (keys or spin; a parent's motion aside).
  bool moves() const { return keys.size() > 1 || spin_rate != 0; }
  bool declared() const { return !parent.empty() || !keys.empty() || spin_rate != 0; }
};

// Object frame: box and cylinder stand on their base (origin at the centre of the base, z up);
// a sphere's origin is its centre; a mesh's vertices are in the object frame.
struct Object {
  std::string name;
  Shape shape = Shape::kBox;
  geom::SE3d pose;              // T_world_object; T_parent_object when motion.parent is set
                                // (SceneAt's copies: T_world_object)
  Vec3d size{1, 1, 1};          // box: full extents x, y, z
  double radius = 0.5;          // cylinder, sphere
  double height = 1.0;          // cylinder
  std::vector<Vec3d> vertices;  // mesh
  std::vector<std::array<int, 3>> faces;
  std::string material;
  bool close_up = false;  // an object for VDGM/VDTM close-ups
  bool obstacle = true;   // blocks the walkable region (at its pose at t = 0)
  Motion motion;          // dynamic scenes; Object::pose alone for a still object

  // Points whose convex hull bounds the object at Object::pose (box corners, a polygonal ring
  // for round ones).
  std::vector<Vec3d> HullPoints() const { return HullPoints(pose); }
  // The same with the object at T_world_object (a moving object's pose at some time).
  std::vector<Vec3d> HullPoints(const geom::SE3d& T_world_object) const;
};

enum class LightKind { kPoint, kArea };

struct Light {
  LightKind kind = LightKind::kPoint;
  Vec3d position{0, 0, 2.5};
  Vec3d color{1, 1, 1};
  double intensity = 10;   // point: radiant intensity scale; area: per square metre
  Vec3d normal{0, 0, -1};  // area: emitting side
  geom::Vec2d size{0, 0};  // area: width, height (metres)
};

struct Lighting {
  Vec3d ambient_color{1, 1, 1};
  double ambient_intensity = 0.1;
  std::vector<Light> lights;
};

// ---------------------------------------------------------------- proxy, walking

// Coarse polygonal model the host registers images against; may differ from truth on purpose.
struct Proxy {
  std::vector<Vec3d> vertices;
  std::vector<std::array<int, 3>> triangles;
};

struct Walkable {
  double margin = 0.3;  // clearance kept from walls and obstacles (derived region)
  // When `outer` is set the region is given explicitly: inside outer and outside every hole;
  // otherwise it is derived: the rooms minus obstacle footprints, shrunk by `margin`.
  Polygon2 outer;
  std::vector<Polygon2> holes;
  bool is_explicit() const { return !outer.empty(); }
};

struct WalkPath {
  std::vector<Vec2d> points;
  double speed = 0.3;  // m/s
};

// A part of the floor a capture covers at the paper's density (rows a few centimetres apart)
// while the rest gets the run's own spacing: where walkthroughs go (coverage::DenseArea).
struct DenseCaptureArea {
  std::string name;
  std::vector<Vec2d> area;    // a simple polygon
  double row_spacing = 0.05;  // metres
};

// Index of the first area holding `p` (boundary included), or areas.size() when none does:
// where a viewpoint counts when a capture is split into its dense parts and the rest.
std::size_t DenseCaptureAreaAt(const std::vector<DenseCaptureArea>& areas, const Vec2d& p);

// ---------------------------------------------------------------- the scene

struct Scene {
  std::string name;
  std::string file;  // where it was loaded from ("" when built in code)
  std::vector<Material> materials;
  std::vector<Room> rooms;
  std::vector<Fiducial> fiducials;
  std::vector<Object> objects;
  Lighting lighting;
  std::optional<Proxy> proxy;
  Walkable walkable;
  std::optional<WalkPath> walk_path;
  std::vector<DenseCaptureArea> dense_capture;
  Capabilities capabilities;
  // Location in the file of every field read, by path ("rooms[2].walls.height"), so later
  // checks can name the line.
  std::map<std::string, config::Location> locations;

  const Material* FindMaterial(const std::string& material_name) const;
  StagePlan Plan(std::span<const Stage> stages = AllStages()) const {
    return PlanStages(capabilities, stages);
  }
};

// Reads, parses and validates a scene file. Errors name file, line, column and field.
Result<Scene> LoadScene(const std::filesystem::path& path);
// The same from text in memory; `name` stands for the file name in messages and its folder is
// the base of relative mesh paths. With allow_external_files false (untrusted text, the
// fuzzer) a mesh `file` is an error instead of a read.
Result<Scene> ParseScene(std::string_view text, const std::string& name,
                         bool allow_external_files = true);

// Checks what the parser cannot check field by field: polygons simple, counter-clockwise and
// non-degenerate, names and (family, id) pairs unique, fiducials on a wall or inside a room,
// doorways inside their wall, material references resolved, the walk path walkable, the
// declared capabilities consistent with the content. kInvalidArgument listing every problem.
Status ValidateScene(const Scene& scene);

// Floor-plan queries on a scene (2-D, z ignored). Keeps a pointer to the scene, which must
// outlive it.
// What an object hides from a sight line: its convex footprint between two heights (a prism
// around the object, so round objects hide a little more than they are).
struct Occluder {
  Polygon2 footprint;  // convex, counter-clockwise
  double bottom_z = 0, top_z = 0;
};

class FloorPlan {
 public:
  explicit FloorPlan(const Scene& scene);

  // Wall pieces that block sight and motion: every room edge minus doorway openings.
  const std::vector<Segment>& walls() const { return walls_; }
  // Footprints (convex, counter-clockwise) of obstacle objects.
  const std::vector<Polygon2>& obstacles() const { return obstacles_; }
  // Every object as a prism that hides what is behind it (obstacles or not: a display case on
  // a plinth hides as well as a cabinet).
  const std::vector<Occluder>& occluders() const { return occluders_; }

  // Index of a room containing p (boundary included), or -1.
  int RoomAt(const Vec2d& p) const;
  // In the walkable region (closed: points exactly at the margin are walkable).
  bool IsWalkable(const Vec2d& p) const;
  // Whether the straight line between two floor points is clear of walls (SightLineClear).
  bool Visible(const Vec2d& a, const Vec2d& b) const;
  double DistanceToNearestWall(const Vec2d& p) const;

  // Box around the rooms from floor to the highest ceiling (and any fiducial or object
  // outside them); the environment diagonal is its diagonal's length, the scale against which
  // the error model reports bounds.
  Eigen::AlignedBox3d Bounds() const { return bounds_; }
  double EnvironmentDiagonal() const { return bounds_.isEmpty() ? 0.0 : bounds_.diagonal().norm(); }

 private:
  const Scene* scene_;
  std::vector<Segment> walls_;
  std::vector<Polygon2> obstacles_;
  std::vector<Occluder> occluders_;
  Eigen::AlignedBox3d bounds_;
};

// The proxy generated from the rooms' walls (minus doorways), floors and ceilings, shifted by
// `offset`; used for `proxy: {from_rooms: true}`.
Proxy ProxyFromRooms(const Scene& scene, const Vec3d& offset);

// A doorway as a floor segment on its wall's line, with its height. Doorways whose wall index
// is out of range or whose wall has zero length are left out.
struct DoorwayOpening {
  Vec2d a, b;
  double height = 0;
};
std::vector<DoorwayOpening> DoorwayOpenings(const Scene& scene);

}  // namespace soi::scene
