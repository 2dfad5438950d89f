#pragma once
/// \file thread_pool.hpp
/// A small pool of worker threads for the parallel stages inside one segment() call (the
/// Segmenter's Workspace owns one). parallel_for(n, fn) calls fn(i) once for every i in
/// [0, n), the caller's thread taking items as the workers do, and returns when all are done.
/// Items are handed out one at a time in ascending order, so which thread runs an item is not
/// fixed: a stage stays bit-identical to its serial form when every item writes only its own
/// outputs and the caller combines them in item order afterwards.
///
/// parallel_for_rows(n, fn) is the same loop for items that stand for parts of an image (bands
/// of rows): thread t (the caller is 0) starts on the t-th of size() contiguous runs of items,
/// so a band lands on the same core in every pass over the frame and in every frame, where that
/// core's cache holds the rows it wrote; a thread that finishes its run takes items from the end
/// of the others'. Which thread runs an item is still not fixed, so the same rule holds.
///
/// A pool of size 1 (the default) starts no thread and runs everything on the caller. A pool
/// moves but does not copy: its threads have one owner.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "gestalt/core/error.hpp"

namespace gestalt {

/// Worker threads that share out the items of one loop at a time (see the file comment).
class ThreadPool {
public:
  /// Threads a pool of `threads` runs with: 0 means std::thread::hardware_concurrency().
  static int resolve(int threads) { return threads == 0 ? int(std::max(1u, std::thread::hardware_concurrency())) : threads; }

  ThreadPool() = default;
  /// A pool of `threads` threads, the caller's included (0: hardware concurrency).
  explicit ThreadPool(int threads) { resize(threads); }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  ThreadPool(ThreadPool&&) noexcept = default;      ///< takes the other pool's workers
  ThreadPool& operator=(ThreadPool&& o) noexcept {  ///< stops this pool's workers, takes the other's
    if (this != &o) {
      stop();
      state_ = std::move(o.state_);
    }
    return *this;
  }
  ~ThreadPool() { stop(); }

  /// Threads that run a loop, the caller's included.
  int size() const noexcept { return state_ ? int(state_->workers.size()) + 1 : 1; }

  /// Makes the pool `threads` threads in all (0: hardware concurrency), starting or stopping
  /// workers only when the number changes. Throws InvalidArgument outside [0, 256].
  void resize(int threads) {
    detail::require(threads >= 0 && threads <= 256, "ThreadPool: threads must be in [0, 256] (0: hardware concurrency)");
    const int n = resolve(threads);
    if (n == size()) return;
    stop();
    if (n == 1) return;
    state_ = std::make_unique<State>();
    state_->runs = std::vector<Run>(std::size_t(n));
    for (int t = 1; t < n; ++t) state_->workers.emplace_back([s = state_.get(), t] { s->work(t); });
  }

  /// Calls fn(i) for every i in [0, n), spread over the pool's threads; returns when all calls
  /// have returned. The first exception an item throws is rethrown here (items not yet started
  /// are skipped). Not reentrant: fn must not call parallel_for of the same pool.
  template <class Fn>
  void parallel_for(std::size_t n, Fn&& fn) {
    loop(n, fn, false);
  }

  /// parallel_for for items that are bands of an image, each thread starting on its own run of
  /// them (see the file comment). Throws InvalidArgument when n does not fit 32 bits.
  template <class Fn>
  void parallel_for_rows(std::size_t n, Fn&& fn) {
    detail::require(n <= std::numeric_limits<std::uint32_t>::max(), "ThreadPool::parallel_for_rows: more than 2^32 - 1 items");
    loop(n, fn, true);
  }

private:
  /// How long a worker that finished an item watches for the next loop before it sleeps, and
  /// the caller that finished its items for the workers to finish theirs.
  static constexpr int kSpinMicroseconds = 200;
  /// The items [front, back) of one thread's run, packed into one word (front in the high half)
  /// so that the owner taking the front and a helper taking the back never take the same item.
  struct alignas(64) Run {
    std::atomic<std::uint64_t> range{0};
  };
  struct Job {
    void (*call)(void*, std::size_t) = nullptr;
    void* fn = nullptr;
    std::size_t n = 0;
    bool by_runs = false;  ///< parallel_for_rows: items from State::runs
    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    std::atomic<int> active{0};  ///< workers inside run(); changed under State::m
    std::exception_ptr error;
  };
  struct State {
    std::vector<std::thread> workers;
    std::mutex m;
    std::condition_variable wake, done;
    Job* job = nullptr;
    std::atomic<std::size_t> generation{0};  ///< loops started; written under m
    bool quit = false;

    std::vector<Run> runs;  ///< one per thread, the caller's first

    /// Calls item i of j; the first exception is kept for the caller.
    void call(Job& j, std::size_t i) {
      try {
        j.call(j.fn, i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(m);
        if (!j.error) j.error = std::current_exception();
        j.failed = true;
      }
    }
    /// Takes the front (own run) or the back (another's) item of run r; false when it is empty.
    static bool take(Run& r, bool front, std::size_t& item) {
      std::uint64_t v = r.range.load(std::memory_order_relaxed);
      for (;;) {
        const std::uint64_t f = v >> 32, b = v & 0xffffffffu;
        if (f >= b) return false;
        const std::uint64_t next = front ? ((f + 1) << 32 | b) : (f << 32 | (b - 1));
        if (r.range.compare_exchange_weak(v, next, std::memory_order_relaxed)) {
          item = std::size_t(front ? f : b - 1);
          return true;
        }
      }
    }
    /// Takes items of job until none is left; t is the thread's index (the caller's is 0).
    void run(Job& j, int t) {
      if (j.by_runs) {
        const std::size_t T = runs.size();
        std::size_t i = 0;
        for (std::size_t k = 0; k < T; ++k) {
          Run& r = runs[(std::size_t(t) + k) % T];
          while (!j.failed.load(std::memory_order_relaxed) && take(r, k == 0, i)) call(j, i);
        }
        return;
      }
      for (;;) {
        const std::size_t i = j.next.fetch_add(1, std::memory_order_relaxed);
        if (i >= j.n || j.failed.load(std::memory_order_relaxed)) return;
        call(j, i);
      }
    }
    void work(int t) {
      std::size_t seen = 0;
      std::unique_lock<std::mutex> lock(m);
      for (;;) {
        // The stages of one frame start their loops a few microseconds apart: a worker that just
        // finished one watches for the next for a moment before it sleeps, since waking a
        // sleeping thread costs more than a short loop.
        if (!quit && !(job && generation.load(std::memory_order_relaxed) != seen)) {
          lock.unlock();
          const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(kSpinMicroseconds);
          while (generation.load(std::memory_order_acquire) == seen && std::chrono::steady_clock::now() < until) std::this_thread::yield();
          lock.lock();
        }
        wake.wait(lock, [&] { return quit || (job && generation.load(std::memory_order_relaxed) != seen); });
        if (quit) return;
        seen = generation.load(std::memory_order_relaxed);
        Job& j = *job;
        ++j.active;
        lock.unlock();
        run(j, t);
        lock.lock();
        if (--j.active == 0) done.notify_all();
      }
    }
  };
  template <class Fn>
  void loop(std::size_t n, Fn& fn, bool by_runs) {
    if (n == 0) return;
    if (!state_ || n == 1) {
      for (std::size_t i = 0; i < n; ++i) fn(i);
      return;
    }
    State& s = *state_;
    using F = std::remove_reference_t<Fn>;
    Job job;
    job.call = [](void* f, std::size_t i) { (*static_cast<F*>(f))(i); };
    job.fn = const_cast<void*>(static_cast<const void*>(&fn));
    job.n = n;
    job.by_runs = by_runs;
    if (by_runs) {
      // Run t is items [n·t/T, n·(t+1)/T). No worker is inside a loop now, so plain stores do;
      // publishing the job under the mutex orders them before any worker reads them.
      const std::size_t T = s.runs.size();
      for (std::size_t t = 0; t < T; ++t)
        s.runs[t].range.store(std::uint64_t(n * t / T) << 32 | std::uint64_t(n * (t + 1) / T), std::memory_order_relaxed);
    }
    {
      std::lock_guard<std::mutex> lock(s.m);
      s.job = &job;
      s.generation.fetch_add(1, std::memory_order_release);
    }
    s.wake.notify_all();
    s.run(job, 0);
    // Workers still inside the loop mostly finish within microseconds: watch for that before
    // sleeping, since being woken costs more (a worker entering late finds no item left).
    const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(kSpinMicroseconds);
    while (job.active.load(std::memory_order_acquire) != 0 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
    std::unique_lock<std::mutex> lock(s.m);
    s.done.wait(lock, [&] { return job.active.load(std::memory_order_relaxed) == 0; });
    s.job = nullptr;
    if (job.error) std::rethrow_exception(job.error);
  }
  void stop() {
    if (!state_) return;
    {
      std::lock_guard<std::mutex> lock(state_->m);
      state_->quit = true;
    }
    state_->wake.notify_all();
    for (auto& t : state_->workers) t.join();
    state_.reset();
  }
  std::unique_ptr<State> state_;
};

/// fn(i) for every i in [0, n): on pool's threads when one is given, else on the caller.
template <class Fn>
void parallel_for(ThreadPool* pool, std::size_t n, Fn&& fn) {
  if (pool)
    pool->parallel_for(n, fn);
  else
    for (std::size_t i = 0; i < n; ++i) fn(i);
}

/// parallel_for over bands of an image: ThreadPool::parallel_for_rows when a pool is given.
template <class Fn>
void parallel_for_rows(ThreadPool* pool, std::size_t n, Fn&& fn) {
  if (pool)
    pool->parallel_for_rows(n, fn);
  else
    for (std::size_t i = 0; i < n; ++i) fn(i);
}

/// fn(k) for every k in [0, n), the items on pool's threads being blocks of `block` consecutive
/// k (cheap items, such as the pairs of a relation stage, are not handed out one by one).
template <class Fn>
void parallel_for_blocks(ThreadPool* pool, std::size_t n, std::size_t block, Fn&& fn) {
  parallel_for(pool, (n + block - 1) / block, [&](std::size_t b) {
    for (std::size_t k = b * block; k < std::min(n, (b + 1) * block); ++k) fn(k);
  });
}

}  // namespace gestalt
