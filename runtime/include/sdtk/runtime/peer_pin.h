#pragma once
// Pinned peers: a node takes its input from one source only. Without DDS Security anyone who
// joins the domain and partition can publish on the sdtk topics; a second controller was obeyed
// by the plant (which left its flight envelope 132 ms later) and a second plant was taken by
// the controller as fresh data. PeerPin accepts samples from the first source it sees and
// switches to another only after the current one has been silent for `silence_ns` (a restart:
// the old incarnation is gone); a rival's samples while the current source is alive are
// counted and ignored. The source is the DDS writer (its publication handle in the
// dds_sample_info_t), which the payload cannot forge. No DDS here, so it is unit-tested alone.
//
// What it cannot do: tell the genuine peer from a rival that started first, or that takes
// over during a silence longer than silence_ns (trust on first use), or from a rival that
// floods more than kPinnedReaderDepth samples per genuine one for that long. Only DDS Security
// (sdtk security init, --secure) keeps an unauthorized participant out altogether.
#include <cstdint>

namespace sdtk::runtime {

/// History depth of a pinned reader (at least; the QoS's depth if larger). The sdtk topics have
/// no key, so every writer's samples share one instance: with KEEP_LAST(1) a rival publishing
/// just after each genuine sample displaced it before it was taken (seen under load: the
/// pinned plant looked silent for the whole timeout and the rival was taken). With this depth
/// every sample is judged; the newest accepted one is used, so nothing queues.
inline constexpr int kPinnedReaderDepth = 32;

/// `qos` with at least kPinnedReaderDepth of history, for a reader whose samples a PeerPin judges.
template <class Qos>
Qos pinned_reader_qos(Qos qos) {
  if (qos.history_depth < kPinnedReaderDepth) qos.history_depth = kPinnedReaderDepth;
  return qos;
}

class PeerPin {
 public:
  enum class Verdict {
    kPinned,    ///< the first source seen: now the current one
    kAccepted,  ///< from the current source
    kSwitched,  ///< a new source after the current one was silent for silence_ns: now current
    kForeign,   ///< a rival while the current source is alive: ignore it
  };

  /// silence_ns: how long the current source must have been silent before another is taken.
  /// Throws InputError unless it is positive.
  explicit PeerPin(std::int64_t silence_ns);

  /// Judges one sample of `source` received at `now_ns` (a monotonic clock, not decreasing).
  /// Only the current source's samples count as signs of life: a rival cannot keep the
  /// current source's slot, nor take it while the current source keeps sending.
  Verdict admit(std::uint64_t source, std::int64_t now_ns);

  /// True when `verdict` means the sample is to be used.
  static bool accepted(Verdict verdict) { return verdict != Verdict::kForeign; }

  bool pinned() const { return pinned_; }
  std::uint64_t current() const { return current_; }
  long rejected_foreign() const { return rejected_foreign_; }
  long switches() const { return switches_; }  ///< kSwitched verdicts (restarts taken)
  std::int64_t silence_ns() const { return silence_ns_; }

 private:
  std::int64_t silence_ns_;
  bool pinned_ = false;
  std::uint64_t current_ = 0;
  std::int64_t last_seen_ns_ = 0;
  long rejected_foreign_ = 0;
  long switches_ = 0;
};

}  // namespace sdtk::runtime
