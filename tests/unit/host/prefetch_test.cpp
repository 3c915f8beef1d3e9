// The prefetcher on real files: cut invariants, the bandwidth limiter, a viewer standing still,
// failed reads, pinning, and the threaded API.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>
#include <vector>

#include "prefetch_tree_util.hpp"
#include "soi/host/prefetch/prefetcher.hpp"

namespace soi::prefetch {
namespace {

namespace fs = std::filesystem;

struct Fixture {
  fs::path file;
  std::vector<geom::Vec2d> viewpoints;
  testing::Built built;
  ~Fixture() {
    std::error_code ec;
    fs::remove(file, ec);
  }
};

// A grid of nx x ny viewpoints `step` apart; references 4000 bytes, residuals 1000.
std::unique_ptr<Fixture> MakeGrid(int nx, int ny, double step, const std::string& name) {
  auto f = std::make_unique<Fixture>();
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) f->viewpoints.emplace_back(x * step, y * step);
  }
  f->built = testing::BuildMedianTree(f->viewpoints, 5, [](std::int32_t, int, bool ref) {
    return ref ? std::uint64_t{4000} : std::uint64_t{1000};
  });
  f->file = fs::temp_directory_path() /
            ("soi_prefetch_" + name + "_" + std::to_string(::getpid()) + ".bin");
  EXPECT_TRUE(testing::WriteTreeFile(f->file, f->built.tree));
  return f;
}

// A prefetcher on the real clock over a 16 x 16 grid's file, with a budget of a few images.
Result<std::unique_ptr<Prefetcher>> GridPrefetcher(const Fixture& f, double bytes_per_second,
                                                   double update_hz, int fetch_threads) {
  SOI_ASSIGN_OR_RETURN(auto reader, BandwidthReader::Open(f.file, {bytes_per_second, false},
                                                          SteadyClock::Instance()));
  PrefetcherOptions o;
  o.cut.budget_mb = 0.05;
  o.update_hz = update_hz;
  o.fetch_threads = fetch_threads;
  return Prefetcher::Create(f.built.tree, std::move(reader), testing::DecodeTestBlob, o);
}

std::uint64_t TotalBytes(const PrefetchTree& t) {
  std::uint64_t s = 0;
  for (const auto& n : t.nodes) s += n.blob.size;
  return s;
}

TEST(PrefetchTree, MedianTreeIsConsistent) {
  auto f = MakeGrid(8, 5, 0.1, "consistent");
  EXPECT_EQ(CheckPrefetchTree(f->built.tree, fs::file_size(f->file)), "");
  std::set<std::uint32_t> stored;
  for (const auto& n : f->built.tree.nodes) {
    if (n.stores_image()) {
      EXPECT_TRUE(stored.insert(n.image).second) << "image stored twice";
    }
  }
  EXPECT_EQ(stored.size(), f->viewpoints.size());
  // A broken link is named.
  PrefetchTree broken = f->built.tree;
  broken.nodes[static_cast<std::size_t>(broken.nodes[0].children[0])].parent = 7;
  EXPECT_NE(CheckPrefetchTree(broken).find("parent is 7"), std::string::npos);
}

TEST(NodeProbability, GrowsWithNearnessAndTowardTheViewDirection) {
  ProbabilityOptions o;
  ViewerState v;
  v.position = {0, 0};
  v.view_direction = 0;  // looking along +x
  const std::array<double, 4> inside{-1, -1, 1, 1}, near_ahead{1, -0.1, 1.2, 0.1},
      far_ahead{3, -0.1, 3.2, 0.1}, near_behind{-1.2, -0.1, -1, 0.1};
  EXPECT_DOUBLE_EQ(NodeProbability(inside, v, o), 1.0);
  EXPECT_GT(NodeProbability(near_ahead, v, o), NodeProbability(far_ahead, v, o));
  EXPECT_GT(NodeProbability(near_ahead, v, o), NodeProbability(near_behind, v, o));
  // Moving toward a box makes it likelier (the predicted path passes near it).
  ViewerState moving = v;
  moving.velocity = {2.0, 0};
  EXPECT_GT(NodeProbability(far_ahead, moving, o), NodeProbability(far_ahead, v, o));
  // The image just behind a moving viewer (a vertex of its triangle) is needed before one half
  // a metre ahead on its path.
  ViewerState walking;
  walking.position = {0, 0};
  walking.velocity = {1.0, 0};
  walking.view_direction = 0;
  const std::array<double, 4> just_behind{-0.07, 0.02, -0.07, 0.02}, half_ahead{0.5, 0, 0.5, 0};
  EXPECT_GT(NodeProbability(just_behind, walking, o), NodeProbability(half_ahead, walking, o));
  // With no path cost every box on the path is as likely as the viewer's own.
  ProbabilityOptions free_path = o;
  free_path.path_cost = 0;
  EXPECT_NEAR(NodeProbability(half_ahead, walking, free_path), 1.0, 1e-6);
}

TEST(BandwidthReader, VirtualTimeIsExactlyBytesOverRate) {
  auto f = MakeGrid(4, 4, 0.1, "virtual");
  ManualClock clock;
  auto reader = BandwidthReader::Open(f->file, {1e6, true}, clock);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  ASSERT_TRUE((*reader)->Read(0, 5000).ok());
  ASSERT_TRUE((*reader)->Read(100, 2500).ok());
  EXPECT_EQ((*reader)->bytes_read(), 7500u);
  EXPECT_EQ(clock.NowNs(), 7'500'000);  // 7500 bytes at 1 MB/s
}

TEST(BandwidthReader, RealRateWithinToleranceOverAShortRead) {
  auto f = MakeGrid(30, 30, 0.1, "rate");
  const std::uint64_t size = fs::file_size(f->file);
  ASSERT_GT(size, 1'000'000u);
  constexpr double kRate = 20e6;
  auto reader = BandwidthReader::Open(f->file, {kRate, false}, SteadyClock::Instance());
  ASSERT_TRUE(reader.ok());
  const auto t0 = std::chrono::steady_clock::now();
  constexpr std::uint64_t kChunk = 125'000;
  for (int i = 0; i < 8; ++i) ASSERT_TRUE((*reader)->Read(i * kChunk, kChunk).ok());
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double expected = 8.0 * kChunk / kRate;  // 50 ms
  // Generous: pacing never runs ahead of the rate; a loaded machine may only be slower.
  EXPECT_GT(elapsed / expected, 0.9);
  EXPECT_LT(elapsed / expected, 4.0);
  EXPECT_NEAR((*reader)->busy_seconds() / expected, 1.0, 0.01);
}

TEST(BandwidthReader, ShortReadNamesTheFileAndByte) {
  auto f = MakeGrid(2, 2, 0.1, "short");
  ManualClock clock;
  auto reader = BandwidthReader::Open(f->file, {1e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  const std::uint64_t size = fs::file_size(f->file);
  auto r = (*reader)->Read(size - 10, 100);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt);
  EXPECT_NE(r.status().message().find("short read at byte " + std::to_string(size - 10)),
            std::string::npos)
      << r.status().ToString();
  // The source counts what came off the disk and the failure; the reader paces only what it
  // delivered (a range comes whole or not at all).
  EXPECT_EQ((*reader)->source().stats().bytes, 10u);
  EXPECT_EQ((*reader)->source().stats().failures, 1u);
  EXPECT_EQ((*reader)->bytes_read(), 0u);
}

TEST(Cut, InvariantsHoldAlongAWalkAndTheBudgetIsNeverExceeded) {
  auto f = MakeGrid(20, 20, 0.1, "walk");
  ManualClock clock;
  auto reader = BandwidthReader::Open(f->file, {2e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  CutOptions o;
  o.budget_mb = 0.06;  // about 12 % of the tree
  ASSERT_LT(o.budget_mb * 1e6, 0.2 * static_cast<double>(TotalBytes(f->built.tree)));
  auto cut = Cut::Create(f->built.tree, **reader, testing::DecodeTestBlob, o, clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  std::uint64_t evicted_seen = 0;
  for (int frame = 0; frame < 300; ++frame) {
    const double t = frame / 30.0;
    ViewerState v;
    v.position = {0.1 + 1.7 * t / 10.0, 0.9 + 0.8 * std::sin(t)};
    v.velocity = {0.17, 0.8 * std::cos(t)};
    v.view_direction = std::atan2(v.velocity.y(), v.velocity.x());
    (*cut)->Update(v);
    for (int s = 0; s < 5 && (*cut)->Step(); ++s) {
      ASSERT_EQ((*cut)->CheckInvariants(), "") << "frame " << frame;
    }
    const CutStats st = (*cut)->stats();
    ASSERT_LE(st.bytes_cached, (*cut)->budget_bytes());
    evicted_seen = st.nodes_evicted;
    // Fetch list = children of the cut, both sorted by probability.
    const auto& fl = (*cut)->fetch_list();
    for (std::size_t k = 1; k < fl.size(); ++k) {
      ASSERT_GE((*cut)->probability(fl[k - 1]), (*cut)->probability(fl[k]));
    }
    const auto& el = (*cut)->evict_list();
    for (std::size_t k = 1; k < el.size(); ++k) {
      ASSERT_LE((*cut)->probability(el[k - 1]), (*cut)->probability(el[k]));
    }
  }
  EXPECT_GT(evicted_seen, 0u) << "the budget was meant to force evictions";
  EXPECT_TRUE((*cut)->cached(f->built.tree.root));
}

TEST(Cut, TheBudgetCountsDecodedMemoryNotBlobBytes) {
  // Decoded images 8 times their blobs (a 1024 px RGB image is 3 MB, its JPEG a few 100 KB).
  std::vector<geom::Vec2d> vp;
  for (int y = 0; y < 12; ++y) {
    for (int x = 0; x < 12; ++x) vp.emplace_back(x * 0.1, y * 0.1);
  }
  testing::Built built = testing::BuildMedianTree(
      vp, 5, [](std::int32_t, int, bool ref) { return ref ? 4000 : 1000; }, 8);
  const fs::path file =
      fs::temp_directory_path() / ("soi_prefetch_memory_" + std::to_string(::getpid()) + ".bin");
  ASSERT_TRUE(testing::WriteTreeFile(file, built.tree));
  std::uint64_t blobs = 0, memory = 0;
  for (const auto& n : built.tree.nodes) {
    blobs += n.blob.size;
    memory += n.memory;
  }
  ASSERT_EQ(memory, 8 * blobs);
  ManualClock clock;
  auto reader = BandwidthReader::Open(file, {1e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  CutOptions o;
  o.budget_mb = 2.0 * static_cast<double>(blobs) / 1e6;  // every blob twice over, a quarter of
                                                         // the decoded images
  auto cut =
      Cut::Create(built.tree, **reader, testing::ReferenceCheckingDecoder(built.tree), o, clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  ViewerState v;
  v.position = {0.55, 0.55};
  (*cut)->Update(v);
  while ((*cut)->Step()) {
  }
  const CutStats st = (*cut)->stats();
  EXPECT_EQ(st.load_errors, 0u) << st.last_error;
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  EXPECT_LE(st.bytes_cached, (*cut)->budget_bytes());
  EXPECT_GT(st.bytes_cached, (*cut)->budget_bytes() / 2);  // it filled up
  std::uint64_t held = 0;
  for (std::int32_t n : (*cut)->cached_nodes()) {
    held += built.tree.nodes[static_cast<std::size_t>(n)].memory;
  }
  EXPECT_EQ(held, st.bytes_cached);
  EXPECT_LT(st.cached_images, vp.size() / 3);  // counting blobs would have cached them all
  // A tree that does not say what its nodes hold is refused, naming the node.
  PrefetchTree silent = built.tree;
  silent.nodes[static_cast<std::size_t>(silent.root)].memory = 0;
  EXPECT_NE(CheckPrefetchTree(silent).find("memory is 0"), std::string::npos);
  fs::remove(file);
}

TEST(Cut, AResidualIsDecodedWithItsResidentReference) {
  auto f = MakeGrid(16, 16, 0.1, "reference");
  ManualClock clock;
  auto reader = BandwidthReader::Open(f->file, {1e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  CutOptions o;
  o.budget_mb = 0.03;
  std::uint64_t with_reference = 0;
  DecodeFn inner = testing::ReferenceCheckingDecoder(f->built.tree);
  DecodeFn counting = [&](std::int32_t node, std::span<const std::uint8_t> bytes,
                          const DecodedImage& ref) {
    if (ref) ++with_reference;
    return inner(node, bytes, ref);
  };
  auto cut = Cut::Create(f->built.tree, **reader, counting, o, clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  for (int frame = 0; frame < 200; ++frame) {
    ViewerState v;
    v.position = {1.5 * frame / 200.0, 0.2 + 1.2 * frame / 200.0};
    v.velocity = {0.2, 0.18};
    (*cut)->Update(v);
    for (int s = 0; s < 4 && (*cut)->Step(); ++s) {
    }
  }
  const CutStats st = (*cut)->stats();
  EXPECT_EQ(st.load_errors, 0u) << st.last_error;
  EXPECT_GT(st.nodes_evicted, 0u);
  EXPECT_GT(with_reference, 20u);
  // Every cached residual's reference is cached: the cut holds all ancestors.
  for (std::int32_t n : (*cut)->cached_nodes()) {
    const std::int32_t ref = f->built.tree.nodes[static_cast<std::size_t>(n)].reference;
    if (ref != kNoNode) {
      EXPECT_TRUE((*cut)->cached(ref)) << "node " << n;
    }
  }
}

TEST(Cut, AViewerStandingStillEndsWithItsNearestImagesCached) {
  auto f = MakeGrid(16, 16, 0.1, "still");
  ManualClock clock;
  auto reader = BandwidthReader::Open(f->file, {1e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  CutOptions o;
  o.budget_mb = 0.05;  // a fraction of the tree: only what is near fits
  auto cut = Cut::Create(f->built.tree, **reader, testing::DecodeTestBlob, o, clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  ViewerState v;
  v.position = {0.93, 0.47};
  (*cut)->Update(v);
  int steps = 0;
  while ((*cut)->Step() && steps < 100000) ++steps;
  ASSERT_LT(steps, 100000);
  // The triangle of all captured images around the viewer, and the nearest one.
  nav::Delaunay2 all;
  std::vector<nav::Sample2> samples;
  for (std::size_t i = 0; i < f->viewpoints.size(); ++i) samples.push_back({i, f->viewpoints[i]});
  all.insert(samples);
  const nav::Location want = all.locate(v.position);
  const Surrounding got = (*cut)->Locate(v.position, nullptr);
  ASSERT_TRUE(got.inside);
  std::set<std::uint64_t> want_ids(want.ids.begin(), want.ids.begin() + want.size);
  std::set<std::uint64_t> got_ids(got.images.begin(), got.images.begin() + got.size);
  EXPECT_EQ(want_ids, got_ids);
  EXPECT_EQ(got.nearest_image, all.nearest(v.position, 1)[0]);
  EXPECT_EQ((*cut)->CheckInvariants(), "");
}

// Flips a byte of a node's blob in the file.
void Corrupt(const fs::path& file, std::uint64_t at) {
  std::fstream io(file, std::ios::in | std::ios::out | std::ios::binary);
  io.seekg(static_cast<std::streamoff>(at));
  char c = 0;
  io.read(&c, 1);
  c = static_cast<char>(c ^ 0x5a);
  io.seekp(static_cast<std::streamoff>(at));
  io.write(&c, 1);
}

TEST(Cut, ACorruptBlobIsReportedByNodeAndTheRestStillLoads) {
  auto f = MakeGrid(8, 8, 0.1, "corrupt");
  const auto& root = f->built.tree.nodes[static_cast<std::size_t>(f->built.tree.root)];
  // Corrupt a stored child of the root: it will be among the first fetched.
  std::int32_t victim = kNoNode;
  for (std::int32_t c : root.children) {
    if (f->built.tree.nodes[static_cast<std::size_t>(c)].stores_image()) victim = c;
  }
  ASSERT_NE(victim, kNoNode);
  Corrupt(f->file, f->built.tree.nodes[static_cast<std::size_t>(victim)].blob.offset + 30);
  ManualClock clock;
  auto reader = BandwidthReader::Open(f->file, {1e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  CutOptions o;
  o.budget_mb = 10;
  auto cut = Cut::Create(f->built.tree, **reader, testing::DecodeTestBlob, o, clock);
  ASSERT_TRUE(cut.ok());
  (*cut)->Update(ViewerState{});
  for (int i = 0; i < 500; ++i) (*cut)->Step();
  const CutStats st = (*cut)->stats();
  EXPECT_GE(st.load_errors, 1u);
  EXPECT_NE(st.last_error.find("node " + std::to_string(victim)), std::string::npos)
      << st.last_error;
  EXPECT_NE(st.last_error.find("CRC"), std::string::npos) << st.last_error;
  EXPECT_FALSE((*cut)->cached(victim));
  EXPECT_GT(st.cached_nodes, 1u);  // the other subtree came in
  EXPECT_EQ((*cut)->CheckInvariants(), "");
}

TEST(Cut, AFileTruncatedUnderTheCutIsAShortReadNamingTheNode) {
  auto f = MakeGrid(8, 8, 0.1, "truncated");
  ManualClock clock;
  auto reader = BandwidthReader::Open(f->file, {1e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  CutOptions o;
  o.budget_mb = 10;
  auto cut = Cut::Create(f->built.tree, **reader, testing::DecodeTestBlob, o, clock);
  ASSERT_TRUE(cut.ok());
  // Cut the file to the root's blob only, after the tree was checked against it.
  const auto& root = f->built.tree.nodes[static_cast<std::size_t>(f->built.tree.root)];
  fs::resize_file(f->file, root.blob.offset + root.blob.size);
  (*cut)->Update(ViewerState{});
  for (int i = 0; i < 50; ++i) (*cut)->Step();
  const CutStats st = (*cut)->stats();
  EXPECT_GE(st.load_errors, 1u);
  EXPECT_NE(st.last_error.find("node "), std::string::npos) << st.last_error;
  EXPECT_NE(st.last_error.find("short read"), std::string::npos) << st.last_error;
  EXPECT_EQ((*cut)->CheckInvariants(), "");
}

TEST(Prefetcher, ThreadServesFramesAndPinnedImagesStay) {
  auto f = MakeGrid(16, 16, 0.1, "thread");
  auto p = GridPrefetcher(*f, 50e6, 30, PrefetcherOptions{}.fetch_threads);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  ViewerState v;
  v.position = {0.25, 0.25};
  (*p)->SetViewer(v);
  ASSERT_TRUE((*p)->WaitIdle(10));
  auto locator = (*p)->NewLocator();
  Prefetcher::Frame frame = (*p)->Acquire(v.position, locator.get());
  ASSERT_TRUE(frame.surrounding().inside);
  for (int k = 0; k < 3; ++k) EXPECT_NE(frame.images()[static_cast<std::size_t>(k)], nullptr);
  // Walk away to the far corner: the pinned nodes must survive the swaps there.
  v.position = {1.45, 1.45};
  (*p)->SetViewer(v);
  ASSERT_TRUE((*p)->WaitIdle(10));
  const auto resident = (*p)->Resident();
  const std::set<std::int32_t> res(resident.begin(), resident.end());
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(res.count(frame.surrounding().nodes[static_cast<std::size_t>(k)]))
        << "pinned node evicted";
  }
  EXPECT_EQ((*p)->CheckInvariants(), "");
  const CutStats st = (*p)->stats();
  EXPECT_GT(st.nodes_evicted, 0u);
  EXPECT_GT(st.bytes_read, 0u);
  EXPECT_GE(st.bytes_read, st.bytes_cached);  // every cached byte came through the reader
  frame = Prefetcher::Frame{};                // unpins
  Prefetcher::Frame there = (*p)->Acquire(v.position, locator.get());
  EXPECT_TRUE(there.surrounding().inside);
}

// GIVEN a fetch in flight, WHEN another fetch thread plans, THEN it takes another node and does
// not evict the in-flight node's parent (its commit would find the node gone from the fetch list).
TEST(Cut, PlanSkipsNodesInFlightAndKeepsTheirParents) {
  auto f = MakeGrid(8, 8, 0.1, "in_flight");
  ManualClock clock;
  auto reader = BandwidthReader::Open(f->file, {0, false}, clock);
  ASSERT_TRUE(reader.ok());
  auto cut = Cut::Create(f->built.tree, **reader, testing::DecodeTestBlob, CutOptions{}, clock);
  ASSERT_TRUE(cut.ok());
  (*cut)->Update(ViewerState{});
  auto first = (*cut)->Plan();
  ASSERT_TRUE(first.has_value());
  Cut::InFlight flying;
  flying.Add(*first);
  auto second = (*cut)->Plan(&flying);
  ASSERT_TRUE(second.has_value());
  EXPECT_NE(second->node, first->node);
  const std::int32_t parent = f->built.tree.nodes[static_cast<std::size_t>(first->node)].parent;
  for (std::int32_t e : second->evictions) EXPECT_NE(e, parent);
  // Both commit: the cut holds both and its invariants.
  EXPECT_TRUE((*cut)->Commit(*second, (*cut)->Fetch(*second)));
  EXPECT_TRUE((*cut)->Commit(*first, (*cut)->Fetch(*first)));
  EXPECT_EQ((*cut)->CheckInvariants(), "");
}

// Four fetch threads under a budget of a few images, the viewer moving all the while: the cut
// stays whole after every move, no fetch fails, and the viewer ends up surrounded.
TEST(Prefetcher, SeveralFetchThreadsKeepTheCutWhole) {
  auto f = MakeGrid(16, 16, 0.1, "fetch_threads");
  auto p = GridPrefetcher(*f, 0, 200, 4);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  auto locator = (*p)->NewLocator();
  ViewerState v;
  for (int k = 0; k < 200; ++k) {
    const double t = 0.05 * k;
    v.position = {0.75 + 0.6 * std::cos(t), 0.75 + 0.6 * std::sin(t)};
    v.velocity = {-0.6 * std::sin(t), 0.6 * std::cos(t)};
    (*p)->SetViewer(v);
    Prefetcher::Frame frame = (*p)->Acquire(v.position, locator.get());
    std::this_thread::sleep_for(std::chrono::microseconds(500));
    ASSERT_EQ((*p)->CheckInvariants(), "") << "after move " << k;
  }
  ASSERT_TRUE((*p)->WaitIdle(10));
  EXPECT_TRUE((*p)->Acquire(v.position, locator.get()).surrounding().inside);
  const CutStats st = (*p)->stats();
  EXPECT_EQ(st.load_errors, 0u) << st.last_error;
  EXPECT_GT(st.nodes_evicted, 0u);
  EXPECT_GE(st.bytes_read, st.bytes_cached);
  PrefetcherOptions bad;
  bad.fetch_threads = 0;
  EXPECT_NE(bad.Validate().message().find("fetch_threads"), std::string::npos);
}

}  // namespace
}  // namespace soi::prefetch
