#pragma once
// The arrival-mode rule the controller node and both cascade nodes share (one place, so that
// they cannot drift apart). A node steps on each sample's arrival and, when none came, on its
// watchdog. After a stall the reader's backlog arrives at once: an arrival within a quarter
// period of an arrival's step is left in the reader (KEEP_LAST keeps the newest), so the node
// answers the newest sample instead of every queued one. An arrival just after the watchdog's
// step is taken: else, once a late sample let the watchdog step first, its next deadline (one
// period on) fell just before each arrival, which was then skipped every period and answered a
// period old by the watchdog for the rest of the flight.
#include <cstdint>

namespace sdtk::runtime {

class BacklogRule {
 public:
  explicit BacklogRule(std::int64_t period_ns) : period_ns_(period_ns) {}
  /// The loop starts at now_ns (CLOCK_MONOTONIC), as if it had stepped then.
  void start(std::int64_t now_ns) { stepped(now_ns, false); }
  /// True when the arrival at now_ns is stepped; false (counted in skipped()) when it is left.
  bool admit(std::int64_t now_ns) {
    if (!by_watchdog_ && now_ns - last_step_ns_ < period_ns_ / 4) {
      ++skipped_;
      return false;
    }
    return true;
  }
  /// A step at now_ns, by the watchdog or on an arrival.
  void stepped(std::int64_t now_ns, bool by_watchdog) {
    last_step_ns_ = now_ns;
    by_watchdog_ = by_watchdog;
  }
  std::int64_t last_step_ns() const { return last_step_ns_; }
  long skipped() const { return skipped_; }

 private:
  const std::int64_t period_ns_;
  std::int64_t last_step_ns_ = 0;
  bool by_watchdog_ = false;
  long skipped_ = 0;
};

}  // namespace sdtk::runtime
