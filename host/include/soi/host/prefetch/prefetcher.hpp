// Predictive prefetching of a sea of images (vis2002 section 6, Figure 5; cga2003 "Prefetching").
//
// The cache holds a cut through the multiresolution tree: every cached node has all its
// ancestors cached, and the root is always cached, so at any viewpoint some set of images
// surrounds the viewer (graceful degradation). Two lists describe the cut:
//   EvictList: the cached nodes none of whose children is cached (the only ones that can leave
//              without breaking the ancestor rule); the root is never evicted.
//   FetchList: the uncached nodes whose parent is cached (the only ones that can enter).
// Both are sorted by the probability that a node's image is needed next (NodeProbability). While
// the likeliest fetch node is more likely than the least likely evict node and cache space can be
// made, evict nodes are flushed and the fetch node is loaded through a bandwidth-limited reader.
//
// Three layers: BandwidthReader (a byte source: pread on the real file or HTTP ranges, paced by a
// token bucket), Cut (the two
// lists, the cache and the Delaunay triangulation of the cached viewpoints; one thread), and
// Prefetcher (Cut on its own thread, recomputing 10 to 30 times a second, with a thread-safe API
// for the renderer).
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <span>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/host/sea/byte_source.hpp"

namespace soi::prefetch {

inline constexpr std::int32_t kNoNode = -1;

// Where a node's bytes lie in the tree's file. size 0: the node stores no image of its own (a
// placeholder whose image is an ancestor's); it costs nothing to load.
struct NodeBlob {
  std::uint64_t offset = 0;
  std::uint64_t size = 0;
};

// What the prefetcher needs to know of one tree node (a projection of sea::TreeNode plus its
// blob in the container).
struct PrefetchNode {
  std::int32_t parent = kNoNode;
  std::array<std::int32_t, 2> children{kNoNode, kNoNode};
  std::uint32_t image = 0;  // captured image whose viewpoint the node is at
  geom::Vec2d position = geom::Vec2d::Zero();
  std::array<double, 4> bounds{0, 0, 0, 0};  // subtree viewpoints: min x, min y, max x, max y
  NodeBlob blob;
  // Bytes the node holds in memory while cached: its decoded image (1024 x 1024 RGB = 3 MB), plus
  // its blob if the decoder keeps it. The cache budget counts these, not the blob bytes, because
  // that is what stays resident for the renderer. 0 for a placeholder.
  std::uint64_t memory = 0;
  // The node whose decoded image this node's decode needs (a residual's reference), kNoNode for
  // a node that decodes alone. It must be an ancestor storing an image: the cut holds every
  // ancestor of a node it can fetch, so the reference is always resident when it is needed.
  std::int32_t reference = kNoNode;
  bool stores_image() const { return blob.size > 0; }
};

struct PrefetchTree {
  std::vector<PrefetchNode> nodes;
  std::int32_t root = kNoNode;
};

// Empty when the tree is usable (links consistent, one root, finite positions, bounds holding
// the subtree, blobs inside file_size when file_size > 0, a memory size for every stored node,
// references that are stored ancestors), else the first problem, naming the node.
std::string CheckPrefetchTree(const PrefetchTree& tree, std::uint64_t file_size = 0);

// The viewer as the renderer last reported it.
struct ViewerState {
  geom::Vec2d position = geom::Vec2d::Zero();
  geom::Vec2d velocity = geom::Vec2d::Zero();  // m/s, predicted
  double view_direction = 0.0;                 // radians from +x in the capture plane
};

struct ProbabilityOptions {
  double length_scale = 0.75;  // metres at which the distance term falls to 1/e
  double lookahead_s = 1.0;    // how far ahead the velocity predicts the viewer
  // What a metre along the predicted path costs in distance, in [0, 1]: a box the viewer reaches
  // in t seconds is needed later than one at the viewer now, so it counts path_cost * |v| t
  // farther. 0: every box on the path is as urgent as the viewer's own (a tight budget then
  // trades the images around the viewer for images a second ahead); 1: no lookahead.
  double path_cost = 0.5;
  // Weight of the view-direction term; 0 ignores the direction (omnidirectional images are used
  // whole, so the direction matters less than for a narrow view).
  double direction_weight = 0.35;
  // The direction term fades in over this distance from the viewer: the images right behind it
  // are as needed as those right ahead (they make the triangle around it).
  double direction_radius = 0.25;
};

// The probability that node `bounds` is needed next, in (0, 1]:
//   p = exp(-d / s) * ((1 - w') + w' * (1 + cos a) / 2),  w' = w * (1 - exp(-r / R))
// d: min over the predicted path (the segment from the position to position + velocity *
//    lookahead) of the distance from the path point to the box plus path_cost times the path
//    length to that point;
// s: length_scale; a: angle between the view direction and the direction from the viewer to the
//    box's nearest point (0 inside the box); r: distance from the viewer to the box; w:
//    direction_weight; R: direction_radius.
// A box holding the viewer gets 1. A non-finite velocity counts as standing still, a non-finite
// direction drops the direction term. The box of a node holds its children's boxes, so a parent
// is never farther than its children: the cut grows from the root toward the viewer.
double NodeProbability(const std::array<double, 4>& bounds, const ViewerState& viewer,
                       const ProbabilityOptions& options);

// pread on a file, paced so that the bytes arrive no faster than bytes_per_second (a token bucket
// with no burst: a read of n bytes ends n / rate seconds after the previous one ended, or after it
// started when the reader was idle). Every byte handed out is counted. With a ManualClock and
// advance_clock, time is virtual: the reader moves the clock to each read's end instead of
// sleeping, which models the bandwidth exactly without waiting.
// Thread-safe: reads are serialised (one disk).
class BandwidthReader {
 public:
  struct Options {
    double bytes_per_second = 40e6;  // <= 0: unlimited (a network source paces itself)
    bool advance_clock = false;      // requires a ManualClock
  };
  // A local file (pread).
  static Result<std::unique_ptr<BandwidthReader>> Open(const std::filesystem::path& path,
                                                       Options options, Clock& clock);
  // Any byte source (host/serve's HTTP source for a published sea), shared with its SeaFile.
  static Result<std::unique_ptr<BandwidthReader>> Create(std::shared_ptr<sea::ByteSource> source,
                                                         Options options, Clock& clock);
  BandwidthReader(const BandwidthReader&) = delete;
  BandwidthReader& operator=(const BandwidthReader&) = delete;

  // Reads exactly size bytes at offset; a short read is kCorrupt naming the source, offset and
  // what was expected.
  Result<std::vector<std::uint8_t>> Read(std::uint64_t offset, std::uint64_t size);
  // Several ranges in one go (merged into fewer requests where the source prefers batches).
  Result<std::vector<std::vector<std::uint8_t>>> ReadMany(std::span<const sea::ByteRange> ranges);
  std::uint64_t bytes_read() const;
  std::uint64_t file_size() const { return source_->size(); }
  const std::string& name() const { return source_->name(); }
  sea::ByteSource& source() { return *source_; }
  double busy_seconds() const;  // time the reads were paced to take

 private:
  BandwidthReader(std::shared_ptr<sea::ByteSource> source, Options options, Clock& clock)
      : source_(std::move(source)), options_(options), clock_(clock) {}
  void Pace(std::uint64_t bytes);
  std::shared_ptr<sea::ByteSource> source_;
  Options options_;
  Clock& clock_;
  mutable std::mutex mutex_;
  std::int64_t busy_until_ns_ = 0;
  std::uint64_t bytes_read_ = 0;
  double busy_seconds_ = 0;
};

// A decoded node image; opaque to the prefetcher (the renderer's image type behind it).
using DecodedImage = std::shared_ptr<const void>;
// Turns a node's bytes into its image; `reference` is the decoded image of the node's reference
// (PrefetchNode::reference, resident by the cut's invariant), null when it has none. Runs on the
// prefetcher's fetch threads, several at once (PrefetcherOptions::fetch_threads), so it must be
// thread-safe (the decode is part of the fetch's cost). An error leaves the node uncached
// (it is counted and retried later, never taken down with the prefetcher).
using DecodeFn = std::function<Result<DecodedImage>(
    std::int32_t node, std::span<const std::uint8_t> bytes, const DecodedImage& reference)>;

struct CutOptions {
  // Cache budget over the bytes the cached nodes hold in memory (PrefetchNode::memory: the
  // decoded images), 1 MB = 1e6 bytes. 256 MB holds 85 decoded 1024 px images.
  double budget_mb = 256;
  ProbabilityOptions probability;
  // A node whose load failed is not tried again for this long (seconds of the cut's clock).
  double retry_after_s = 1.0;
  Status Validate() const;  // kInvalidArgument naming the field
};

struct CutStats {
  std::uint64_t bytes_read = 0;
  std::uint64_t bytes_cached = 0;  // memory held by the cached nodes (what the budget counts)
  std::uint64_t nodes_fetched = 0;
  std::uint64_t nodes_evicted = 0;
  std::uint64_t load_errors = 0;
  std::uint64_t misses = 0;  // Surrounding() calls that found no triangle of cached images
  std::size_t evict_list = 0, fetch_list = 0, cached_nodes = 0, cached_images = 0;
  std::string last_error;  // the latest load error, naming the node
};

// The images used for a viewpoint: the triangle of cached viewpoints around it and the nearest
// cached image.
struct Surrounding {
  bool inside =
      false;     // a triangle of cached images holds the viewpoint (not clamped, not degenerate)
  int size = 0;  // images in `images` (3 for a triangle, fewer when degenerate/clamped)
  std::array<std::uint32_t, 3> images{0, 0, 0};
  std::array<std::int32_t, 3> nodes{kNoNode, kNoNode, kNoNode};  // the nodes storing them
  std::array<double, 3> weights{0, 0, 0};
  std::uint32_t nearest_image = 0;
  std::int32_t nearest_node = kNoNode;
};

// The cut and the cache. Not thread-safe: one thread drives it (the Prefetcher's, or a benchmark
// in virtual time); Prefetcher adds the locking.
class Cut {
 public:
  // kInvalidArgument for a broken tree, bad options or a budget smaller than the root's image
  // (which must always be cached); loads the root (and its placeholder chain) before returning.
  static Result<std::unique_ptr<Cut>> Create(PrefetchTree tree, BandwidthReader& reader,
                                             DecodeFn decode, CutOptions options, Clock& clock);

  // Recomputes every list node's probability for the viewer and sorts both lists.
  void Update(const ViewerState& viewer);

  // One swap, in three parts so that a threaded caller can read and decode without holding its
  // lock: Plan picks the likeliest fetch node and the least likely evict nodes that must make room
  // for it (none when the budget has room); nullopt when nothing is worth doing (no fetch node is
  // more likely than what it would displace, or the budget cannot fit it). Fetch reads and
  // decodes (no change to the cut). Commit evicts and caches; it drops the swap when an eviction
  // got pinned meanwhile. A failed Fetch is counted and the node rests for retry_after_s.
  // Several fetches may be in flight at once (Prefetcher's fetch threads): Plan skips the nodes
  // in flight, neither evicts their parents nor what their plans evict, counts the memory they
  // will hold and free, and takes the reference's decoded image into the plan (so Fetch reads
  // nothing of the cut); Commit drops a swap the cut moved away from.
  struct StepPlan {
    std::int32_t node = kNoNode;
    std::vector<std::int32_t> evictions;
    DecodedImage reference;  // the decoded image of the node's reference, when it has one
  };
  struct InFlight {
    std::vector<std::int32_t> nodes;      // being fetched
    std::vector<std::int32_t> evictions;  // planned to make room for them
    void Add(const StepPlan& plan);
    void Remove(const StepPlan& plan);
  };
  std::optional<StepPlan> Plan(const InFlight* in_flight = nullptr) const;
  Result<DecodedImage> Fetch(const StepPlan& plan) const;
  // Several plans' fetches with one gathered read (ByteSource::ReadRanges: adjacent blobs in one
  // request), each decoded; one result a plan, in order.
  std::vector<Result<DecodedImage>> FetchMany(std::span<const StepPlan> plans) const;
  bool Commit(const StepPlan& plan, Result<DecodedImage> image);
  // Plan, Fetch and Commit in one go; false when there was nothing to do or the swap failed.
  bool Step();

  bool cached(std::int32_t node) const { return state_[Index(node)].cached; }
  DecodedImage image(std::int32_t node) const;  // null when not cached (or a placeholder's own)
  // The node whose image a node shows (itself, or the ancestor a placeholder points to).
  std::int32_t image_node(std::int32_t node) const;
  const std::vector<std::int32_t>& evict_list() const { return evict_; }  // least likely first
  const std::vector<std::int32_t>& fetch_list() const { return fetch_; }  // likeliest first
  double probability(std::int32_t node) const { return state_[Index(node)].probability; }
  std::vector<std::int32_t> cached_nodes() const;
  // A pinned node is not evicted. Pin and Unpin may run concurrently with the const members.
  void Pin(std::int32_t node) const;
  void Unpin(std::int32_t node) const;
  bool pinned(std::int32_t node) const;
  // The images around q (locator: one per thread, or null to walk from scratch).
  Surrounding Locate(const geom::Vec2d& q, nav::Locator2* locator) const;
  const nav::Delaunay2& triangulation() const { return delaunay_; }
  const PrefetchTree& tree() const { return tree_; }
  CutStats stats() const;
  std::uint64_t budget_bytes() const { return budget_; }

  // Empty when the invariants hold (root cached, ancestors of cached nodes cached, lists as
  // defined above, cached bytes within the budget), else the first broken one.
  std::string CheckInvariants() const;

 private:
  struct NodeState {
    bool cached = false;
    bool in_fetch = false, in_evict = false;
    int cached_children = 0;
    double probability = 0;
    std::int64_t failed_until_ns = 0;
    DecodedImage image;
  };
  Cut(PrefetchTree tree, BandwidthReader& reader, DecodeFn decode, CutOptions options,
      Clock& clock);
  std::size_t Index(std::int32_t node) const;
  Status CheckFetchable(const StepPlan& plan) const;
  Result<DecodedImage> Decode(const StepPlan& plan, std::span<const std::uint8_t> bytes) const;
  void Cache(std::int32_t node, DecodedImage image);
  void Evict(std::int32_t node);
  void Relist(std::int32_t node);
  void SortLists();
  bool FetchBefore(std::int32_t a, std::int32_t b) const;  // the fetch list's order
  bool EvictBefore(std::int32_t a, std::int32_t b) const;  // the evict list's order
  void InsertSorted(std::vector<std::int32_t>& list, std::int32_t node, bool fetch);

  PrefetchTree tree_;
  BandwidthReader& reader_;
  DecodeFn decode_;
  CutOptions options_;
  Clock& clock_;
  std::uint64_t budget_ = 0;
  std::vector<NodeState> state_;
  std::vector<std::int32_t> depth_, image_node_;
  std::unique_ptr<std::atomic<int>[]> pins_;
  std::uint64_t cached_bytes_ = 0;
  std::vector<std::int32_t> evict_, fetch_;
  nav::Delaunay2 delaunay_;  // viewpoints of cached images, id = image index
  std::unordered_map<std::uint32_t, std::int32_t> image_node_of_;
  ViewerState viewer_;
  mutable CutStats stats_;
};

struct PrefetcherOptions {
  CutOptions cut;
  double update_hz = 20;  // recompute the probabilities this often (the paper: 10 to 30)
  // Threads that read and decode, each one swap at a time (the first also recomputes the
  // probabilities): decoding, not the disk, bounds how fast the cut follows a viewer, and a
  // residual's decode (the proxy warp) is single-threaded.
  int fetch_threads = 2;
  // Nodes one fetch thread plans and reads together when its source prefers batches (HTTP:
  // one request for adjacent blobs, fewer round trips); 1 for a file whatever this says.
  int batch_nodes = 4;
  Status Validate() const;
};

// The asynchronous fetch threads around a Cut (options.fetch_threads; the first also recomputes
// the probabilities). Thread-safe: SetViewer, Surrounding, Pin, Resident, stats may be called from
// any thread while they run. The Cut and its triangulation are guarded by a shared mutex: a render
// query holds it shared for the few microseconds of a point location, and a fetch thread takes it
// exclusively only to plan or change the cut (the read and the decode happen outside it), so a
// triangle update never races a query: a frame
// sees the triangulation before or after a swap, never during one, and the images it pins stay
// alive (shared ownership) and cached until unpinned.
class Prefetcher {
 public:
  static Result<std::unique_ptr<Prefetcher>> Create(PrefetchTree tree,
                                                    std::unique_ptr<BandwidthReader> reader,
                                                    DecodeFn decode, PrefetcherOptions options,
                                                    Clock& clock = SteadyClock::Instance());
  ~Prefetcher();  // stops and joins the thread
  Prefetcher(const Prefetcher&) = delete;
  Prefetcher& operator=(const Prefetcher&) = delete;

  void SetViewer(const ViewerState& viewer);
  // The images around q, pinned until the returned Frame goes away.
  class Frame {
   public:
    Frame() = default;
    Frame(Frame&& other) noexcept;
    Frame& operator=(Frame&& other) noexcept;
    ~Frame();
    const Surrounding& surrounding() const { return surrounding_; }
    const std::array<DecodedImage, 3>& images() const { return images_; }

   private:
    friend class Prefetcher;
    void Release();
    Prefetcher* owner_ = nullptr;
    Surrounding surrounding_;
    std::array<DecodedImage, 3> images_;
  };
  // One per viewer thread: the locator walks from the viewer's last triangle.
  Frame Acquire(const geom::Vec2d& q, nav::Locator2* locator);
  std::unique_ptr<nav::Locator2> NewLocator();

  std::vector<std::int32_t> Resident() const;  // the cached nodes
  DecodedImage Image(std::int32_t node) const;
  CutStats stats() const;
  std::string CheckInvariants() const;
  // Blocks until the prefetcher has nothing more worth loading for the current viewer, or
  // timeout_s passes; true when idle.
  bool WaitIdle(double timeout_s);
  // Counts the changes of the cut (each committed swap); a renderer re-reads the cut when it moved.
  std::uint64_t version() const { return version_.load(); }
  // The cached images at one moment (one per stored node), with the version they belong to.
  struct ResidentImage {
    std::uint32_t image = 0;
    std::int32_t node = kNoNode;
    DecodedImage decoded;
  };
  std::vector<ResidentImage> Snapshot(std::uint64_t* version = nullptr) const;

 private:
  Prefetcher(std::unique_ptr<BandwidthReader> reader, PrefetcherOptions options, Clock& clock);
  void Run(int worker);
  void UnpinAll(const std::array<std::int32_t, 3>& nodes, int size);

  std::unique_ptr<BandwidthReader> reader_;
  PrefetcherOptions options_;
  Clock& clock_;
  std::unique_ptr<Cut> cut_;
  mutable std::shared_mutex cut_mutex_;
  std::mutex viewer_mutex_;
  std::condition_variable idle_cv_;
  ViewerState viewer_;
  bool idle_ = false;
  std::uint64_t viewer_serial_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> misses_{0};
  std::atomic<std::uint64_t> version_{0};
  Cut::InFlight in_flight_;           // the fetch threads' plans being fetched (under cut_mutex_)
  std::uint64_t updated_serial_ = 0;  // the viewer the cut's probabilities follow (cut_mutex_)
  std::vector<std::thread> threads_;
};

}  // namespace soi::prefetch
