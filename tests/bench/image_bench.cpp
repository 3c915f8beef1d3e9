// Benchmarks are being written; see docs/images.md.
#include <benchmark/benchmark.h>
BENCHMARK_MAIN();
