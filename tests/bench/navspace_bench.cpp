// Point location in the navigation spaces: a Locator walking from the previous query's simplex,
// for coherent (viewer moving in small steps) and random queries, against the baseline of
// locating the same queries without a hint (a walk from a fixed hull simplex) in the same run.
// Counters: ns_per_query (with the hint), baseline_ns_per_query and speedup_ratio = baseline /
// hinted. Build time of the 2-D space for 100,000 points, bulk (spatially sorted) against
// one-by-one insertion without hints (build_speedup_ratio).
#include <benchmark/benchmark.h>

#include <chrono>
#include <numbers>
#include <random>

#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/navspace/delaunay3.hpp"
#include "soi/common/navspace/sphere.hpp"

namespace soi::nav {
namespace {

using geom::Vec2d;
using geom::Vec3d;
constexpr int kQueries = 10000;

std::vector<Sample2> Plane(std::size_t n) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1000.0);
  std::vector<Sample2> s;
  for (std::size_t i = 0; i < n; ++i) s.push_back({i, Vec2d(u(rng), u(rng))});
  return s;
}

const Delaunay2& Plane100k() {
  static const Delaunay2* dt = [] {
    auto* d = new Delaunay2;
    (void)d->insert(Plane(100000));
    return d;
  }();
  return *dt;
}

const SphereDelaunay& Sphere20k() {
  static const SphereDelaunay* dt = [] {
    auto* d = new SphereDelaunay;
    std::mt19937_64 rng(2);
    std::normal_distribution<double> g;
    std::vector<SphereSample> s;
    for (SampleId i = 0; i < 20000; ++i) s.push_back({i, Vec3d(g(rng), g(rng), g(rng))});
    (void)d->insert(s);
    return d;
  }();
  return *dt;
}

// A 20 x 20 camera grid over 50 synchronised frames: exact time planes.
const Delaunay3& Spacetime20k() {
  static const Delaunay3* dt = [] {
    auto* d = new Delaunay3;
    std::vector<Sample3> s;
    for (int t = 0; t < 50; ++t) {
      for (int j = 0; j < 20; ++j) {
        for (int i = 0; i < 20; ++i) {
          s.push_back({static_cast<SampleId>((t * 20 + j) * 20 + i), Vec3d(i, j, 0.5 * t)});
        }
      }
    }
    (void)d->insert(s);
    return d;
  }();
  return *dt;
}

template <typename V>
std::vector<V> Path(const V& lo, const V& hi, double step, bool coherent, std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g;
  std::vector<V> out;
  V p = (lo + hi) / 2;
  V dir = V::Zero();
  for (int k = 0; k < kQueries; ++k) {
    if (coherent) {
      // A smooth wander: the heading turns a little each step, bouncing off the box.
      for (int d = 0; d < p.size(); ++d) dir[d] = 0.9 * dir[d] + 0.1 * g(rng);
      if (dir.norm() > 0) p += step * dir.normalized();
      p = p.cwiseMax(lo).cwiseMin(hi);
    } else {
      for (int d = 0; d < p.size(); ++d) p[d] = lo[d] + (hi[d] - lo[d]) * u(rng);
    }
    out.push_back(p);
  }
  return out;
}

template <typename Space, typename Locator, typename V>
void RunLocate(benchmark::State& state, const Space& space, const std::vector<V>& queries) {
  Locator loc(space);
  double sink = 0.0;
  for (auto _ : state) {
    for (const V& q : queries) sink += loc.locate(q).weights[0];
  }
  benchmark::DoNotOptimize(sink);
  const std::uint64_t steps_before = loc.stepsWalked();
  // One more timed pass each way, measured identically, for the ratio.
  auto per_query_ns = [&](auto&& locate_one) {
    double sum = 0.0;
    const auto t0 = std::chrono::steady_clock::now();
    for (const V& q : queries) sum += locate_one(q).weights[0];
    benchmark::DoNotOptimize(sum);
    return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() /
           static_cast<double>(queries.size());
  };
  const double hinted_ns = per_query_ns([&](const V& q) { return loc.locate(q); });
  const double steps =
      static_cast<double>(loc.stepsWalked() - steps_before) / static_cast<double>(queries.size());
  const double base_ns = per_query_ns([&](const V& q) { return space.locate(q); });
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(queries.size()));
  state.counters["ns_per_query"] = hinted_ns;
  state.counters["baseline_ns_per_query"] = base_ns;
  state.counters["speedup_ratio"] = base_ns / hinted_ns;
  state.counters["steps_per_query"] = steps;
}

void BM_Plane100kCoherent(benchmark::State& state) {
  // Steps of 0.5 against a mean sample spacing of about 3.2.
  const auto q = Path<Vec2d>(Vec2d(10, 10), Vec2d(990, 990), 0.5, true, 3);
  RunLocate<Delaunay2, Locator2>(state, Plane100k(), q);
}
void BM_Plane100kRandom(benchmark::State& state) {
  const auto q = Path<Vec2d>(Vec2d(0, 0), Vec2d(1000, 1000), 0, false, 4);
  RunLocate<Delaunay2, Locator2>(state, Plane100k(), q);
}
void BM_Sphere20kCoherent(benchmark::State& state) {
  const auto q = Path<Vec3d>(Vec3d(-1, -1, -1), Vec3d(1, 1, 1), 0.003, true, 5);
  RunLocate<SphereDelaunay, SphereLocator>(state, Sphere20k(), q);
}
void BM_Sphere20kRandom(benchmark::State& state) {
  const auto q = Path<Vec3d>(Vec3d(-1, -1, -1), Vec3d(1, 1, 1), 0, false, 6);
  RunLocate<SphereDelaunay, SphereLocator>(state, Sphere20k(), q);
}
void BM_Spacetime20kCoherent(benchmark::State& state) {
  const auto q = Path<Vec3d>(Vec3d(0, 0, 0), Vec3d(19, 19, 24.5), 0.1, true, 7);
  RunLocate<Delaunay3, Locator3>(state, Spacetime20k(), q);
}
void BM_Spacetime20kRandom(benchmark::State& state) {
  const auto q = Path<Vec3d>(Vec3d(0, 0, 0), Vec3d(19, 19, 24.5), 0, false, 8);
  RunLocate<Delaunay3, Locator3>(state, Spacetime20k(), q);
}

void BM_Plane100kBuild(benchmark::State& state) {
  const auto samples = Plane(100000);
  for (auto _ : state) {
    Delaunay2 dt;
    benchmark::DoNotOptimize(dt.insert(samples));
  }
  auto t0 = std::chrono::steady_clock::now();
  {
    Delaunay2 dt;
    benchmark::DoNotOptimize(dt.insert(samples));
  }
  const double bulk_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  t0 = std::chrono::steady_clock::now();
  Delaunay2 one_by_one;
  for (const auto& s : samples) one_by_one.insert(s.id, s.position);
  const double base_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  state.counters["bulk_s"] = bulk_s;
  state.counters["baseline_one_by_one_s"] = base_s;
  state.counters["build_speedup_ratio"] = base_s / bulk_s;
  state.counters["points"] = static_cast<double>(samples.size());
}

BENCHMARK(BM_Plane100kCoherent)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Plane100kRandom)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sphere20kCoherent)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sphere20kRandom)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Spacetime20kCoherent)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Spacetime20kRandom)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Plane100kBuild)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace soi::nav

BENCHMARK_MAIN();
