// Dataset append throughput for 300 KB frames under several durability policies, beside plain
// write() of the same bytes (with and without an fdatasync per frame) measured in the same run,
// and index scan speed beside a bare CRC32C pass over the same bytes. Ratios are printed as the
// counters vs_plain_write and vs_crc_pass.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <unistd.h>

#include <filesystem>
#include <random>

#include "soi/common/dataset/crc32c.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/dataset/writer.hpp"

namespace {

using namespace soi::dataset;

constexpr size_t kFrameBytes = size_t{300} * 1024;
constexpr int kBatch = 30;  // frames per iteration
constexpr int kIterations = 8;

const std::vector<std::vector<uint8_t>>& Frames() {
  static const auto frames = [] {
    std::vector<std::vector<uint8_t>> f(kBatch, std::vector<uint8_t>(kFrameBytes));
    std::mt19937_64 rng(5);
    for (auto& v : f) {
      for (auto& b : v) b = static_cast<uint8_t>(rng());
    }
    return f;
  }();
  return frames;
}

std::filesystem::path BenchDir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() /
           ("soi-dataset-bench-" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

double g_plain_write_rate = 0;  // bytes/s of the baseline, set by the first benchmark
double g_crc_rate = 0;

FrameRecord Record(uint64_t n) {
  FrameRecord r;
  r.frame_number = n;
  r.capture_time_ns = static_cast<int64_t>(n) * 33'000'000;
  r.detections.resize(4);
  return r;
}

// `secs`: wall time of the timed loop, measured by the benchmark itself.
void SetRates(benchmark::State& state, double baseline, double secs) {
  const double bytes = static_cast<double>(state.iterations()) * kBatch * kFrameBytes;
  state.SetBytesProcessed(static_cast<int64_t>(bytes));
  state.counters["frames_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * kBatch, benchmark::Counter::kIsRate);
  if (baseline > 0) {
    // MB/s of this run over MB/s of the plain write() baseline.
    state.counters["vs_plain_write"] = bytes / secs / baseline;
  }
}

void PlainWrite(benchmark::State& state, bool sync_each) {
  const auto dir = BenchDir(sync_each ? "plain-sync" : "plain");
  const auto path = dir / "frames.bin";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    state.SkipWithError("cannot open the baseline file");
    return;
  }
  double secs = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& f : Frames()) {
      if (::write(fd, f.data(), f.size()) != static_cast<ssize_t>(f.size())) {
        state.SkipWithError("write failed");
        break;
      }
      if (sync_each) ::fdatasync(fd);
    }
    secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.PauseTiming();
    if (::ftruncate(fd, 0) != 0 || ::lseek(fd, 0, SEEK_SET) != 0) state.SkipWithError("reset");
    state.ResumeTiming();
  }
  ::close(fd);
  std::filesystem::remove_all(dir);
  if (!sync_each) {
    g_plain_write_rate = static_cast<double>(state.iterations()) * kBatch * kFrameBytes / secs;
  }
  SetRates(state, sync_each ? g_plain_write_rate : 0, secs);
}

void BM_PlainWrite(benchmark::State& state) {
  PlainWrite(state, false);
}
void BM_PlainWriteFdatasyncEachFrame(benchmark::State& state) {
  PlainWrite(state, true);
}

void Append(benchmark::State& state, uint32_t every_frames, int every_ms) {
  const auto dir =
      BenchDir("append-" + std::to_string(every_frames) + "-" + std::to_string(every_ms));
  WriterOptions opt;
  opt.segment_max_bytes = 64ull << 20;
  opt.durability.every_frames = every_frames;
  opt.durability.every_interval = std::chrono::milliseconds(every_ms);
  uint64_t n = 0;
  double secs = 0;
  for (auto _ : state) {
    state.PauseTiming();
    std::filesystem::remove_all(dir);
    auto w = DatasetWriter::Create(dir, Metadata{}, opt);
    if (!w.ok()) {
      state.SkipWithError(w.status().ToString().c_str());
      break;
    }
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& f : Frames()) {
      if (!(*w)->Append(Record(n++), f).ok()) state.SkipWithError("append failed");
    }
    if (!(*w)->Commit().ok()) state.SkipWithError("commit failed");
    secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.PauseTiming();
    w->reset();
    state.ResumeTiming();
  }
  std::filesystem::remove_all(dir);
  SetRates(state, g_plain_write_rate, secs);
}

void BM_AppendCommitEveryFrame(benchmark::State& state) {
  Append(state, 1, 0);
}
void BM_AppendCommitEvery10Frames(benchmark::State& state) {
  Append(state, 10, 0);
}
void BM_AppendCommitEvery100ms(benchmark::State& state) {
  Append(state, 0, 100);
}

std::vector<uint8_t> IndexImage(size_t records) {
  const auto h = EncodeIndexFileHeader();
  std::vector<uint8_t> bytes(h.begin(), h.end());
  for (size_t i = 0; i < records; ++i) {
    FrameRecord r = Record(i);
    r.frame_length = kFrameBytes;
    r.segment_offset = i * kFrameBytes;
    (void)EncodeRecord(r, bytes);
  }
  return bytes;
}

void BM_CrcPass(benchmark::State& state) {
  const auto bytes = IndexImage(20000);
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) benchmark::DoNotOptimize(Crc32c(bytes));
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  g_crc_rate = static_cast<double>(state.iterations()) * static_cast<double>(bytes.size()) / secs;
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(bytes.size()));
  state.SetLabel(Crc32cIsHardware() ? "sse4.2" : "boost");
}

void BM_IndexScan(benchmark::State& state) {
  const auto bytes = IndexImage(20000);
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) {
    auto scan = ParseIndex(bytes);
    if (!scan.ok() || scan->entries.size() != 20000) state.SkipWithError("scan failed");
    benchmark::DoNotOptimize(scan);
  }
  const double total = static_cast<double>(state.iterations()) * static_cast<double>(bytes.size());
  state.SetBytesProcessed(static_cast<int64_t>(total));
  state.counters["records_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * 20000, benchmark::Counter::kIsRate);
  if (g_crc_rate > 0) {
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.counters["vs_crc_pass"] = total / secs / g_crc_rate;  // scan speed / bare CRC speed
  }
}

}  // namespace

// Baselines first: later benchmarks divide by their rates.
BENCHMARK(BM_PlainWrite)->Iterations(kIterations)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PlainWriteFdatasyncEachFrame)
    ->Iterations(kIterations)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_AppendCommitEveryFrame)
    ->Iterations(kIterations)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_AppendCommitEvery10Frames)
    ->Iterations(kIterations)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_AppendCommitEvery100ms)
    ->Iterations(kIterations)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_CrcPass)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IndexScan)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
