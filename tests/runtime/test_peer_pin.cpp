// PeerPin alone (no DDS): one source at a time, a rival ignored and counted while the current
// source is alive, another accepted only after the current one has been silent long enough.
#include <catch2/catch.hpp>

#include "sdtk/model/error.h"
#include "sdtk/runtime/peer_pin.h"

using sdtk::runtime::PeerPin;
using V = PeerPin::Verdict;

namespace {
constexpr std::int64_t kMs = 1'000'000;
}

TEST_CASE("peer pin: the first source is pinned and a rival is rejected while it is alive") {
  PeerPin pin(500 * kMs);
  CHECK_FALSE(pin.pinned());
  CHECK(pin.admit(7, 0) == V::kPinned);
  CHECK(pin.current() == 7);
  // The genuine source at 200 Hz, a rival interleaved at the same rate for 2 s.
  long accepted = 0;
  for (std::int64_t t = 5 * kMs; t < 2000 * kMs; t += 5 * kMs) {
    accepted += PeerPin::accepted(pin.admit(7, t));
    CHECK(pin.admit(9, t + 1 * kMs) == V::kForeign);
  }
  CHECK(accepted == 399);
  CHECK(pin.rejected_foreign() == 399);
  CHECK(pin.switches() == 0);
  CHECK(pin.current() == 7);
}

TEST_CASE("peer pin: another source is taken only after the current one was silent for the whole time") {
  PeerPin pin(500 * kMs);
  pin.admit(1, 0);
  pin.admit(1, 100 * kMs);  // last sign of life of source 1
  // The rival's own samples do not count as the current source's life, nor reset the silence.
  CHECK(pin.admit(2, 300 * kMs) == V::kForeign);
  CHECK(pin.admit(2, 599 * kMs) == V::kForeign);
  CHECK(pin.admit(2, 600 * kMs) == V::kSwitched);  // exactly the silence after 100 ms
  CHECK(pin.current() == 2);
  CHECK(pin.switches() == 1);
  CHECK(pin.rejected_foreign() == 2);
  // Now the old source is the stranger: it is refused while 2 is alive.
  CHECK(pin.admit(1, 601 * kMs) == V::kForeign);
  CHECK(pin.admit(2, 700 * kMs) == V::kAccepted);
  CHECK(pin.admit(1, 1199 * kMs) == V::kForeign);
  CHECK(pin.admit(1, 1200 * kMs) == V::kSwitched);
}

TEST_CASE("peer pin: a source that pauses and comes back within the silence keeps its place") {
  PeerPin pin(1000 * kMs);
  pin.admit(3, 0);
  CHECK(pin.admit(3, 900 * kMs) == V::kAccepted);   // an outage shorter than the silence
  CHECK(pin.admit(4, 1800 * kMs) == V::kForeign);   // 900 ms after the last: still alive
  CHECK(pin.admit(3, 5000 * kMs) == V::kAccepted);  // the current source is always accepted
  CHECK(pin.switches() == 0);
}

TEST_CASE("peer pin: a silence that is not positive is refused") {
  CHECK_THROWS_AS(PeerPin(0), sdtk::InputError);
  CHECK_THROWS_AS(PeerPin(-5), sdtk::InputError);
}
