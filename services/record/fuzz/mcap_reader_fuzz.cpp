// libFuzzer target of the MCAP reader: any input must end in kEnd or kError within a
// bounded number of calls, never crash (built with ASan/UBSan by run_fuzz.sh).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "harrier/record/mcap.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  harrier::record::mcap::Reader reader;
  reader.OpenBuffer(std::string(reinterpret_cast<const char*>(data), size));
  harrier::record::mcap::Message m;
  // Every record takes >= 9 bytes, so more calls than bytes would be a hang.
  for (size_t calls = 0; calls <= size + 2; ++calls) {
    if (reader.Next(&m) != harrier::record::mcap::Reader::Status::kMessage) {
      (void)reader.error().what.size();
      return 0;
    }
    if (reader.channels().count(m.channel_id) == 0) std::abort();  // a message we never vetted
  }
  std::abort();  // did not terminate
}
