// A parallel loop over independent items that keeps the first error, for batch work (exports,
// compression, offline tracking, the error model, fiducial planning). Not for real-time paths:
// it starts its threads on each call.
#pragma once

#include <cstddef>
#include <functional>

#include "soi/common/core/status.hpp"

namespace soi {

// Runs job(worker, i) for every i in [0, n) on `threads` threads (at least one; the calling
// thread is worker 0, the others 1 .. threads - 1, so `worker` can index per-thread state).
// Items are taken in increasing order but finish in any. After the first failed item no new
// item starts; that item's error is returned once every running item is done.
Status ParallelFor(std::size_t n, int threads,
                   const std::function<Status(int worker, std::size_t i)>& job);

}  // namespace soi
