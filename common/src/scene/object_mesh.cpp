#include "soi/common/scene/object_mesh.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <system_error>

namespace soi::scene {

Result<TriangleMesh> ObjectMeshLocal(const Object& o) {
  TriangleMesh m;
  auto& v = m.vertices;
  auto& f = m.faces;
  switch (o.shape) {
    case Shape::kBox: {
      for (int i = 0; i < 8; ++i) {
        v.emplace_back((i & 1 ? 0.5 : -0.5) * o.size.x(), (i & 2 ? 0.5 : -0.5) * o.size.y(),
                       i & 4 ? o.size.z() : 0.0);
      }
      static constexpr int kFaces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6},
                                            {0, 1, 4}, {1, 5, 4}, {2, 6, 3}, {3, 6, 7},
                                            {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
      for (const auto& t : kFaces) f.push_back({t[0], t[1], t[2]});
      break;
    }
    case Shape::kCylinder: {
      const int n = kCylinderSegments;
      for (int i = 0; i < n; ++i) {
        const double a = 2 * M_PI * i / n;
        v.emplace_back(o.radius * std::cos(a), o.radius * std::sin(a), 0.0);
        v.emplace_back(o.radius * std::cos(a), o.radius * std::sin(a), o.height);
      }
      const int bottom = static_cast<int>(v.size());
      v.emplace_back(0, 0, 0);
      v.emplace_back(0, 0, o.height);
      for (int i = 0; i < n; ++i) {
        const int b0 = 2 * i, b1 = 2 * ((i + 1) % n);
        f.push_back({b0, b1, b1 + 1});
        f.push_back({b0, b1 + 1, b0 + 1});
        f.push_back({bottom, b1, b0});
        f.push_back({bottom + 1, b0 + 1, b1 + 1});
      }
      break;
    }
    case Shape::kSphere: {
      const int rings = kSphereRings, segs = kSphereSegments;
      for (int i = 0; i <= rings; ++i) {
        const double lat = -M_PI / 2 + M_PI * i / rings;
        for (int j = 0; j < segs; ++j) {
          const double lon = 2 * M_PI * j / segs;
          v.emplace_back(o.radius * std::cos(lat) * std::cos(lon),
                         o.radius * std::cos(lat) * std::sin(lon), o.radius * std::sin(lat));
        }
      }
      for (int i = 0; i < rings; ++i) {
        for (int j = 0; j < segs; ++j) {
          const int a = i * segs + j, b = i * segs + (j + 1) % segs;
          const int c = a + segs, d = b + segs;
          if (i > 0) f.push_back({a, b, d});
          if (i + 1 < rings) f.push_back({a, d, c});
        }
      }
      break;
    }
    case Shape::kMesh: {
      v = o.vertices;
      const int nv = static_cast<int>(o.vertices.size());
      for (std::size_t k = 0; k < o.faces.size(); ++k) {
        for (int i : o.faces[k]) {
          if (i < 0 || i >= nv) {
            return InvalidArgument("faces[" + std::to_string(k) + "]: vertex index " +
                                   std::to_string(i) + " out of range (" + std::to_string(nv) +
                                   " vertices)");
          }
        }
      }
      f = o.faces;
      break;
    }
  }
  return m;
}

std::vector<Vec3d> VertexNormals(const TriangleMesh& m) {
  std::vector<Vec3d> n(m.vertices.size(), Vec3d::Zero());
  for (const auto& f : m.faces) {
    const Vec3d& a = m.vertices[static_cast<std::size_t>(f[0])];
    const Vec3d c = (m.vertices[static_cast<std::size_t>(f[1])] - a)
                        .cross(m.vertices[static_cast<std::size_t>(f[2])] - a);
    for (int i : f) n[static_cast<std::size_t>(i)] += c;
  }
  for (Vec3d& v : n)
    if (v.norm() > 0) v.normalize();
  return n;
}

std::pair<Vec3d, Vec3d> Bounds(const TriangleMesh& m) {
  if (m.vertices.empty()) return {Vec3d::Zero(), Vec3d::Zero()};
  Vec3d lo = m.vertices[0], hi = lo;
  for (const Vec3d& p : m.vertices) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {lo, hi};
}

Result<TriangleMesh> ObjectMeshWorld(const Object& o) {
  SOI_ASSIGN_OR_RETURN(TriangleMesh m, ObjectMeshLocal(o));
  for (Vec3d& p : m.vertices) p = o.pose * p;
  return m;
}

// Wavefront OBJ subset: "v x y z" and "f i j k ..." (1-based or negative indices, "i/t/n"
// forms); polygons are fanned. Other records (vn, vt, o, g, usemtl, s) are ignored.
Result<TriangleMesh> ReadObj(const std::filesystem::path& path) {
  TriangleMesh o;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return NotFound(path.string() + ": no such mesh file");
  if (std::filesystem::file_size(path, ec) > (64u << 20)) {
    return InvalidArgument(path.string() + ": mesh file larger than 64 MiB");
  }
  std::ifstream in(path);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string tag;
    if (!(ls >> tag) || tag[0] == '#') continue;
    if (tag == "v") {
      double x = 0, y = 0, z = 0;
      if (!(ls >> x >> y >> z)) {
        return ParseError(fmt::format("{}:{}: expected 'v x y z'", path.string(), line_no));
      }
      o.vertices.emplace_back(x, y, z);
    } else if (tag == "f") {
      std::vector<int> idx;
      std::string tok;
      while (ls >> tok) {
        int i = 0;
        const auto [ptr, err] = std::from_chars(tok.data(), tok.data() + tok.size(), i);
        const int n = static_cast<int>(o.vertices.size());
        const int resolved = i < 0 ? n + i : i - 1;
        if (err != std::errc() || (ptr != tok.data() + tok.size() && *ptr != '/') || i == 0 ||
            resolved < 0 || resolved >= n) {
          return ParseError(
              fmt::format("{}:{}: face vertex '{}' is not an index of the {} "
                          "vertices so far",
                          path.string(), line_no, tok, n));
        }
        idx.push_back(resolved);
      }
      if (idx.size() < 3) {
        return ParseError(
            fmt::format("{}:{}: a face needs at least 3 vertices", path.string(), line_no));
      }
      for (std::size_t k = 1; k + 1 < idx.size(); ++k)
        o.faces.push_back({idx[0], idx[k], idx[k + 1]});
    }
  }
  if (o.faces.empty()) return ParseError(path.string() + ": no faces");
  return o;
}

Status WriteObj(const std::filesystem::path& path, const TriangleMesh& mesh) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) return IoError("cannot write " + tmp.string());
    out.precision(9);
    for (const Vec3d& p : mesh.vertices)
      out << "v " << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
    for (const auto& t : mesh.faces)
      out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
    if (!out.flush()) return IoError("cannot write " + tmp.string());
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    return IoError("cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message());
  return Status::Ok();
}

}  // namespace soi::scene
