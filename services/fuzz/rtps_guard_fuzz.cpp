// libFuzzer target: ClassifyDatagram on any bytes, plain or secure, never reads outside
// them, never loops forever and returns one of its verdicts, and the guard's state takes
// what it states (services/include/harrier/services/rtps_guard.hpp).
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "harrier/services/rtps_guard.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  namespace hs = harrier::services;
  static hs::DatagramFacts facts;
  static hs::SequenceWindow window;
  static hs::AnnouncementPins pins;
  for (const bool secure : {false, true}) {
    const char* why = nullptr;
    const hs::DatagramVerdict v = hs::ClassifyDatagram(data, size, &why, &facts, secure);
    if (why == nullptr || hs::ToString(v) == nullptr) std::abort();
    const auto now = std::chrono::steady_clock::now();
    pins.Admit(facts.announcements, now);
    window.Admit(facts.claims, now);
  }
  return 0;
}
