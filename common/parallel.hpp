#pragma once
/// @file
/// The one worker pool of the project's sweeps and studies: `jobs` threads take the items
/// 0 … n−1 from one queue in order. The first exception thrown by an item is rethrown on
/// the calling thread once every worker has stopped; after it (or once `stop` is set) no
/// new item starts. Items must not share mutable state unless they guard it.

#include <atomic>
#include <cstddef>
#include <functional>

namespace shakedown {

/// Runs `body(k)` for k = 0 … n−1 on min(jobs, n) threads (at least one).
void parallel_for(std::size_t n, int jobs, const std::function<void(std::size_t)>& body,
                  const std::atomic<bool>* stop = nullptr);

}  // namespace shakedown
