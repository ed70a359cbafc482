#pragma once
// The one way a node with a pinned input reads it (peer_pin.h): every sample taken is judged by
// the pin, and the newest accepted one is copied. The controller's arrival watchdog once took
// the newest sample unjudged, so a rival plant's state was used whenever the genuine plant was
// a period and a half late (a loaded machine, a stall); the nodes read through here only.
#include "sdtk/runtime/dds.h"
#include "sdtk/runtime/peer_pin.h"
#include "sdtk/runtime/realtime.h"

namespace sdtk::runtime {

/// Takes every available sample of `reader`; the newest one from the pinned writer is copied
/// to `sample`. Returns how many were accepted (0: none, `sample` untouched).
template <class T>
int take_newest_pinned(const Reader& reader, T& sample, PeerPin& pin) {
  return reader.take_newest_if(sample, [&pin](const T&, const dds_sample_info_t& si) {
    return PeerPin::accepted(pin.admit(si.publication_handle, monotonic_ns()));
  });
}

}  // namespace sdtk::runtime
