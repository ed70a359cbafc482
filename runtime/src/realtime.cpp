#include "sdtk/runtime/realtime.h"

#include <fmt/format.h>
#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace sdtk::runtime {

int resolve_cpu(int cpu) { return cpu >= 0 ? cpu : static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN)) - 1; }

RealtimeState apply_realtime(const RealtimeOptions& o) {
  RealtimeState s;
  // Without SCHED_FIFO the kernel may end a sleep up to the timer slack (50 us by default)
  // late to batch wake-ups; a periodic loop wants its deadline. Always permitted.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  if (o.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = o.fifo_priority;
    if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc == 0) {
      s.fifo = true;
      s.priority = o.fifo_priority;
    } else {
      s.warnings.push_back(fmt::format("SCHED_FIFO priority {} not permitted ({}); running with the default policy",
                                       o.fifo_priority, std::strerror(rc)));
    }
  }
  if (o.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) s.memory_locked = true;
    else
      s.warnings.push_back(
          fmt::format("mlockall not permitted ({}); pages may fault in the loop", std::strerror(errno)));
  }
  if (o.cpu != -2) {
    const int cpu = resolve_cpu(o.cpu);
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); rc == 0) s.cpu = cpu;
    else s.warnings.push_back(fmt::format("pinning to CPU {} not permitted ({})", cpu, std::strerror(rc)));
  }
  return s;
}

bool fifo_thread_permitted(int priority) {
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return false;
  sched_param sp{};
  sp.sched_priority = priority;
  bool ok = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED) == 0 &&
            pthread_attr_setschedpolicy(&attr, SCHED_FIFO) == 0 && pthread_attr_setschedparam(&attr, &sp) == 0;
  pthread_t probe;
  ok = ok && pthread_create(
                 &probe, &attr, [](void*) -> void* { return nullptr; }, nullptr) == 0;
  if (ok) pthread_join(probe, nullptr);
  pthread_attr_destroy(&attr);
  return ok;
}

std::int64_t monotonic_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t realtime_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until(std::int64_t deadline_ns, const std::atomic<bool>* stop) noexcept {
  timespec ts;
  ts.tv_sec = deadline_ns / 1'000'000'000;
  ts.tv_nsec = deadline_ns % 1'000'000'000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (stop && stop->load()) return;
  }
}

}  // namespace sdtk::runtime
