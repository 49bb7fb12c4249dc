// The one worker-pool loop of the tools: items 0..n-1 handed out in order to `workers` threads
// (work stealing by an atomic counter, so uneven items balance). Used where the items are
// independent (frames, sweep points, bank-bound directions, rendered tiles).
#pragma once
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace volmem {

// Worker count for a request of `requested` threads (0 = every core), never more than the items.
inline unsigned worker_count(unsigned requested, size_t items) {
  unsigned w = requested ? requested : std::max(1u, std::thread::hardware_concurrency());
  return unsigned(std::max<size_t>(1, std::min<size_t>(w, items)));
}

// Calls body(i) for every i in [0, n) on worker_count(requested, n) threads; with one worker it
// runs on the calling thread. The first exception a body throws stops the hand-out of further
// items and is rethrown here after every thread has joined. With requested >= n every item gets a
// thread of its own and all n run at once, so the bodies may wait for one another (a std::barrier
// of n), provided none leaves early by throwing.
template <class Body>
void parallel_for(size_t n, unsigned requested, Body&& body) {
  const unsigned workers = worker_count(requested, n);
  if (workers <= 1) {
    for (size_t i = 0; i < n; ++i) body(i);
    return;
  }
  std::atomic<size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mu;
  auto work = [&] {
    for (size_t i; (i = next.fetch_add(1)) < n;) {
      try {
        body(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mu);
        if (!failure) failure = std::current_exception();
        next.store(n);
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers);
  for (unsigned t = 0; t < workers; ++t) pool.emplace_back(work);
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace volmem
