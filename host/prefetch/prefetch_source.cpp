#include "soi/host/prefetch/prefetch_source.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "soi/host/prefetch/sea_tree.hpp"

namespace soi::prefetch {

DecodeFn SeaImageDecoder(const sea::SeaDirectory& directory, const sea::SeaDecoder& decoder) {
  return [&directory, &decoder](std::int32_t node, std::span<const std::uint8_t> bytes,
                                const DecodedImage& reference) -> Result<DecodedImage> {
    const sea::TreeNode& t = directory.node(node).tree;
    if (t.kind == sea::NodeKind::kReference) {
      SOI_ASSIGN_OR_RETURN(image::Image img, decoder.DecodeReference(node, bytes));
      return DecodedImage(std::make_shared<const image::Image>(std::move(img)));
    }
    if (t.kind != sea::NodeKind::kResidual) {
      return InvalidArgument(directory.source() + ": node " + std::to_string(node) +
                             " is a placeholder and has no blob to decode");
    }
    if (!reference) {
      return FailedPrecondition(directory.source() + ": residual node " + std::to_string(node) +
                                " needs its reference node " + std::to_string(t.image_node) +
                                " decoded, and it is not resident");
    }
    const auto& ref = *static_cast<const image::Image*>(reference.get());
    SOI_ASSIGN_OR_RETURN(image::Image img, decoder.DecodeResidual(node, ref, bytes));
    return DecodedImage(std::make_shared<const image::Image>(std::move(img)));
  };
}

// ------------------------------------------------------------------------------ PrefetchedSea

Result<std::unique_ptr<PrefetchedSea>> PrefetchedSea::Open(const std::filesystem::path& path,
                                                           const PrefetchedSeaOptions& options,
                                                           Clock& clock) {
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<sea::ByteSource> source, sea::OpenFileSource(path));
  return Open(std::shared_ptr<sea::ByteSource>(std::move(source)), options, clock);
}

Result<std::unique_ptr<PrefetchedSea>> PrefetchedSea::Open(std::shared_ptr<sea::ByteSource> source,
                                                           const PrefetchedSeaOptions& options,
                                                           Clock& clock) {
  if (std::isnan(options.bytes_per_second)) {
    return InvalidArgument("prefetched sea: bytes_per_second is not a number");
  }
  std::unique_ptr<PrefetchedSea> s(new PrefetchedSea());
  SOI_ASSIGN_OR_RETURN(s->file_, sea::SeaFile::Open(source));
  const sea::SeaDirectory& dir = s->file_->directory();
  SOI_ASSIGN_OR_RETURN(s->decoder_, sea::SeaDecoder::Create(dir));
  for (const sea::SeaNode& n : dir.nodes()) {
    if (n.blob == sea::kNoNode) continue;  // a placeholder shows its ancestor's image
    render::SourceNode sn;
    sn.id = n.tree.image;
    sn.T_world_camera = n.T_world_camera;
    sn.plane_position = n.tree.position;
    s->index_[sn.id] = s->nodes_.size();
    s->nodes_.push_back(sn);
  }
  BandwidthReader::Options ro;
  ro.bytes_per_second = options.bytes_per_second;
  SOI_ASSIGN_OR_RETURN(auto reader, BandwidthReader::Create(std::move(source), ro, clock));
  SOI_ASSIGN_OR_RETURN(s->prefetcher_,
                       Prefetcher::Create(FromSeaDirectory(dir), std::move(reader),
                                          SeaBlobDecoder(dir, SeaImageDecoder(dir, *s->decoder_)),
                                          options.prefetcher, clock));
  return s;
}

PrefetchedSea::~PrefetchedSea() {
  prefetcher_.reset();  // joins the thread before the decoder it calls goes
}

const render::SourceNode* PrefetchedSea::node_of(nav::SampleId id) const {
  auto it = index_.find(id);
  return it == index_.end() ? nullptr : &nodes_[it->second];
}

// ------------------------------------------------------------------------------ ImageCutStates

int TreeDepth(const sea::SeaDirectory& directory) {
  int depth = 0;
  for (const sea::SeaNode& n : directory.nodes()) depth = std::max<int>(depth, n.tree.level);
  return depth;
}

std::vector<ImageCutState> ImageCutStates(const PrefetchedSea& sea) {
  const sea::SeaDirectory& dir = sea.directory();
  std::vector<ImageCutState> out(dir.image_count());
  const std::vector<sea::SeaNode>& nodes = dir.nodes();
  for (const sea::SeaNode& n : nodes) {
    if (n.tree.leaf() && n.tree.image < out.size()) out[n.tree.image].leaf_level = n.tree.level;
  }
  for (const std::int32_t k : sea.prefetcher().Resident()) {
    if (k < 0 || static_cast<std::size_t>(k) >= nodes.size()) continue;
    const sea::SeaNode& n = nodes[static_cast<std::size_t>(k)];
    if (n.tree.image >= out.size()) continue;
    ImageCutState& st = out[n.tree.image];
    st.cut_level = std::max<int>(st.cut_level, n.tree.level);
    if (n.blob != sea::kNoNode) st.resident = true;
  }
  return out;
}

// ------------------------------------------------------------------------------ CutSource

std::unique_ptr<CutSource> CutSource::Take(const PrefetchedSea& sea) {
  std::unique_ptr<CutSource> s(new CutSource(sea));
  for (const Prefetcher::ResidentImage& r : sea.prefetcher().Snapshot(&s->version_)) {
    const render::SourceNode* n = sea.node_of(r.image);
    if (n == nullptr || !r.decoded) continue;
    s->nodes_.push_back(*n);
    s->images_[r.image] = std::static_pointer_cast<const image::Image>(r.decoded);
  }
  return s;
}

std::shared_ptr<const image::Image> CutSource::Get(nav::SampleId id) {
  auto it = images_.find(id);
  return it == images_.end() ? nullptr : it->second;
}

// ------------------------------------------------------------------------------ CutRenderer

Result<std::unique_ptr<CutRenderer>> CutRenderer::Create(PrefetchedSea& sea,
                                                         const render::ProxyGeometry* proxy,
                                                         const CutRendererOptions& options) {
  SOI_RETURN_IF_ERROR(options.renderer.Validate());
  if (!(options.wait_idle_s >= 0) || !std::isfinite(options.wait_idle_s)) {
    return InvalidArgument("cut renderer: wait_idle_s must be a finite number >= 0");
  }
  std::unique_ptr<CutRenderer> r(new CutRenderer(sea, proxy, options));
  SOI_RETURN_IF_ERROR(r->Refresh());
  return r;
}

Status CutRenderer::Refresh() {
  std::unique_ptr<CutSource> next = CutSource::Take(sea_);
  // The root is always cached, so a snapshot is never empty.
  SOI_ASSIGN_OR_RETURN(auto renderer,
                       render::NovelViewRenderer::Create(*next, proxy_, options_.renderer));
  renderer_ = std::move(renderer);
  source_ = std::move(next);
  ++snapshots_;
  return Status::Ok();
}

Status CutRenderer::Render(const render::View& view, render::Method method, image::Image* out,
                           render::RenderInfo* info, const geom::Vec2d& velocity) {
  ViewerState v;
  v.position = view.T_world_camera.translation().head<2>();
  v.velocity = velocity;
  // The way the viewer moves is where it looks next; standing still says nothing.
  v.view_direction = velocity.norm() > 1e-9 ? std::atan2(velocity.y(), velocity.x())
                                            : std::numeric_limits<double>::quiet_NaN();
  return Render(view, method, out, info, v);
}

Status CutRenderer::Render(const render::View& view, render::Method method, image::Image* out,
                           render::RenderInfo* info, const ViewerState& v) {
  sea_.prefetcher().SetViewer(v);
  if (options_.wait_idle_s > 0) sea_.prefetcher().WaitIdle(options_.wait_idle_s);
  if (sea_.prefetcher().version() != source_->version()) SOI_RETURN_IF_ERROR(Refresh());
  return renderer_->Render(view, method, out, info);
}

}  // namespace soi::prefetch
