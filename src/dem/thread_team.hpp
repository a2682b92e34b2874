#pragma once
// A fixed team of threads that run one function together and meet at spinning barriers.
//
// Why not std::barrier or a condition variable: a DEM step of 2000 grains takes ~20 us and
// needs two meeting points, so the wake-up latency of a futex (tens of us) would eat the gain
// of the second thread. Workers spin (with a pause hint) while a job runs and between jobs for
// a short while, then yield, so an idle team does not hog a core forever.
#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define NLRHEO_PAUSE() _mm_pause()
#else
#define NLRHEO_PAUSE() ((void)0)
#endif

namespace nlrheo::dem::detail {

class ThreadTeam {
 public:
  explicit ThreadTeam(int n) : n_(n < 1 ? 1 : n), arrived_(static_cast<std::size_t>(n_)) {
    for (int t = 1; t < n_; ++t) workers_.emplace_back([this, t] { worker(t); });
  }
  ~ThreadTeam() {
    quit_.store(true, std::memory_order_release);
    epoch_.fetch_add(1, std::memory_order_acq_rel);
    for (auto& w : workers_) w.join();
  }
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  int size() const { return n_; }

  /// Runs fn(tid) on all threads (tid 0 = caller) and returns when all are done.
  /// fn must not throw.
  void run(const std::function<void(int)>& fn) {
    if (n_ == 1) {
      fn(0);
      return;
    }
    job_ = &fn;
    done_.store(0, std::memory_order_relaxed);
    epoch_.fetch_add(1, std::memory_order_acq_rel);
    fn(0);
    int spins = 0;
    while (done_.load(std::memory_order_acquire) != n_ - 1) {
      if (++spins < 4000) NLRHEO_PAUSE();
      else std::this_thread::yield();
    }
  }

  /// Barrier for the threads inside run(). Each thread counts its arrivals in a cache line of
  /// its own and waits until every other thread has arrived as often: no read-modify-write on
  /// a shared line (with two threads, each arrival is one line passed to the other core).
  /// Counts only grow, so a thread that is already at the next barrier lets a late one pass.
  void barrier(int tid) {
    if (n_ == 1) return;
    Arrivals& mine = arrived_[static_cast<std::size_t>(tid)];
    const std::uint64_t k = mine.local + 1;
    mine.local = k;
    mine.count.store(k, std::memory_order_release);
    for (int t = 0; t < n_; ++t) {
      if (t == tid) continue;
      const std::atomic<std::uint64_t>& other = arrived_[static_cast<std::size_t>(t)].count;
      // On a busy machine the partner thread may be descheduled: after a short spin, give
      // the core away rather than burn the partner's time slice.
      int spins = 0;
      while (other.load(std::memory_order_acquire) < k) {
        if (++spins < 4000) NLRHEO_PAUSE();
        else std::this_thread::yield();
      }
    }
  }

  /// [begin, end) of thread tid's share of n items.
  static void share(std::size_t n, int tid, int nt, std::size_t& b, std::size_t& e) {
    b = n * static_cast<std::size_t>(tid) / static_cast<std::size_t>(nt);
    e = n * static_cast<std::size_t>(tid + 1) / static_cast<std::size_t>(nt);
  }

 private:
  void worker(int tid) {
    std::uint64_t seen = 0;
    for (;;) {
      std::uint64_t spins = 0;
      std::uint64_t now;
      while ((now = epoch_.load(std::memory_order_acquire)) == seen) {
        if (++spins < (1u << 16)) NLRHEO_PAUSE();
        else std::this_thread::yield();
      }
      seen = now;
      if (quit_.load(std::memory_order_acquire)) return;
      (*job_)(tid);
      done_.fetch_add(1, std::memory_order_acq_rel);
    }
  }

  struct alignas(64) Arrivals {
    std::atomic<std::uint64_t> count{0};  // read by the other threads
    std::uint64_t local = 0;              // the owner's copy
  };
  int n_;
  std::vector<Arrivals> arrived_;
  std::vector<std::thread> workers_;
  const std::function<void(int)>* job_ = nullptr;
  alignas(64) std::atomic<std::uint64_t> epoch_{0};
  alignas(64) std::atomic<int> done_{0};
  std::atomic<bool> quit_{false};
};

}  // namespace nlrheo::dem::detail
