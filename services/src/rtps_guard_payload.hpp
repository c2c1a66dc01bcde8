#pragma once
// The RTPS guard's checks of discovery and handshake payloads (rtps_guard.hpp): every
// length, count and token inside must fit where it is, because Fast DDS 2.9.1's readers
// (CDRMessage.hpp: readString, readOctetVector, readPropertySeq, readBinaryPropertySeq)
// resize to a claimed length before checking it, or check it in 32 bits that wrap.
#include <cstddef>
#include <cstdint>

#include "harrier/services/rtps_guard.hpp"

namespace harrier::services::guard_detail {

inline uint16_t Read16(const uint8_t* p, bool le) {
  return le ? static_cast<uint16_t>(p[0] | (p[1] << 8)) : static_cast<uint16_t>((p[0] << 8) | p[1]);
}

inline uint32_t Read32(const uint8_t* p, bool le) {
  return le ? static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
                  static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24
            : static_cast<uint32_t>(p[3]) | static_cast<uint32_t>(p[2]) << 8 |
                  static_cast<uint32_t>(p[1]) << 16 | static_cast<uint32_t>(p[0]) << 24;
}

/// FNV-1a, 64 bits: the guard's digests and hash keys (no cryptographic use: an attacker
/// who can forge bytes can send the real ones).
inline uint64_t Fnv1a(const uint8_t* p, std::size_t n) {
  uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

/// An SPDP announcement's payload (PL_CDR: ParticipantProxyData): nullptr when it is
/// sound, and then *a says whom it announces and its digest; else what is wrong.
const char* CheckAnnouncement(const uint8_t* payload, std::size_t size, Announcement* a);

/// An SEDP publication or subscription payload (PL_CDR: WriterProxyData, ReaderProxyData).
const char* CheckEndpointData(const uint8_t* payload, std::size_t size);

/// An authentication handshake payload (CDR: ParticipantGenericMessage, DDS Security 7.4.3).
const char* CheckHandshake(const uint8_t* payload, std::size_t size);

}  // namespace harrier::services::guard_detail
