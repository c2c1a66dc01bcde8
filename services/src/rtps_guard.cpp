#include "harrier/services/rtps_guard.hpp"

#include <cstring>

namespace harrier::services {
namespace {

constexpr uint8_t kPad = 0x01;
constexpr uint8_t kInfoTs = 0x09;
constexpr uint8_t kData = 0x15;
constexpr uint8_t kFlagLittleEndian = 0x01;
constexpr uint8_t kFlagInlineQos = 0x02;
constexpr uint8_t kFlagData = 0x04;
constexpr uint16_t kPidSentinel = 0x0001;
constexpr uint16_t kPidStatusInfo = 0x0071;
constexpr uint8_t kStatusDisposedOrUnregistered = 0x03;
constexpr uint8_t kSpdpWriter[4] = {0x00, 0x01, 0x00, 0xc2};
constexpr std::size_t kHeaderSize = 20;  // "RTPS", version, vendor, GUID prefix
// Fast DDS discovery servers' GUID prefix, 44.53.<id>.5f.45.50.52.4f.53.49.4d.41.
constexpr uint8_t kServerPrefixHead[2] = {0x44, 0x53};
constexpr uint8_t kServerPrefixTail[9] = {0x5f, 0x45, 0x50, 0x52, 0x4f, 0x53, 0x49, 0x4d, 0x41};

uint16_t Read16(const uint8_t* p, bool little_endian) {
  return little_endian ? static_cast<uint16_t>(p[0] | (p[1] << 8))
                       : static_cast<uint16_t>((p[0] << 8) | p[1]);
}

// A DATA submessage body [body, end) with `flags`: is it an SPDP participant dispose?
bool IsParticipantDispose(const uint8_t* d, std::size_t body, std::size_t end, uint8_t flags) {
  // extraFlags (2), octetsToInlineQos (2), readerId (4), writerId (4), writerSN (8)
  if (end - body < 20 || std::memcmp(d + body + 8, kSpdpWriter, 4) != 0) return false;
  if ((flags & kFlagData) == 0) return true;  // a key or nothing: not an announcement
  if ((flags & kFlagInlineQos) == 0) return false;
  const bool le = (flags & kFlagLittleEndian) != 0;
  // octetsToInlineQos counts from the end of its own field.
  std::size_t q = body + 4 + Read16(d + body + 2, le);
  while (q + 4 <= end) {
    const uint16_t pid = Read16(d + q, le);
    const uint16_t length = Read16(d + q + 2, le);
    if (pid == kPidSentinel) break;
    if (pid == kPidStatusInfo && length >= 4 && q + 8 <= end &&
        (d[q + 7] & kStatusDisposedOrUnregistered) != 0) {
      return true;
    }
    q += 4 + length;
  }
  return false;
}

}  // namespace

DatagramVerdict ClassifyDatagram(const uint8_t* d, std::size_t n) {
  if (d == nullptr || n < kHeaderSize || std::memcmp(d, "RTPS", 4) != 0) {
    return DatagramVerdict::kNotRtps;
  }
  // A discovery server relays its clients' departures: in that mode they are how a client
  // learns that a peer went, so they pass.
  const uint8_t* prefix = d + 8;
  if (std::memcmp(prefix, kServerPrefixHead, 2) == 0 && std::memcmp(prefix + 3, kServerPrefixTail, 9) == 0) {
    return DatagramVerdict::kPass;
  }
  std::size_t pos = kHeaderSize;
  while (pos + 4 <= n) {
    const uint8_t id = d[pos];
    const uint8_t flags = d[pos + 1];
    const uint16_t length = Read16(d + pos + 2, (flags & kFlagLittleEndian) != 0);
    const std::size_t body = pos + 4;
    // 0: the submessage runs to the end of the message (but for PAD and INFO_TS, RTPS 9.4.5.1.3).
    const std::size_t end = length == 0 && id != kPad && id != kInfoTs ? n : body + length;
    if (end > n) break;  // truncated: Fast DDS refuses it itself
    if (id == kData && IsParticipantDispose(d, body, end, flags)) {
      return DatagramVerdict::kParticipantDispose;
    }
    pos = end;
  }
  return DatagramVerdict::kPass;
}

}  // namespace harrier::services
