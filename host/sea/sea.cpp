#include "soi/host/sea/sea.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/core/atomic_file.hpp"
#include "soi/common/core/parallel.hpp"
#include "soi/common/dataset/crc32c.hpp"
#include "soi/common/image/metrics.hpp"

namespace soi::sea {
namespace {

double Seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

nlohmann::json ProxyToJson(const std::optional<scene::Proxy>& p) {
  if (!p) return nullptr;
  nlohmann::json v = nlohmann::json::array(), t = nlohmann::json::array();
  for (const auto& x : p->vertices) v.push_back({x.x(), x.y(), x.z()});
  for (const auto& x : p->triangles) t.push_back({x[0], x[1], x[2]});
  return {{"vertices", v}, {"triangles", t}};
}

Result<std::optional<scene::Proxy>> ProxyFromJson(const nlohmann::json& j,
                                                  const std::string& source) {
  if (j.is_null()) return std::optional<scene::Proxy>();
  const std::string where = source + ": metadata.proxy";
  if (!j.is_object() || !j.contains("vertices") || !j["vertices"].is_array() ||
      !j.contains("triangles") || !j["triangles"].is_array())
    return Corrupt(where + ": expected vertices and triangles");
  scene::Proxy p;
  for (const auto& v : j["vertices"]) {
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
        !v[2].is_number())
      return Corrupt(where + ".vertices: expected [x, y, z]");
    p.vertices.emplace_back(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
  }
  for (const auto& t : j["triangles"]) {
    if (!t.is_array() || t.size() != 3) return Corrupt(where + ".triangles: expected [a, b, c]");
    std::array<int, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      if (!t[static_cast<std::size_t>(k)].is_number_integer())
        return Corrupt(where + ".triangles: expected integers");
      tri[static_cast<std::size_t>(k)] = t[static_cast<std::size_t>(k)].get<int>();
      if (tri[static_cast<std::size_t>(k)] < 0 ||
          tri[static_cast<std::size_t>(k)] >= static_cast<int>(p.vertices.size()))
        return Corrupt(where + ".triangles: vertex index out of range");
    }
    p.triangles.push_back(tri);
  }
  return std::optional<scene::Proxy>(std::move(p));
}

image::Image Thumbnail(const image::Image& img, int side) {
  cv::Mat small;
  cv::resize(img.AsMat(), small, cv::Size(side, side), 0, 0, cv::INTER_AREA);
  auto r = image::Image::FromMat(small);
  return r.ok() ? std::move(*r) : image::Image();
}

// A part of a compression (CompressOptions::part_out): one JSON line (format, the tree's size,
// the groups, every blob's group, node, size and CRC32C, the residuals' offsets, the images'
// PSNR, the sums), then the blobs' bytes in that order.
constexpr const char* kPartFormat = "soi-sea-part";

struct PartBlob {
  std::size_t group = 0;
  std::int32_t node = kNoNode;
  std::vector<std::uint8_t> bytes;
};

struct Part {
  std::size_t nodes = 0, images = 0, begin = 0, end = 0;
  std::vector<PartBlob> blobs;
  std::vector<std::pair<std::int32_t, ProxyOffset>> offsets;
  std::vector<std::pair<std::uint32_t, double>> psnr;
  std::uint64_t reference_bytes = 0, residual_bytes = 0;
  std::size_t references = 0, residuals = 0, optimised = 0;
  double energy_before = 0, energy_after = 0;
};

Status WritePart(const std::filesystem::path& path, const Part& p) {
  nlohmann::json blobs = nlohmann::json::array(), offsets = nlohmann::json::array(),
                 psnr = nlohmann::json::array();
  for (const PartBlob& b : p.blobs)
    blobs.push_back({b.group, b.node, b.bytes.size(), dataset::Crc32c(b.bytes)});
  for (const auto& [node, off] : p.offsets) offsets.push_back({node, off.v});
  for (const auto& [image, value] : p.psnr)
    psnr.push_back({image, std::isfinite(value) ? nlohmann::json(value) : nlohmann::json()});
  const nlohmann::json head = {{"format", kPartFormat},
                               {"version", 1},
                               {"nodes", p.nodes},
                               {"images", p.images},
                               {"groups", {p.begin, p.end}},
                               {"blobs", blobs},
                               {"offsets", offsets},
                               {"psnr", psnr},
                               {"reference_bytes", p.reference_bytes},
                               {"residual_bytes", p.residual_bytes},
                               {"references", p.references},
                               {"residuals", p.residuals},
                               {"optimised", p.optimised},
                               {"energy_before", p.energy_before},
                               {"energy_after", p.energy_after}};
  std::string bytes = head.dump() + "\n";
  for (const PartBlob& b : p.blobs) bytes.append(b.bytes.begin(), b.bytes.end());
  return WriteFileAtomically(path, bytes);
}

Result<Part> ReadPart(const std::filesystem::path& path) {
  const std::string src = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(src + ": cannot be read");
  std::string line;
  if (!std::getline(in, line)) return Corrupt(src + ": empty");
  const nlohmann::json h = nlohmann::json::parse(line, nullptr, false);
  if (h.is_discarded() || !h.is_object() || h.value("format", "") != kPartFormat)
    return Corrupt(src + ": format: expected \"" + std::string(kPartFormat) + "\"");
  if (h.value("version", 0) != 1) return Unsupported(src + ": version: expected 1");
  Part p;
  try {
    p.nodes = h.at("nodes").get<std::size_t>();
    p.images = h.at("images").get<std::size_t>();
    p.begin = h.at("groups").at(0).get<std::size_t>();
    p.end = h.at("groups").at(1).get<std::size_t>();
    for (const auto& b : h.at("blobs")) {
      PartBlob pb;
      pb.group = b.at(0).get<std::size_t>();
      pb.node = b.at(1).get<std::int32_t>();
      const auto size = b.at(2).get<std::uint64_t>();
      if (size > (1u << 30)) return Corrupt(src + ": a blob of " + std::to_string(size) + " bytes");
      pb.bytes.resize(size);
      in.read(reinterpret_cast<char*>(pb.bytes.data()), static_cast<std::streamsize>(size));
      if (!in) return Corrupt(src + ": truncated in the blob of node " + std::to_string(pb.node));
      if (dataset::Crc32c(pb.bytes) != b.at(3).get<std::uint32_t>())
        return Corrupt(src + ": the blob of node " + std::to_string(pb.node) + " fails its CRC32C");
      p.blobs.push_back(std::move(pb));
    }
    for (const auto& o : h.at("offsets")) {
      ProxyOffset off;
      off.v = o.at(1).get<std::array<float, 6>>();
      p.offsets.emplace_back(o.at(0).get<std::int32_t>(), off);
    }
    for (const auto& q : h.at("psnr"))
      p.psnr.emplace_back(q.at(0).get<std::uint32_t>(),
                          q.at(1).is_null() ? INFINITY : q.at(1).get<double>());
    p.reference_bytes = h.at("reference_bytes").get<std::uint64_t>();
    p.residual_bytes = h.at("residual_bytes").get<std::uint64_t>();
    p.references = h.at("references").get<std::size_t>();
    p.residuals = h.at("residuals").get<std::size_t>();
    p.optimised = h.at("optimised").get<std::size_t>();
    p.energy_before = h.at("energy_before").get<double>();
    p.energy_after = h.at("energy_after").get<double>();
  } catch (const nlohmann::json::exception& e) {
    return Corrupt(src + ": " + e.what());
  }
  return p;
}

// The tree over the captured viewpoints (every work unit plans the same one).
Result<Tree> PlanTree(const CompressInput& in, CompressOptions opt) {
  const std::size_t n = in.poses.size();
  std::vector<geom::Vec2d> vp(n);
  for (std::size_t i = 0; i < n; ++i)
    vp[i] = {in.poses[i].translation().x(), in.poses[i].translation().y()};
  if (opt.tree.priority == CollapsePriority::kResidualEnergy) {
    // Thumbnails once; the energy of a pair is their plain difference there (the paper computes
    // energy at 128 x 128).
    std::vector<image::Image> thumbs(n);
    for (std::size_t i = 0; i < n; ++i) {
      SOI_ASSIGN_OR_RETURN(image::Image img, in.load(i));
      thumbs[i] = Thumbnail(img, opt.energy_size);
    }
    opt.tree.energy = [thumbs = std::move(thumbs)](std::uint32_t a, std::uint32_t b) {
      return ResidualEnergy(thumbs[a], thumbs[b]);
    };
  }
  return BuildTree(vp, opt.tree);
}

}  // namespace

Result<std::size_t> CountReferenceGroups(const CompressInput& in, const CompressOptions& opt) {
  SOI_RETURN_IF_ERROR(opt.Validate().WithContext("compress"));
  if (in.poses.empty()) return InvalidArgument("compress: no images");
  if (opt.tree.priority == CollapsePriority::kResidualEnergy && !in.load)
    return InvalidArgument("compress: no image loader");
  SOI_ASSIGN_OR_RETURN(Tree tree, PlanTree(in, opt));
  std::size_t groups = 0;
  for (const TreeNode& t : tree.nodes) groups += t.kind == NodeKind::kReference ? 1 : 0;
  return groups;
}

Status CompressOptions::Validate() const {
  if (tree.levels_per_reference < 1) return InvalidArgument("levels_per_reference must be >= 1");
  SOI_RETURN_IF_ERROR(codec.Validate().WithContext("codec"));
  if (threads < 1 || threads > 256) return InvalidArgument("threads must be 1..256");
  if (energy_size < 8 || energy_size > 4096) return InvalidArgument("energy_size must be 8..4096");
  if (!part_out.empty() && !from_parts.empty())
    return InvalidArgument("part_out and from_parts: a unit encodes or assembles, not both");
  if (!part_out.empty() && group_end != 0 && group_end <= group_begin)
    return InvalidArgument("group_begin..group_end: an empty range");
  return Status::Ok();
}

image::Image ValidMask(const camera::CameraModel& camera) {
  image::Image m(camera.width(), camera.height(), image::PixelFormat::kGray8);
  for (int y = 0; y < camera.height(); ++y) {
    for (int x = 0; x < camera.width(); ++x)
      m.row(y)[x] = camera.IsValid(Eigen::Vector2d(x, y)) ? 255 : 0;
  }
  return m;
}

Result<CompressSummary> Compress(const CompressInput& in, const CompressOptions& opt_in,
                                 const std::filesystem::path& out, ProgressReporter* progress) {
  const auto t0 = std::chrono::steady_clock::now();
  CompressOptions opt = opt_in;
  SOI_RETURN_IF_ERROR(opt.Validate().WithContext("compress"));
  const std::size_t n = in.poses.size();
  if (n == 0) return InvalidArgument("compress: no images");
  if (in.frame_numbers.size() != n)
    return InvalidArgument("compress: frame_numbers and poses differ in length");
  if (!in.load) return InvalidArgument("compress: no image loader");
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<camera::CameraModel> cam,
                       camera::CreateCameraModel(in.camera));
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<Predictor> predictor,
                       MakePredictor(opt.predictor, in.proxy));
  CompressSummary sum;
  sum.predictor = PredictorKindName(opt.predictor);
  sum.codec = CodecName(opt.codec.codec);
  if (opt.optimize && !predictor->uses_offsets()) {
    sum.notes.push_back(std::string("optimisation skipped: the ") + sum.predictor +
                        " predictor has no proxy offsets");
    opt.optimize = false;
  }

  SOI_ASSIGN_OR_RETURN(Tree tree, PlanTree(in, opt));
  sum.seconds_tree = Seconds(t0);

  std::vector<SeaNode> nodes(tree.nodes.size());
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    nodes[k].tree = tree.nodes[k];
    nodes[k].frame_number = in.frame_numbers[tree.nodes[k].image];
    nodes[k].T_world_camera = in.poses[tree.nodes[k].image];
  }
  // Work by reference: encode it, decode it, then every residual predicted from it. Each image
  // is loaded once and only one decoded reference per worker is held.
  std::vector<std::int32_t> refs;
  std::vector<std::vector<std::int32_t>> residuals_of(nodes.size());
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const TreeNode& t = nodes[k].tree;
    if (t.kind == NodeKind::kReference) refs.push_back(static_cast<std::int32_t>(k));
    if (t.kind == NodeKind::kResidual)
      residuals_of[static_cast<std::size_t>(t.image_node)].push_back(static_cast<std::int32_t>(k));
    if (t.kind == NodeKind::kPlaceholder) ++sum.placeholders;
  }
  // Top of the tree first, so the file starts with what a prefetcher reads first.
  std::stable_sort(refs.begin(), refs.end(), [&](std::int32_t a, std::int32_t b) {
    return nodes[static_cast<std::size_t>(a)].tree.level <
           nodes[static_cast<std::size_t>(b)].tree.level;
  });

  // The groups this call encodes: all, or a work unit's range; none when it assembles parts.
  const bool part_mode = !opt.part_out.empty(), assemble = !opt.from_parts.empty();
  std::size_t first = 0, last = refs.size();
  if (part_mode) {
    first = opt.group_begin;
    last = opt.group_end == 0 ? refs.size() : std::min(opt.group_end, refs.size());
    if (first >= last) {
      return InvalidArgument("compress: groups " + std::to_string(opt.group_begin) + ".." +
                             std::to_string(opt.group_end) + ": the tree has " +
                             std::to_string(refs.size()) + " reference groups");
    }
  }
  std::unique_ptr<SeaWriter> writer;
  if (!part_mode) {
    SOI_ASSIGN_OR_RETURN(writer, SeaWriter::Create(out));
  }
  Part part;
  part.nodes = nodes.size();
  part.images = n;
  part.begin = first;
  part.end = last;
  const image::Image mask = ValidMask(*cam);
  image::PsnrOptions po;
  po.mask = mask;
  sum.psnr.assign(n, 0);
  std::mutex mu;  // writer, nodes[].blob / offset, sums, the groups' blobs
  double energy_before = 0, energy_after = 0;
  std::size_t optimised = 0;
  // The blobs go into the file group by group in the order of `refs` (a reference, then its
  // residuals), whichever worker finishes first: the container's bytes do not depend on the
  // thread count or the timing. A group that finishes early waits in memory for the ones before.
  using GroupBlobs = std::vector<std::pair<std::int32_t, std::vector<std::uint8_t>>>;
  std::vector<GroupBlobs> finished(refs.size());
  std::vector<bool> is_finished(refs.size(), false);
  std::size_t next_write = first;
  auto write_finished = [&]() -> Status {  // under mu
    for (; next_write < last && is_finished[next_write]; ++next_write) {
      for (auto& [node, bytes] : finished[next_write]) {
        if (writer) {
          SOI_ASSIGN_OR_RETURN(nodes[static_cast<std::size_t>(node)].blob,
                               writer->AddBlob(node, bytes));
        } else {
          part.blobs.push_back({next_write, node, std::move(bytes)});
        }
      }
      GroupBlobs().swap(finished[next_write]);
    }
    return Status::Ok();
  };

  if (assemble) {
    std::vector<std::string> owner(refs.size());
    for (const std::filesystem::path& path : opt.from_parts) {
      SOI_ASSIGN_OR_RETURN(Part pt, ReadPart(path));
      const std::string src = path.string();
      if (pt.nodes != nodes.size() || pt.images != n) {
        return InvalidArgument(src + ": a part of another tree (" + std::to_string(pt.nodes) +
                               " nodes, " + std::to_string(pt.images) + " images; this one " +
                               std::to_string(nodes.size()) + " and " + std::to_string(n) + ")");
      }
      if (pt.begin >= pt.end || pt.end > refs.size())
        return Corrupt(src + ": groups " + std::to_string(pt.begin) + ".." +
                       std::to_string(pt.end) + " outside the tree's " +
                       std::to_string(refs.size()));
      for (std::size_t g = pt.begin; g < pt.end; ++g) {
        if (!owner[g].empty())
          return InvalidArgument(src + ": group " + std::to_string(g) + " is in " + owner[g] +
                                 " too");
        owner[g] = src;
        is_finished[g] = true;
      }
      for (PartBlob& b : pt.blobs) {
        const bool belongs =
            b.group >= pt.begin && b.group < pt.end &&
            (b.node == refs[b.group] ||
             std::count(residuals_of[static_cast<std::size_t>(refs[b.group])].begin(),
                        residuals_of[static_cast<std::size_t>(refs[b.group])].end(), b.node) == 1);
        if (!belongs)
          return Corrupt(src + ": node " + std::to_string(b.node) + " is not of group " +
                         std::to_string(b.group));
        finished[b.group].emplace_back(b.node, std::move(b.bytes));
      }
      for (const auto& [node, off] : pt.offsets) {
        if (node < 0 || static_cast<std::size_t>(node) >= nodes.size())
          return Corrupt(src + ": offsets: no node " + std::to_string(node));
        nodes[static_cast<std::size_t>(node)].offset = off;
      }
      for (const auto& [image, value] : pt.psnr) {
        if (image >= n) return Corrupt(src + ": psnr: no image " + std::to_string(image));
        sum.psnr[image] = value;
      }
      sum.reference_bytes += pt.reference_bytes;
      sum.residual_bytes += pt.residual_bytes;
      sum.references += pt.references;
      sum.residuals += pt.residuals;
      optimised += pt.optimised;
      energy_before += pt.energy_before;
      energy_after += pt.energy_after;
    }
    for (std::size_t g = 0; g < refs.size(); ++g) {
      if (owner[g].empty()) {
        std::size_t e = g;
        while (e < refs.size() && owner[e].empty()) ++e;
        return NotFound("compress: groups " + std::to_string(g) + ".." + std::to_string(e) +
                        " are in none of the " + std::to_string(opt.from_parts.size()) + " parts");
      }
    }
    SOI_RETURN_IF_ERROR(write_finished());
  }
  const Status failed =
      ParallelFor(assemble ? 0 : last - first, opt.threads, [&](int, std::size_t i) -> Status {
        const std::size_t g = first + i;
        const std::int32_t r = refs[g];
        SeaNode& rn = nodes[static_cast<std::size_t>(r)];
        SOI_ASSIGN_OR_RETURN(image::Image ref_img, in.load(rn.tree.image));
        if (ref_img.width() != cam->width() || ref_img.height() != cam->height() ||
            ref_img.format() != image::PixelFormat::kRgb8) {
          return InvalidArgument("image " + std::to_string(rn.tree.image) + ": not RGB8 of " +
                                 std::to_string(cam->width()) + "x" +
                                 std::to_string(cam->height()));
        }
        SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> ref_bytes, EncodeImage(ref_img, opt.codec));
        SOI_ASSIGN_OR_RETURN(image::Image ref_dec,
                             DecodeImage(ref_bytes, opt.codec.codec, cam->width(), cam->height()));
        SOI_ASSIGN_OR_RETURN(image::PsnrResult rp, image::ComputePsnr(ref_dec, ref_img, po));
        GroupBlobs group;
        {
          std::lock_guard lock(mu);
          sum.reference_bytes += ref_bytes.size();
          sum.psnr[rn.tree.image] = rp.psnr;
          ++sum.references;
        }
        group.emplace_back(r, std::move(ref_bytes));
        if (progress) progress->Add();
        const View src_view{cam.get(), rn.T_world_camera};
        image::Image pred;
        for (std::int32_t s : residuals_of[static_cast<std::size_t>(r)]) {
          SeaNode& sn = nodes[static_cast<std::size_t>(s)];
          SOI_ASSIGN_OR_RETURN(image::Image target, in.load(sn.tree.image));
          const View dst_view{cam.get(), sn.T_world_camera};
          ProxyOffset off;
          double eb = 0, ea = 0;
          if (opt.optimize) {
            SOI_ASSIGN_OR_RETURN(off, OptimizeOffset(*predictor, ref_dec, src_view, target,
                                                     dst_view, opt.search, &eb, &ea));
          }
          SOI_RETURN_IF_ERROR(predictor->Predict(ref_dec, src_view, dst_view, off, &pred));
          SOI_ASSIGN_OR_RETURN(image::Image res, ResidualOf(target, pred));
          SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> bytes, EncodeImage(res, opt.codec));
          SOI_ASSIGN_OR_RETURN(image::Image res_dec,
                               DecodeImage(bytes, opt.codec.codec, cam->width(), cam->height()));
          SOI_ASSIGN_OR_RETURN(image::Image dec, AddResidual(pred, res_dec));
          SOI_ASSIGN_OR_RETURN(image::PsnrResult p, image::ComputePsnr(dec, target, po));
          std::lock_guard lock(mu);
          sn.offset = off;
          sum.residual_bytes += bytes.size();
          group.emplace_back(s, std::move(bytes));
          sum.psnr[sn.tree.image] = p.psnr;
          ++sum.residuals;
          if (opt.optimize) {
            energy_before += eb;
            energy_after += ea;
            ++optimised;
          }
          if (progress) progress->Add();
        }
        std::lock_guard lock(mu);
        finished[g] = std::move(group);
        is_finished[g] = true;
        return write_finished();
      });
  SOI_RETURN_IF_ERROR(failed.WithContext("compress"));
  if (next_write != last) return Internal("compress: not every reference group was written");
  if (part_mode) {
    // The residuals' offsets and the images' PSNR of this unit's groups go with its blobs.
    for (std::size_t g = first; g < last; ++g) {
      const std::int32_t r = refs[g];
      part.psnr.emplace_back(nodes[static_cast<std::size_t>(r)].tree.image,
                             sum.psnr[nodes[static_cast<std::size_t>(r)].tree.image]);
      for (std::int32_t k : residuals_of[static_cast<std::size_t>(r)]) {
        const SeaNode& sn = nodes[static_cast<std::size_t>(k)];
        part.offsets.emplace_back(k, sn.offset);
        part.psnr.emplace_back(sn.tree.image, sum.psnr[sn.tree.image]);
      }
    }
    part.reference_bytes = sum.reference_bytes;
    part.residual_bytes = sum.residual_bytes;
    part.references = sum.references;
    part.residuals = sum.residuals;
    part.optimised = optimised;
    part.energy_before = energy_before;
    part.energy_after = energy_after;
    SOI_RETURN_IF_ERROR(WritePart(opt.part_out, part));
    sum.images = n;
    sum.nodes = nodes.size();
    sum.depth = tree.depth;
    sum.seconds_total = Seconds(t0);
    return sum;
  }

  SeaHeader h;
  h.codec = opt.codec.codec;
  h.predictor = opt.predictor;
  h.levels_per_reference = static_cast<std::uint16_t>(opt.tree.levels_per_reference);
  h.width = static_cast<std::uint32_t>(cam->width());
  h.height = static_cast<std::uint32_t>(cam->height());
  h.root = tree.root;
  nlohmann::json meta = {
      {"format", "soi-sea"},
      {"camera", camera::CameraSpecToJson(in.camera)},
      {"proxy", ProxyToJson(in.proxy)},
      {"predictor", sum.predictor},
      {"codec", {{"name", sum.codec}, {"quality", opt.codec.quality}}},
      {"levels_per_reference", opt.tree.levels_per_reference},
      {"priority", opt.tree.priority == CollapsePriority::kInverseDistance ? "distance" : "energy"},
      {"optimize", opt.optimize},
      {"images", n},
      {"source", in.source}};
  SOI_RETURN_IF_ERROR(writer->Finish(h, nodes, meta));
  sum.images = n;
  sum.nodes = nodes.size();
  sum.depth = tree.depth;
  std::error_code ec;
  sum.file_bytes = std::filesystem::file_size(out, ec);
  sum.raw_bytes = static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(cam->width()) *
                  static_cast<std::uint64_t>(cam->height()) * 3;
  double total = 0;
  sum.min_psnr = INFINITY;
  for (double p : sum.psnr) {
    total += std::isfinite(p) ? p : 99.0;
    sum.min_psnr = std::min(sum.min_psnr, p);
  }
  sum.mean_psnr = total / static_cast<double>(n);
  if (optimised) {
    sum.mean_energy_before = energy_before / static_cast<double>(optimised);
    sum.mean_energy_after = energy_after / static_cast<double>(optimised);
  }
  sum.seconds_total = Seconds(t0);
  return sum;
}

// ---------------------------------------------------------------- decoding

Result<std::unique_ptr<SeaDecoder>> SeaDecoder::Create(const SeaDirectory& dir) {
  std::unique_ptr<SeaDecoder> d(new SeaDecoder());
  d->dir_ = &dir;
  const nlohmann::json& m = dir.metadata();
  if (!m.contains("camera")) return Corrupt(dir.source() + ": metadata has no camera");
  auto parsed_spec = camera::CameraSpecFromJson(m["camera"], dir.source() + ": metadata.camera");
  // A container's metadata is machine-written: a bad camera in it is corruption.
  if (!parsed_spec.ok()) return Corrupt(parsed_spec.status().message());
  const camera::CameraSpec spec = std::move(parsed_spec.value());
  auto cam = camera::CreateCameraModel(spec);
  if (!cam.ok()) return Corrupt(dir.source() + ": metadata.camera: " + cam.status().message());
  d->camera_ = std::move(*cam);
  if (d->camera_->width() != static_cast<int>(dir.header().width) ||
      d->camera_->height() != static_cast<int>(dir.header().height))
    return Corrupt(dir.source() + ": metadata.camera size differs from the header's image size");
  SOI_ASSIGN_OR_RETURN(std::optional<scene::Proxy> proxy,
                       ProxyFromJson(m.value("proxy", nlohmann::json()), dir.source()));
  auto pred = MakePredictor(dir.header().predictor, proxy);
  if (!pred.ok()) return pred.status().WithContext(dir.source());
  d->predictor_ = std::move(*pred);
  return d;
}

Result<image::Image> SeaDecoder::DecodeReference(std::int32_t node,
                                                 std::span<const std::uint8_t> blob) const {
  if (node < 0 || static_cast<std::size_t>(node) >= dir_->nodes().size())
    return InvalidArgument(dir_->source() + ": no node " + std::to_string(node));
  const SeaNode& s = dir_->node(node);
  if (s.tree.kind != NodeKind::kReference) {
    return InvalidArgument(dir_->source() + ": node " + std::to_string(node) + " is a " +
                           NodeKindName(s.tree.kind) + ", not a reference");
  }
  SOI_RETURN_IF_ERROR(dir_->CheckBlob(s.blob, blob));
  auto img = DecodeImage(blob, dir_->header().codec, camera_->width(), camera_->height());
  if (!img.ok()) {
    return img.status().WithContext(dir_->source() + ": node " + std::to_string(node) +
                                    " (reference)");
  }
  return img;
}

Result<image::Image> SeaDecoder::DecodeResidual(std::int32_t node, const image::Image& reference,
                                                std::span<const std::uint8_t> blob) const {
  if (node < 0 || static_cast<std::size_t>(node) >= dir_->nodes().size())
    return InvalidArgument(dir_->source() + ": no node " + std::to_string(node));
  const SeaNode& s = dir_->node(node);
  const std::string where = dir_->source() + ": node " + std::to_string(node) + " (residual)";
  if (s.tree.kind != NodeKind::kResidual) {
    return InvalidArgument(dir_->source() + ": node " + std::to_string(node) + " is a " +
                           NodeKindName(s.tree.kind) + ", not a residual");
  }
  SOI_RETURN_IF_ERROR(dir_->CheckBlob(s.blob, blob));
  auto res = DecodeImage(blob, dir_->header().codec, camera_->width(), camera_->height());
  if (!res.ok()) return res.status().WithContext(where);
  const SeaNode& r = dir_->node(s.tree.image_node);
  image::Image pred;
  SOI_RETURN_IF_ERROR(predictor_
                          ->Predict(reference, View{camera_.get(), r.T_world_camera},
                                    View{camera_.get(), s.T_world_camera}, s.offset, &pred)
                          .WithContext(where));
  auto out = AddResidual(pred, *res);
  if (!out.ok()) return out.status().WithContext(where);
  return out;
}

std::vector<std::int32_t> SeaDecoder::BlobsFor(std::int32_t node) const {
  if (node < 0 || static_cast<std::size_t>(node) >= dir_->nodes().size()) return {};
  const SeaNode* s = &dir_->node(node);
  if (s->tree.kind == NodeKind::kPlaceholder) s = &dir_->node(s->tree.image_node);
  if (s->tree.kind == NodeKind::kReference) return {s->blob};
  return {dir_->node(s->tree.image_node).blob, s->blob};
}

Result<image::Image> SeaDecoder::DecodeNode(std::int32_t node, const BlobFetch& fetch) const {
  if (node < 0 || static_cast<std::size_t>(node) >= dir_->nodes().size())
    return InvalidArgument(dir_->source() + ": no node " + std::to_string(node));
  std::int32_t k = node;
  if (dir_->node(k).tree.kind == NodeKind::kPlaceholder) k = dir_->node(k).tree.image_node;
  const SeaNode& s = dir_->node(k);
  if (s.tree.kind == NodeKind::kReference) {
    SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> b, fetch(s.blob));
    return DecodeReference(k, b);
  }
  SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> rb, fetch(dir_->node(s.tree.image_node).blob));
  SOI_ASSIGN_OR_RETURN(image::Image ref, DecodeReference(s.tree.image_node, rb));
  SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> b, fetch(s.blob));
  return DecodeResidual(k, ref, b);
}

}  // namespace soi::sea
