#include "sdtk/runtime/peer_pin.h"

#include <fmt/format.h>

#include "sdtk/model/error.h"

namespace sdtk::runtime {

PeerPin::PeerPin(std::int64_t silence_ns) : silence_ns_(silence_ns) {
  if (silence_ns <= 0)
    throw InputError(
        fmt::format("peer pin: the silence before another source is taken must be positive, not {} ns", silence_ns));
}

PeerPin::Verdict PeerPin::admit(std::uint64_t source, std::int64_t now_ns) {
  if (!pinned_) {
    pinned_ = true;
    current_ = source;
    last_seen_ns_ = now_ns;
    return Verdict::kPinned;
  }
  if (source == current_) {
    last_seen_ns_ = now_ns;
    return Verdict::kAccepted;
  }
  if (now_ns - last_seen_ns_ >= silence_ns_) {
    current_ = source;
    last_seen_ns_ = now_ns;
    ++switches_;
    return Verdict::kSwitched;
  }
  ++rejected_foreign_;
  return Verdict::kForeign;
}

}  // namespace sdtk::runtime
