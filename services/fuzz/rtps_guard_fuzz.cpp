// libFuzzer target: ClassifyDatagram on any bytes never reads outside them, never loops
// forever and returns one of its verdicts (services/include/harrier/services/rtps_guard.hpp).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "harrier/services/rtps_guard.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const char* why = nullptr;
  const harrier::services::DatagramVerdict v = harrier::services::ClassifyDatagram(data, size, &why);
  if (why == nullptr || harrier::services::ToString(v) == nullptr) std::abort();
  return 0;
}
