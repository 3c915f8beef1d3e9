// Surveyed fiducial maps: YAML <-> FiducialSurvey (survey.hpp, docs/fiducial-map.md).
#include "soi/common/fiducial/survey.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <sstream>

#include "soi/common/config/yaml.hpp"

namespace soi::fiducial {
namespace {

using config::Node;
using config::NumberSpec;

constexpr double kDeg = M_PI / 180.0;
// A building has tens to hundreds of tags; the bound keeps a hostile file from allocating
// without limit.
constexpr std::size_t kMaxFiducials = 100000;

Result<FiducialSurvey> Read(const config::Document& doc, const std::string& name) {
  SOI_RETURN_IF_ERROR(doc.CheckFormatVersion({kFiducialSurveyFormatVersion}).status());
  const Node root = doc.root();
  root.ExpectMap(
      {"format_version", "name", "scene", "sigma_position_m", "sigma_normal_deg", "fiducials"});
  FiducialSurvey s;
  s.name = root.String("name", std::filesystem::path(name).stem().string());
  s.scene = root.String("scene", "");
  // A survey that states no accuracy is not one the bundle can weigh: both sigmas are required.
  s.sigma_position_m = root.Number("sigma_position_m", NumberSpec::Positive("metres"));
  s.sigma_normal_deg = root.Number("sigma_normal_deg", NumberSpec::Positive("degrees"));
  static constexpr std::string_view kOwnKeys[] = {"sigma_position_m", "sigma_normal_deg"};
  for (const Node& n :
       root.Required("fiducials", "the list of surveyed tags").Elements(1, kMaxFiducials)) {
    SurveyedFiducial f;
    f.tag = scene::ReadFiducial(n, kOwnKeys);
    if (!n.IsMap()) continue;
    f.sigma_position_m =
        n.Number("sigma_position_m", NumberSpec::Positive("metres"), s.sigma_position_m);
    f.sigma_rotation_rad =
        n.Number("sigma_normal_deg", NumberSpec::Positive("degrees"), s.sigma_normal_deg) * kDeg;
    for (std::size_t i = 0; i < s.fiducials.size(); ++i) {
      const scene::Fiducial& g = s.fiducials[i].tag;
      if (g.family == f.tag.family && g.id == f.tag.id) {
        n["id"].Error(fmt::format("{} {} is listed twice (also fiducials[{}])",
                                  scene::TagFamilyName(g.family), g.id, i));
      }
    }
    s.fiducials.push_back(f);
  }
  SOI_RETURN_IF_ERROR(doc.status());
  // The tracker's own checks (finite poses, ids in range) with the map's messages.
  SOI_RETURN_IF_ERROR(s.Map().status());
  return s;
}

}  // namespace

std::vector<scene::Fiducial> FiducialSurvey::Tags() const {
  std::vector<scene::Fiducial> out;
  out.reserve(fiducials.size());
  for (const SurveyedFiducial& f : fiducials) out.push_back(f.tag);
  return out;
}

int FiducialSurvey::Find(scene::TagFamily family, int id) const {
  for (std::size_t i = 0; i < fiducials.size(); ++i) {
    if (fiducials[i].tag.family == family && fiducials[i].tag.id == id) return static_cast<int>(i);
  }
  return -1;
}

Result<FiducialSurvey> LoadFiducialSurvey(const std::filesystem::path& path) {
  SOI_ASSIGN_OR_RETURN(config::Document doc, config::Document::LoadFile(path));
  return Read(doc, path.string());
}

Result<FiducialSurvey> ParseFiducialSurvey(std::string_view text, const std::string& name) {
  SOI_ASSIGN_OR_RETURN(config::Document doc, config::Document::LoadString(text, name));
  return Read(doc, name);
}

std::string FiducialSurveyYaml(const FiducialSurvey& survey) {
  // Names and scene as YAML double-quoted scalars (yaml-cpp's emitter escapes them), so any
  // text reads back.
  auto quoted = [](const std::string& text) {
    YAML::Emitter e;
    e << YAML::DoubleQuoted << text;
    return std::string(e.c_str());
  };
  std::ostringstream y;
  y << "# A surveyed fiducial map (docs/fiducial-map.md): each tag's position and facing as\n"
    << "# measured, with the survey's stated 1-sigma accuracy.\n"
    << "format_version: " << kFiducialSurveyFormatVersion << "\n"
    << "name: " << quoted(survey.name) << "\n";
  if (!survey.scene.empty()) y << "scene: " << quoted(survey.scene) << "\n";
  y << fmt::format("sigma_position_m: {:g}\nsigma_normal_deg: {:g}\nfiducials:\n",
                   survey.sigma_position_m, survey.sigma_normal_deg);
  for (const SurveyedFiducial& f : survey.fiducials) {
    const geom::Vec3d p = f.tag.pose.translation();
    const geom::Vec3d n = f.tag.normal();
    y << fmt::format("  - {{family: {}, id: {}, position: [{:.4f}, {:.4f}, {:.4f}], ",
                     scene::TagFamilyName(f.tag.family), f.tag.id, p.x(), p.y(), p.z());
    // The normal says it all for a tag mounted upright; one turned in its plane needs the
    // quaternion, or its corners would read back in the wrong order.
    const Eigen::Quaterniond upright = scene::TagPoseFromNormal(p, n).rotation();
    const Eigen::Quaterniond& q = f.tag.pose.rotation();
    if (upright.angularDistance(q) < 1e-6) {
      y << fmt::format("normal: [{:.6f}, {:.6f}, {:.6f}]", n.x(), n.y(), n.z());
    } else {
      y << fmt::format("quaternion: [{:.8f}, {:.8f}, {:.8f}, {:.8f}]", q.w(), q.x(), q.y(), q.z());
    }
    y << fmt::format(", size: {:g}", f.tag.size);
    if (f.tag.mount == scene::Mount::kFree) y << ", mount: free";
    if (f.tag.mount_depth > 0) y << fmt::format(", mount_depth: {:g}", f.tag.mount_depth);
    if (f.sigma_position_m != survey.sigma_position_m) {
      y << fmt::format(", sigma_position_m: {:g}", f.sigma_position_m);
    }
    if (std::abs(f.sigma_rotation_rad / kDeg - survey.sigma_normal_deg) > 1e-12) {
      y << fmt::format(", sigma_normal_deg: {:g}", f.sigma_rotation_rad / kDeg);
    }
    y << "}\n";
  }
  return y.str();
}

nlohmann::json FiducialSurvey::MetadataFiducials() const {
  nlohmann::json fids = nlohmann::json::array();
  for (const SurveyedFiducial& sf : fiducials) {
    const scene::Fiducial& f = sf.tag;
    const geom::Vec3d p = f.pose.translation();
    const Eigen::Quaterniond& q = f.pose.rotation();
    fids.push_back({{"family", scene::TagFamilyName(f.family)},
                    {"id", f.id},
                    {"size", f.size},
                    {"position", {p.x(), p.y(), p.z()}},
                    {"quaternion", {q.w(), q.x(), q.y(), q.z()}},
                    {"sigma_position_m", sf.sigma_position_m},
                    {"sigma_rotation_rad", sf.sigma_rotation_rad}});
  }
  return fids;
}

}  // namespace soi::fiducial
