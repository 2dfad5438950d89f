#pragma once
/// \file thread_pool.hpp
/// A small pool of worker threads for the parallel stages inside one segment() call (the
/// Segmenter's Workspace owns one). parallel_for(n, fn) calls fn(i) once for every i in
/// [0, n), the caller's thread taking items as the workers do, and returns when all are done.
/// Items are handed out one at a time in ascending order, so which thread runs an item is not
/// fixed: a stage stays bit-identical to its serial form when every item writes only its own
/// outputs and the caller combines them in item order afterwards.
///
/// A pool of size 1 (the default) starts no thread and runs everything on the caller. A pool
/// moves but does not copy: its threads have one owner.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <exception>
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
    for (int t = 1; t < n; ++t) state_->workers.emplace_back([s = state_.get()] { s->work(); });
  }

  /// Calls fn(i) for every i in [0, n), spread over the pool's threads; returns when all calls
  /// have returned. The first exception an item throws is rethrown here (items not yet started
  /// are skipped). Not reentrant: fn must not call parallel_for of the same pool.
  template <class Fn>
  void parallel_for(std::size_t n, Fn&& fn) {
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
    {
      std::lock_guard<std::mutex> lock(s.m);
      s.job = &job;
      s.generation.fetch_add(1, std::memory_order_release);
    }
    s.wake.notify_all();
    s.run(job);
    std::unique_lock<std::mutex> lock(s.m);
    s.done.wait(lock, [&] { return job.active == 0; });
    s.job = nullptr;
    if (job.error) std::rethrow_exception(job.error);
  }

private:
  /// How long a worker that finished an item watches for the next loop before it sleeps.
  static constexpr int kSpinMicroseconds = 200;
  struct Job {
    void (*call)(void*, std::size_t) = nullptr;
    void* fn = nullptr;
    std::size_t n = 0;
    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    int active = 0;  ///< workers inside run(), under State::m
    std::exception_ptr error;
  };
  struct State {
    std::vector<std::thread> workers;
    std::mutex m;
    std::condition_variable wake, done;
    Job* job = nullptr;
    std::atomic<std::size_t> generation{0};  ///< loops started; written under m
    bool quit = false;

    /// Takes items of job until none is left.
    void run(Job& j) {
      for (;;) {
        const std::size_t i = j.next.fetch_add(1, std::memory_order_relaxed);
        if (i >= j.n || j.failed.load(std::memory_order_relaxed)) return;
        try {
          j.call(j.fn, i);
        } catch (...) {
          std::lock_guard<std::mutex> lock(m);
          if (!j.error) j.error = std::current_exception();
          j.failed = true;
        }
      }
    }
    void work() {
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
        run(j);
        lock.lock();
        if (--j.active == 0) done.notify_all();
      }
    }
  };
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

/// fn(k) for every k in [0, n), the items on pool's threads being blocks of `block` consecutive
/// k (cheap items, such as the pairs of a relation stage, are not handed out one by one).
template <class Fn>
void parallel_for_blocks(ThreadPool* pool, std::size_t n, std::size_t block, Fn&& fn) {
  parallel_for(pool, (n + block - 1) / block, [&](std::size_t b) {
    for (std::size_t k = b * block; k < std::min(n, (b + 1) * block); ++k) fn(k);
  });
}

}  // namespace gestalt
