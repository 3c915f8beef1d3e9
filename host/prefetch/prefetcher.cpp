#include "soi/host/prefetch/prefetcher.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace soi::prefetch {
namespace {

bool Finite(const geom::Vec2d& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y());
}

// Distance from a box to the segment a-b (0 when they meet). The box is convex, so the distance
// along the segment is convex too: a golden-section search finds its minimum; the exact clamp
// at both ends and a box-contains check keep it exact where it matters (touching, inside).
double BoxDistance(const std::array<double, 4>& b, const geom::Vec2d& p) {
  const double dx = std::max({b[0] - p.x(), 0.0, p.x() - b[2]});
  const double dy = std::max({b[1] - p.y(), 0.0, p.y() - b[3]});
  return std::hypot(dx, dy);
}

// min over t in [0, 1] of |box - (a + t (c - a))| + cost * t |c - a|: convex in t (a convex
// distance plus a linear term).
double SegmentBoxDistance(const std::array<double, 4>& b, const geom::Vec2d& a,
                          const geom::Vec2d& c, double cost) {
  double lo = 0, hi = 1;
  const double len = (c - a).norm();
  if (!std::isfinite(len)) return BoxDistance(b, a);  // an absurd velocity predicts nothing
  auto f = [&](double t) { return BoxDistance(b, a + t * (c - a)) + cost * t * len; };
  if ((c - a).squaredNorm() < 1e-18) return f(0);
  const double g = (std::sqrt(5.0) - 1) / 2;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 40; ++i) {
    if (f1 <= f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = f(x2);
    }
  }
  return std::min({f(0), f(1), f1, f2});
}

}  // namespace

std::string CheckPrefetchTree(const PrefetchTree& tree, std::uint64_t file_size) {
  const auto n = static_cast<std::int64_t>(tree.nodes.size());
  if (n == 0) return "the tree has no nodes";
  if (tree.root < 0 || tree.root >= n) {
    return "root " + std::to_string(tree.root) + " is not a node (0.." + std::to_string(n - 1) +
           ")";
  }
  auto name = [](std::int64_t i) { return "node " + std::to_string(i); };
  std::vector<int> seen(static_cast<std::size_t>(n), 0);
  std::vector<std::int32_t> stack{tree.root};
  while (!stack.empty()) {
    const std::int32_t i = stack.back();
    stack.pop_back();
    if (seen[static_cast<std::size_t>(i)]++ > 0) return name(i) + " is reached twice (a cycle)";
    const PrefetchNode& node = tree.nodes[static_cast<std::size_t>(i)];
    if (!Finite(node.position)) return name(i) + ": position is not finite";
    const auto& b = node.bounds;
    for (double v : b) {
      if (!std::isfinite(v)) return name(i) + ": bounds are not finite";
    }
    constexpr double kTol = 1e-9;
    if (node.position.x() < b[0] - kTol || node.position.x() > b[2] + kTol ||
        node.position.y() < b[1] - kTol || node.position.y() > b[3] + kTol) {
      return name(i) + ": position lies outside its bounds";
    }
    if (node.stores_image() && node.memory == 0) {
      return name(i) +
             ": memory is 0; a stored node must say how many bytes its decoded image "
             "holds (the cache budget counts them)";
    }
    if (!node.stores_image() && node.memory != 0) {
      return name(i) + ": a placeholder (blob size 0) holds no memory, got " +
             std::to_string(node.memory) + " bytes";
    }
    if (node.reference != kNoNode) {
      if (node.reference < 0 || node.reference >= n) {
        return name(i) + ": reference " + std::to_string(node.reference) + " is not a node";
      }
      if (!tree.nodes[static_cast<std::size_t>(node.reference)].stores_image()) {
        return name(i) + ": reference " + std::to_string(node.reference) + " stores no image";
      }
      std::int32_t a = node.parent;
      int guard = 0;
      while (a != kNoNode && a != node.reference && a >= 0 && a < n && ++guard <= n) {
        a = tree.nodes[static_cast<std::size_t>(a)].parent;
      }
      if (a != node.reference) {
        return name(i) + ": reference " + std::to_string(node.reference) +
               " is not an ancestor (it must be cached whenever the node can be fetched)";
      }
    }
    if (file_size > 0 &&
        (node.blob.offset > file_size || node.blob.size > file_size - node.blob.offset)) {
      return name(i) + ": blob [" + std::to_string(node.blob.offset) + ", +" +
             std::to_string(node.blob.size) + ") runs past the end of the file (" +
             std::to_string(file_size) + " bytes)";
    }
    for (std::int32_t c : node.children) {
      if (c == kNoNode) continue;
      if (c < 0 || c >= n) return name(i) + ": child " + std::to_string(c) + " is not a node";
      const PrefetchNode& child = tree.nodes[static_cast<std::size_t>(c)];
      if (child.parent != i) {
        return name(c) + ": parent is " + std::to_string(child.parent) + ", expected " +
               std::to_string(i);
      }
      const auto& cb = child.bounds;
      if (cb[0] < b[0] - kTol || cb[1] < b[1] - kTol || cb[2] > b[2] + kTol ||
          cb[3] > b[3] + kTol) {
        return name(c) + ": bounds are not inside its parent's";
      }
      stack.push_back(c);
    }
  }
  if (tree.nodes[static_cast<std::size_t>(tree.root)].parent != kNoNode) {
    return "root " + std::to_string(tree.root) + " has a parent";
  }
  for (std::int64_t i = 0; i < n; ++i) {
    if (seen[static_cast<std::size_t>(i)] == 0) return name(i) + " is not reached from the root";
  }
  if (!tree.nodes[static_cast<std::size_t>(tree.root)].stores_image()) {
    return "root " + std::to_string(tree.root) + " stores no image (blob size 0)";
  }
  return {};
}

double NodeProbability(const std::array<double, 4>& bounds, const ViewerState& viewer,
                       const ProbabilityOptions& options) {
  const geom::Vec2d ahead = viewer.position + viewer.velocity * options.lookahead_s;
  const double d = Finite(ahead)
                       ? SegmentBoxDistance(bounds, viewer.position, ahead, options.path_cost)
                       : BoxDistance(bounds, viewer.position);
  if (!Finite(viewer.position)) return 1e-300;  // no position: no preference
  double direction_term = 1.0;
  // A non-finite view direction says nothing about where the viewer looks.
  if (options.direction_weight > 0 && std::isfinite(viewer.view_direction)) {
    const geom::Vec2d nearest(std::clamp(viewer.position.x(), bounds[0], bounds[2]),
                              std::clamp(viewer.position.y(), bounds[1], bounds[3]));
    const geom::Vec2d to = nearest - viewer.position;
    double cos_a = 1.0;
    if (to.norm() > 1e-12) {
      const geom::Vec2d dir(std::cos(viewer.view_direction), std::sin(viewer.view_direction));
      cos_a = std::clamp(to.normalized().dot(dir), -1.0, 1.0);
    }
    const double w =
        options.direction_weight *
        (options.direction_radius > 0 ? 1 - std::exp(-to.norm() / options.direction_radius) : 1.0);
    direction_term = (1 - w) + w * (1 + cos_a) / 2;
  }
  // Never exactly 0, so that far nodes still order by distance.
  return std::max(std::exp(-d / options.length_scale), 1e-300) * direction_term;
}

// ------------------------------------------------------------------------------------- reader

Result<std::unique_ptr<BandwidthReader>> BandwidthReader::Open(const std::filesystem::path& path,
                                                               Options options, Clock& clock) {
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<sea::ByteSource> source, sea::OpenFileSource(path));
  return Create(std::shared_ptr<sea::ByteSource>(std::move(source)), options, clock);
}

Result<std::unique_ptr<BandwidthReader>> BandwidthReader::Create(
    std::shared_ptr<sea::ByteSource> source, Options options, Clock& clock) {
  if (!source) return InvalidArgument("BandwidthReader: no byte source");
  if (options.advance_clock && dynamic_cast<ManualClock*>(&clock) == nullptr) {
    return InvalidArgument("BandwidthReader: advance_clock needs a ManualClock");
  }
  return std::unique_ptr<BandwidthReader>(new BandwidthReader(std::move(source), options, clock));
}

// The token bucket: the bytes that came are paid for in order, one transfer after another, as
// over one disk head or one link. The fetch threads read at once; each waits its turn here.
void BandwidthReader::Pace(std::uint64_t bytes) {
  std::int64_t until = 0;
  {
    std::lock_guard lock(mutex_);
    bytes_read_ += bytes;
    if (!(options_.bytes_per_second > 0) || bytes == 0) return;
    const std::int64_t start = std::max(clock_.NowNs(), busy_until_ns_);
    const auto span_ns = static_cast<std::int64_t>(
        std::llround(static_cast<double>(bytes) / options_.bytes_per_second * 1e9));
    busy_until_ns_ = start + span_ns;
    busy_seconds_ += static_cast<double>(span_ns) * 1e-9;
    until = busy_until_ns_;
    if (options_.advance_clock) {
      static_cast<ManualClock&>(clock_).AdvanceTo(until);
      return;
    }
  }
  clock_.SleepUntil(until);
}

Result<std::vector<std::uint8_t>> BandwidthReader::Read(std::uint64_t offset, std::uint64_t size) {
  Result<std::vector<std::uint8_t>> bytes = source_->Read(offset, size);
  // A failed read's bytes are not counted: a source gives all of a range or none.
  if (bytes.ok()) Pace(bytes->size());
  return bytes;
}

Result<std::vector<std::vector<std::uint8_t>>> BandwidthReader::ReadMany(
    std::span<const sea::ByteRange> ranges) {
  auto out = source_->ReadRanges(ranges);
  if (out.ok()) {
    std::uint64_t total = 0;
    for (const auto& b : *out) total += b.size();
    Pace(total);
  }
  return out;
}

std::uint64_t BandwidthReader::bytes_read() const {
  std::lock_guard lock(mutex_);
  return bytes_read_;
}

double BandwidthReader::busy_seconds() const {
  std::lock_guard lock(mutex_);
  return busy_seconds_;
}

// ------------------------------------------------------------------------------------- cut

Status CutOptions::Validate() const {
  if (!(budget_mb > 0) || !std::isfinite(budget_mb))
    return InvalidArgument("budget_mb must be > 0");
  if (!(probability.length_scale > 0))
    return InvalidArgument("probability.length_scale must be > 0");
  if (!(probability.lookahead_s >= 0))
    return InvalidArgument("probability.lookahead_s must be >= 0");
  if (!(probability.path_cost >= 0 && probability.path_cost <= 1)) {
    return InvalidArgument("probability.path_cost must be in [0, 1]");
  }
  if (!(probability.direction_radius >= 0) || !std::isfinite(probability.direction_radius)) {
    return InvalidArgument("probability.direction_radius must be a finite number >= 0");
  }
  if (!(probability.direction_weight >= 0 && probability.direction_weight <= 1)) {
    return InvalidArgument("probability.direction_weight must be in [0, 1]");
  }
  if (!(retry_after_s >= 0)) return InvalidArgument("retry_after_s must be >= 0");
  return Status::Ok();
}

Cut::Cut(PrefetchTree tree, BandwidthReader& reader, DecodeFn decode, CutOptions options,
         Clock& clock)
    : tree_(std::move(tree)),
      reader_(reader),
      decode_(std::move(decode)),
      options_(options),
      clock_(clock) {}

Result<std::unique_ptr<Cut>> Cut::Create(PrefetchTree tree, BandwidthReader& reader,
                                         DecodeFn decode, CutOptions options, Clock& clock) {
  SOI_RETURN_IF_ERROR(options.Validate().WithContext("cut options"));
  if (!decode) return InvalidArgument("cut: no decode function");
  if (std::string e = CheckPrefetchTree(tree, reader.file_size()); !e.empty()) {
    return InvalidArgument("prefetch tree over " + reader.name() + ": " + e);
  }
  const auto budget = static_cast<std::uint64_t>(options.budget_mb * 1e6);
  const PrefetchNode& root = tree.nodes[static_cast<std::size_t>(tree.root)];
  if (root.memory > budget) {
    return InvalidArgument("cache budget of " + std::to_string(budget) +
                           " bytes is smaller than the root image (node " +
                           std::to_string(tree.root) + ", " + std::to_string(root.memory) +
                           " bytes in memory), which must always be cached");
  }
  std::unique_ptr<Cut> cut(new Cut(std::move(tree), reader, std::move(decode), options, clock));
  cut->budget_ = budget;
  const std::size_t n = cut->tree_.nodes.size();
  cut->state_.resize(n);
  cut->pins_ = std::make_unique<std::atomic<int>[]>(n);
  cut->depth_.assign(n, 0);
  cut->image_node_.assign(n, kNoNode);
  // Parents first: walk down from the root.
  std::vector<std::int32_t> order{cut->tree_.root};
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::int32_t i = order[k];
    const PrefetchNode& node = cut->tree_.nodes[static_cast<std::size_t>(i)];
    cut->image_node_[static_cast<std::size_t>(i)] =
        node.stores_image() ? i : cut->image_node_[static_cast<std::size_t>(node.parent)];
    for (std::int32_t c : node.children) {
      if (c == kNoNode) continue;
      cut->depth_[static_cast<std::size_t>(c)] = cut->depth_[static_cast<std::size_t>(i)] + 1;
      order.push_back(c);
    }
  }
  StepPlan root_plan{cut->tree_.root, {}, {}};  // the root is a reference
  Result<DecodedImage> image = cut->Fetch(root_plan);
  if (!image.ok()) return image.status().WithContext("loading the root");
  cut->Cache(cut->tree_.root, std::move(image).value());
  return cut;
}

std::size_t Cut::Index(std::int32_t node) const {
  if (node < 0 || static_cast<std::size_t>(node) >= tree_.nodes.size()) {
    throw std::invalid_argument("prefetch: node " + std::to_string(node) + " is not in the tree");
  }
  return static_cast<std::size_t>(node);
}

std::int32_t Cut::image_node(std::int32_t node) const {
  return image_node_[Index(node)];
}

DecodedImage Cut::image(std::int32_t node) const {
  const std::size_t i = Index(node);
  if (!state_[i].cached) return nullptr;
  return state_[static_cast<std::size_t>(image_node_[i])].image;
}

void Cut::Pin(std::int32_t node) const {
  pins_[Index(node)].fetch_add(1);
}
void Cut::Unpin(std::int32_t node) const {
  pins_[Index(node)].fetch_sub(1);
}
bool Cut::pinned(std::int32_t node) const {
  return pins_[Index(node)].load() > 0;
}

std::vector<std::int32_t> Cut::cached_nodes() const {
  std::vector<std::int32_t> out;
  for (std::size_t i = 0; i < state_.size(); ++i) {
    if (state_[i].cached) out.push_back(static_cast<std::int32_t>(i));
  }
  return out;
}

bool Cut::FetchBefore(std::int32_t a, std::int32_t b) const {
  const double pa = state_[static_cast<std::size_t>(a)].probability;
  const double pb = state_[static_cast<std::size_t>(b)].probability;
  if (pa != pb) return pa > pb;
  const int da = depth_[static_cast<std::size_t>(a)], db = depth_[static_cast<std::size_t>(b)];
  if (da != db) return da < db;
  return a < b;
}

bool Cut::EvictBefore(std::int32_t a, std::int32_t b) const {
  const double pa = state_[static_cast<std::size_t>(a)].probability;
  const double pb = state_[static_cast<std::size_t>(b)].probability;
  if (pa != pb) return pa < pb;
  const int da = depth_[static_cast<std::size_t>(a)], db = depth_[static_cast<std::size_t>(b)];
  if (da != db) return da > db;
  return a < b;
}

void Cut::SortLists() {
  std::sort(fetch_.begin(), fetch_.end(),
            [this](std::int32_t a, std::int32_t b) { return FetchBefore(a, b); });
  std::sort(evict_.begin(), evict_.end(),
            [this](std::int32_t a, std::int32_t b) { return EvictBefore(a, b); });
}

void Cut::InsertSorted(std::vector<std::int32_t>& list, std::int32_t node, bool fetch) {
  auto it =
      fetch
          ? std::lower_bound(list.begin(), list.end(), node,
                             [this](std::int32_t a, std::int32_t b) { return FetchBefore(a, b); })
          : std::lower_bound(list.begin(), list.end(), node,
                             [this](std::int32_t a, std::int32_t b) { return EvictBefore(a, b); });
  list.insert(it, node);
}

void Cut::Update(const ViewerState& viewer) {
  viewer_ = viewer;
  for (std::int32_t i : fetch_) {
    state_[static_cast<std::size_t>(i)].probability = NodeProbability(
        tree_.nodes[static_cast<std::size_t>(i)].bounds, viewer_, options_.probability);
  }
  for (std::int32_t i : evict_) {
    state_[static_cast<std::size_t>(i)].probability = NodeProbability(
        tree_.nodes[static_cast<std::size_t>(i)].bounds, viewer_, options_.probability);
  }
  SortLists();
}

void Cut::InFlight::Add(const StepPlan& plan) {
  nodes.push_back(plan.node);
  evictions.insert(evictions.end(), plan.evictions.begin(), plan.evictions.end());
}

void Cut::InFlight::Remove(const StepPlan& plan) {
  nodes.erase(std::find(nodes.begin(), nodes.end(), plan.node));
  for (std::int32_t e : plan.evictions)
    evictions.erase(std::find(evictions.begin(), evictions.end(), e));
}

std::optional<Cut::StepPlan> Cut::Plan(const InFlight* in_flight) const {
  const std::int64_t now = clock_.NowNs();
  const InFlight none;
  const InFlight& fl = in_flight != nullptr ? *in_flight : none;
  auto flying = [&](std::int32_t n) {
    return std::find(fl.nodes.begin(), fl.nodes.end(), n) != fl.nodes.end();
  };
  auto reserved = [&](std::int32_t n) {
    return std::find(fl.evictions.begin(), fl.evictions.end(), n) != fl.evictions.end() ||
           std::any_of(fl.nodes.begin(), fl.nodes.end(), [&](std::int32_t g) {
             return tree_.nodes[static_cast<std::size_t>(g)].parent == n;
           });
  };
  // What the budget has left once the fetches in flight commit (a few nodes: one per thread).
  auto memory = [&](std::int32_t n) {
    return static_cast<std::int64_t>(tree_.nodes[static_cast<std::size_t>(n)].memory);
  };
  auto room = static_cast<std::int64_t>(budget_) - static_cast<std::int64_t>(cached_bytes_);
  for (std::int32_t n : fl.nodes) room -= memory(n);
  for (std::int32_t e : fl.evictions) room += memory(e);
  for (std::int32_t f : fetch_) {
    const NodeState& fs = state_[static_cast<std::size_t>(f)];
    if (fs.failed_until_ns > now) continue;  // resting after a failed load
    if (flying(f)) continue;                 // another fetch thread has it
    const PrefetchNode& fn = tree_.nodes[static_cast<std::size_t>(f)];
    StepPlan plan{f, {}, {}};
    if (fn.stores_image() && fn.reference != kNoNode)
      plan.reference = state_[Index(fn.reference)].image;
    const std::int64_t need = memory(f);
    std::int64_t free = room;
    if (need <= free) return plan;
    for (std::int32_t e : evict_) {  // least likely first
      if (free >= need) break;
      const NodeState& es = state_[static_cast<std::size_t>(e)];
      if (!(es.probability < fs.probability)) break;  // the rest are at least as likely
      if (e == tree_.root || e == fn.parent || pinned(e) || reserved(e)) continue;
      plan.evictions.push_back(e);
      free += memory(e);
    }
    if (free >= need) return plan;
    // The likeliest fetch node does not fit; the paper's swap stops here (the lists are sorted,
    // so anything after it is less likely still).
    return std::nullopt;
  }
  return std::nullopt;
}

Status Cut::CheckFetchable(const StepPlan& plan) const {
  const PrefetchNode& node = tree_.nodes[Index(plan.node)];
  // The reference is an ancestor of a node whose parent is cached, so Plan found it resident;
  // the plan holds its image, which outlives an eviction while this fetch runs.
  if (node.reference != kNoNode && !plan.reference) {
    return FailedPrecondition("node " + std::to_string(plan.node) + ": its reference node " +
                              std::to_string(node.reference) + " is not resident");
  }
  return Status::Ok();
}

Result<DecodedImage> Cut::Decode(const StepPlan& plan, std::span<const std::uint8_t> bytes) const {
  try {
    auto image = decode_(plan.node, bytes, plan.reference);
    if (!image.ok()) {
      return image.status().WithContext("decoding node " + std::to_string(plan.node));
    }
    return image;
  } catch (const std::exception& e) {
    return Internal("decoding node " + std::to_string(plan.node) + " threw: " + e.what());
  }
}

Result<DecodedImage> Cut::Fetch(const StepPlan& plan) const {
  const PrefetchNode& node = tree_.nodes[Index(plan.node)];
  if (!node.stores_image()) return DecodedImage{};  // a placeholder: its ancestor's image
  SOI_RETURN_IF_ERROR(CheckFetchable(plan));
  auto bytes = reader_.Read(node.blob.offset, node.blob.size);
  if (!bytes.ok()) return bytes.status().WithContext("node " + std::to_string(plan.node));
  return Decode(plan, *bytes);
}

std::vector<Result<DecodedImage>> Cut::FetchMany(std::span<const StepPlan> plans) const {
  std::vector<Result<DecodedImage>> out(plans.size(), Result<DecodedImage>(DecodedImage{}));
  std::vector<sea::ByteRange> ranges;
  std::vector<std::size_t> which;  // the plan of each range
  for (std::size_t k = 0; k < plans.size(); ++k) {
    const PrefetchNode& node = tree_.nodes[Index(plans[k].node)];
    if (!node.stores_image()) continue;
    if (Status s = CheckFetchable(plans[k]); !s.ok()) {
      out[k] = s;
      continue;
    }
    ranges.push_back({node.blob.offset, node.blob.size});
    which.push_back(k);
  }
  if (ranges.empty()) return out;
  auto bytes = reader_.ReadMany(ranges);
  for (std::size_t r = 0; r < which.size(); ++r) {
    const StepPlan& plan = plans[which[r]];
    out[which[r]] =
        bytes.ok()
            ? Decode(plan, (*bytes)[r])
            : Result<DecodedImage>(bytes.status().WithContext("node " + std::to_string(plan.node)));
  }
  return out;
}

bool Cut::Commit(const StepPlan& plan, Result<DecodedImage> image) {
  const std::size_t f = Index(plan.node);
  if (!image.ok()) {
    ++stats_.load_errors;
    stats_.last_error = image.status().ToString();
    state_[f].failed_until_ns =
        clock_.NowNs() + static_cast<std::int64_t>(options_.retry_after_s * 1e9);
    return false;
  }
  if (state_[f].cached || !state_[f].in_fetch) return false;  // the cut moved meanwhile
  for (std::int32_t e : plan.evictions) {
    const NodeState& es = state_[Index(e)];
    if (!es.cached || !es.in_evict || pinned(e)) return false;  // pinned by a frame meanwhile
  }
  for (std::int32_t e : plan.evictions) Evict(e);
  if (tree_.nodes[f].memory > budget_ - cached_bytes_) return false;
  Cache(plan.node, std::move(image).value());
  return true;
}

bool Cut::Step() {
  std::optional<StepPlan> plan = Plan();
  if (!plan) return false;
  return Commit(*plan, Fetch(*plan));
}

namespace {
void Erase(std::vector<std::int32_t>& list, std::int32_t node) {
  list.erase(std::remove(list.begin(), list.end(), node), list.end());
}
}  // namespace

void Cut::Cache(std::int32_t node, DecodedImage image) {
  const std::size_t i = Index(node);
  const PrefetchNode& n = tree_.nodes[i];
  NodeState& s = state_[i];
  s.cached = true;
  s.image = std::move(image);
  s.failed_until_ns = 0;
  cached_bytes_ += n.memory;
  ++stats_.nodes_fetched;
  stats_.bytes_cached += n.memory;
  if (n.stores_image()) {
    delaunay_.insert(n.image, n.position);
    image_node_of_[n.image] = node;
  }
  if (s.in_fetch) {
    Erase(fetch_, node);
    s.in_fetch = false;
  }
  s.probability = NodeProbability(n.bounds, viewer_, options_.probability);
  if (s.cached_children == 0) {
    InsertSorted(evict_, node, false);
    s.in_evict = true;
  }
  if (n.parent != kNoNode) {
    NodeState& ps = state_[static_cast<std::size_t>(n.parent)];
    if (++ps.cached_children == 1 && ps.in_evict) {
      Erase(evict_, n.parent);
      ps.in_evict = false;
    }
  }
  for (std::int32_t c : n.children) {
    if (c == kNoNode) continue;
    NodeState& cs = state_[static_cast<std::size_t>(c)];
    cs.probability = NodeProbability(tree_.nodes[static_cast<std::size_t>(c)].bounds, viewer_,
                                     options_.probability);
    InsertSorted(fetch_, c, true);
    cs.in_fetch = true;
  }
}

void Cut::Evict(std::int32_t node) {
  const std::size_t i = Index(node);
  const PrefetchNode& n = tree_.nodes[i];
  NodeState& s = state_[i];
  s.cached = false;
  s.image.reset();
  cached_bytes_ -= n.memory;
  stats_.bytes_cached -= n.memory;
  ++stats_.nodes_evicted;
  if (n.stores_image()) {
    delaunay_.remove(n.image);
    image_node_of_.erase(n.image);
  }
  Erase(evict_, node);
  s.in_evict = false;
  for (std::int32_t c : n.children) {
    if (c == kNoNode) continue;
    Erase(fetch_, c);
    state_[static_cast<std::size_t>(c)].in_fetch = false;
  }
  InsertSorted(fetch_, node, true);
  s.in_fetch = true;
  NodeState& ps = state_[static_cast<std::size_t>(n.parent)];
  if (--ps.cached_children == 0) {
    ps.probability = NodeProbability(tree_.nodes[static_cast<std::size_t>(n.parent)].bounds,
                                     viewer_, options_.probability);
    InsertSorted(evict_, n.parent, false);
    ps.in_evict = true;
  }
}

Surrounding Cut::Locate(const geom::Vec2d& q, nav::Locator2* locator) const {
  Surrounding out;
  if (delaunay_.sampleCount() == 0 || !Finite(q)) return out;
  const nav::Location loc = locator != nullptr ? locator->locate(q) : delaunay_.locate(q);
  out.size = std::min(loc.size, 3);
  for (int k = 0; k < out.size; ++k) {
    out.images[static_cast<std::size_t>(k)] =
        static_cast<std::uint32_t>(loc.ids[static_cast<std::size_t>(k)]);
    out.weights[static_cast<std::size_t>(k)] = loc.weights[static_cast<std::size_t>(k)];
    auto it = image_node_of_.find(out.images[static_cast<std::size_t>(k)]);
    out.nodes[static_cast<std::size_t>(k)] = it == image_node_of_.end() ? kNoNode : it->second;
  }
  out.inside = !loc.degenerate && !loc.clamped && loc.size == 3 &&
               (loc.kind == nav::LocateKind::kInside || loc.kind == nav::LocateKind::kOnEdge ||
                loc.kind == nav::LocateKind::kOnVertex);
  const auto nearest = delaunay_.nearest(q, 1);
  if (!nearest.empty()) {
    out.nearest_image = static_cast<std::uint32_t>(nearest[0]);
    auto it = image_node_of_.find(out.nearest_image);
    out.nearest_node = it == image_node_of_.end() ? kNoNode : it->second;
  }
  return out;
}

CutStats Cut::stats() const {
  CutStats s = stats_;
  s.bytes_read = reader_.bytes_read();
  s.evict_list = evict_.size();
  s.fetch_list = fetch_.size();
  s.cached_nodes = 0;
  s.cached_images = delaunay_.sampleCount();
  for (const NodeState& st : state_) s.cached_nodes += st.cached ? 1 : 0;
  return s;
}

std::string Cut::CheckInvariants() const {
  auto name = [](std::size_t i) { return "node " + std::to_string(i); };
  if (!state_[static_cast<std::size_t>(tree_.root)].cached) return "the root is not cached";
  std::uint64_t bytes = 0;
  std::size_t images = 0, in_evict = 0, in_fetch = 0;
  for (std::size_t i = 0; i < state_.size(); ++i) {
    const PrefetchNode& n = tree_.nodes[i];
    const NodeState& s = state_[i];
    const bool parent_cached =
        n.parent == kNoNode || state_[static_cast<std::size_t>(n.parent)].cached;
    int cached_children = 0;
    for (std::int32_t c : n.children) {
      if (c != kNoNode && state_[static_cast<std::size_t>(c)].cached) ++cached_children;
    }
    if (s.cached && !parent_cached) return name(i) + " is cached but its parent is not";
    if (s.cached_children != cached_children) return name(i) + ": cached-children count is off";
    const bool should_evict = s.cached && cached_children == 0;
    const bool should_fetch = !s.cached && parent_cached && n.parent != kNoNode;
    if (s.in_evict != should_evict) return name(i) + ": evict-list membership is wrong";
    if (s.in_fetch != should_fetch) return name(i) + ": fetch-list membership is wrong";
    if (s.cached) {
      bytes += n.memory;
      if (n.stores_image()) ++images;
    }
    in_evict += s.in_evict ? 1 : 0;
    in_fetch += s.in_fetch ? 1 : 0;
  }
  if (in_evict != evict_.size()) return "the evict list holds duplicates or strays";
  if (in_fetch != fetch_.size()) return "the fetch list holds duplicates or strays";
  if (bytes != cached_bytes_) return "the cached byte count is off";
  if (bytes > budget_) {
    return "cached " + std::to_string(bytes) + " bytes over the budget of " +
           std::to_string(budget_);
  }
  if (images != delaunay_.sampleCount()) {
    return "the triangulation holds " + std::to_string(delaunay_.sampleCount()) +
           " viewpoints, the cache " + std::to_string(images) + " images";
  }
  return {};
}

// ------------------------------------------------------------------------------------- thread

Status PrefetcherOptions::Validate() const {
  SOI_RETURN_IF_ERROR(cut.Validate());
  if (!(update_hz >= 1 && update_hz <= 1000))
    return InvalidArgument("update_hz must be in [1, 1000]");
  if (fetch_threads < 1 || fetch_threads > 64)
    return InvalidArgument("fetch_threads must be in [1, 64], got " +
                           std::to_string(fetch_threads));
  if (batch_nodes < 1 || batch_nodes > 64)
    return InvalidArgument("batch_nodes must be in [1, 64], got " + std::to_string(batch_nodes));
  return Status::Ok();
}

Prefetcher::Prefetcher(std::unique_ptr<BandwidthReader> reader, PrefetcherOptions options,
                       Clock& clock)
    : reader_(std::move(reader)), options_(options), clock_(clock) {}

Result<std::unique_ptr<Prefetcher>> Prefetcher::Create(PrefetchTree tree,
                                                       std::unique_ptr<BandwidthReader> reader,
                                                       DecodeFn decode, PrefetcherOptions options,
                                                       Clock& clock) {
  SOI_RETURN_IF_ERROR(options.Validate().WithContext("prefetcher options"));
  if (!reader) return InvalidArgument("prefetcher: no reader");
  std::unique_ptr<Prefetcher> p(new Prefetcher(std::move(reader), options, clock));
  SOI_ASSIGN_OR_RETURN(
      p->cut_, Cut::Create(std::move(tree), *p->reader_, std::move(decode), options.cut, clock));
  for (int k = 0; k < options.fetch_threads; ++k)
    p->threads_.emplace_back([raw = p.get(), k] { raw->Run(k); });
  return p;
}

Prefetcher::~Prefetcher() {
  stop_ = true;
  idle_cv_.notify_all();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
}

void Prefetcher::SetViewer(const ViewerState& viewer) {
  std::lock_guard lock(viewer_mutex_);
  viewer_ = viewer;
  ++viewer_serial_;
  idle_ = false;
}

void Prefetcher::Run(int worker) {
  const auto period = static_cast<std::int64_t>(1e9 / options_.update_hz);
  // A source whose requests cost more than their bytes (HTTP) gets the likeliest few nodes in
  // one gathered read; a file gets one node a read, so the likeliest lands first.
  const int batch = reader_->source().prefers_batches() ? options_.batch_nodes : 1;
  while (!stop_) {
    const std::int64_t start = clock_.NowNs();
    if (worker == 0) {  // one thread keeps the probabilities; the others swap by them
      ViewerState viewer;
      std::uint64_t serial = 0;
      {
        std::lock_guard lock(viewer_mutex_);
        viewer = viewer_;
        serial = viewer_serial_;
      }
      std::unique_lock lock(cut_mutex_);
      cut_->Update(viewer);
      updated_serial_ = serial;
    }
    // Nothing to do means idle only for the viewer the probabilities were computed for: a
    // thread that finds no swap before they follow a new viewer has not caught up with it.
    bool nothing_to_do = false;
    std::uint64_t serial = 0;
    std::vector<Cut::StepPlan> plans;
    while (!stop_ && clock_.NowNs() < start + period) {
      plans.clear();
      {
        // Exclusive: the plans and their entries among the fetches in flight go together.
        std::unique_lock lock(cut_mutex_);
        while (static_cast<int>(plans.size()) < batch) {
          std::optional<Cut::StepPlan> plan = cut_->Plan(&in_flight_);
          if (!plan) break;
          in_flight_.Add(*plan);
          plans.push_back(std::move(*plan));
        }
        if (plans.empty()) {
          nothing_to_do = in_flight_.nodes.empty();
          serial = updated_serial_;
        }
      }
      if (plans.empty()) break;
      // The read and the decode run without the lock: frames keep rendering meanwhile.
      std::vector<Result<DecodedImage>> images;
      if (plans.size() == 1) {
        images.push_back(cut_->Fetch(plans[0]));
      } else {
        images = cut_->FetchMany(plans);
      }
      std::unique_lock lock(cut_mutex_);
      for (std::size_t k = 0; k < plans.size(); ++k) {
        in_flight_.Remove(plans[k]);
        if (cut_->Commit(plans[k], std::move(images[k]))) ++version_;
      }
    }
    if (nothing_to_do) {
      std::lock_guard lock(viewer_mutex_);
      if (serial == viewer_serial_) {
        idle_ = true;
        idle_cv_.notify_all();
      }
    }
    clock_.SleepUntil(start + period);
  }
}

bool Prefetcher::WaitIdle(double timeout_s) {
  std::unique_lock lock(viewer_mutex_);
  return idle_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] {
    return idle_ || stop_.load();
  }) && idle_;
}

Prefetcher::Frame Prefetcher::Acquire(const geom::Vec2d& q, nav::Locator2* locator) {
  Frame frame;
  std::shared_lock lock(cut_mutex_);
  frame.surrounding_ = cut_->Locate(q, locator);
  for (int k = 0; k < frame.surrounding_.size; ++k) {
    const std::int32_t node = frame.surrounding_.nodes[static_cast<std::size_t>(k)];
    if (node == kNoNode) continue;
    cut_->Pin(node);
    frame.images_[static_cast<std::size_t>(k)] = cut_->image(node);
  }
  if (!frame.surrounding_.inside) ++misses_;
  frame.owner_ = this;
  return frame;
}

std::unique_ptr<nav::Locator2> Prefetcher::NewLocator() {
  return std::make_unique<nav::Locator2>(cut_->triangulation());
}

void Prefetcher::UnpinAll(const std::array<std::int32_t, 3>& nodes, int size) {
  for (int k = 0; k < size; ++k) {
    if (nodes[static_cast<std::size_t>(k)] != kNoNode)
      cut_->Unpin(nodes[static_cast<std::size_t>(k)]);
  }
}

Prefetcher::Frame::Frame(Frame&& other) noexcept
    : owner_(other.owner_), surrounding_(other.surrounding_), images_(std::move(other.images_)) {
  other.owner_ = nullptr;
}

Prefetcher::Frame& Prefetcher::Frame::operator=(Frame&& other) noexcept {
  if (this != &other) {
    Release();
    owner_ = other.owner_;
    surrounding_ = other.surrounding_;
    images_ = std::move(other.images_);
    other.owner_ = nullptr;
  }
  return *this;
}

Prefetcher::Frame::~Frame() {
  Release();
}

void Prefetcher::Frame::Release() {
  if (owner_ != nullptr) owner_->UnpinAll(surrounding_.nodes, surrounding_.size);
  owner_ = nullptr;
}

std::vector<std::int32_t> Prefetcher::Resident() const {
  std::shared_lock lock(cut_mutex_);
  return cut_->cached_nodes();
}

std::vector<Prefetcher::ResidentImage> Prefetcher::Snapshot(std::uint64_t* version) const {
  std::shared_lock lock(cut_mutex_);
  if (version != nullptr) *version = version_.load();
  std::vector<ResidentImage> out;
  for (std::int32_t node : cut_->cached_nodes()) {
    const PrefetchNode& n = cut_->tree().nodes[static_cast<std::size_t>(node)];
    if (!n.stores_image()) continue;
    out.push_back({n.image, node, cut_->image(node)});
  }
  return out;
}

DecodedImage Prefetcher::Image(std::int32_t node) const {
  std::shared_lock lock(cut_mutex_);
  return cut_->image(node);
}

CutStats Prefetcher::stats() const {
  std::shared_lock lock(cut_mutex_);
  CutStats s = cut_->stats();
  s.misses = misses_.load();
  return s;
}

std::string Prefetcher::CheckInvariants() const {
  std::shared_lock lock(cut_mutex_);
  return cut_->CheckInvariants();
}

}  // namespace soi::prefetch
