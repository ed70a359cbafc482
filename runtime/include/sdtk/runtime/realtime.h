#pragma once
// Real-time scheduling of a periodic loop: SCHED_FIFO, mlockall and CPU pinning when the
// process is permitted (each refusal becomes a warning, not an error), and absolute
// deadlines on CLOCK_MONOTONIC.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace sdtk::runtime {

struct RealtimeOptions {
  int fifo_priority = 80;   ///< SCHED_FIFO priority 1..99; 0 keeps the default policy
  int cpu = -1;             ///< pin to this CPU; -1: the last online CPU; -2: no pinning
  bool lock_memory = true;  ///< mlockall(MCL_CURRENT | MCL_FUTURE)
};

/// What apply_realtime achieved, and a warning for each thing it was not permitted.
struct RealtimeState {
  bool fifo = false;
  int priority = 0;
  int cpu = -1;  ///< pinned CPU, -1 when not pinned
  bool memory_locked = false;
  std::vector<std::string> warnings;
};

/// The CPU a `cpu` option names: itself when >= 0, the last online CPU for -1.
int resolve_cpu(int cpu);

/// Applies the options to the calling thread (and, for mlockall, the process); the thread's
/// timer slack is always set to 1 ns, so that its sleeps end at their deadlines.
RealtimeState apply_realtime(const RealtimeOptions& options);

/// Whether this process may start a thread with SCHED_FIFO `priority` (tried with a thread
/// that exits at once: the same call other libraries make, which may abort when refused).
bool fifo_thread_permitted(int priority);

/// CLOCK_MONOTONIC in ns.
std::int64_t monotonic_ns() noexcept;
/// CLOCK_REALTIME in ns (the time stamp carried in messages; comparable across synchronized hosts).
std::int64_t realtime_ns() noexcept;
/// clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) until deadline_ns. A signal (EINTR)
/// ends the sleep early only when it has set `stop`.
void sleep_until(std::int64_t deadline_ns, const std::atomic<bool>* stop = nullptr) noexcept;

}  // namespace sdtk::runtime
