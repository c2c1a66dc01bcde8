#include "harrier/services/rtps_guard.hpp"

#include <algorithm>
#include <cstring>

namespace harrier::services {
namespace {

// Submessage ids (RTPS 2.3, 9.4.5.1.1) and flags.
constexpr uint8_t kPad = 0x01;
constexpr uint8_t kAckNack = 0x06;
constexpr uint8_t kGap = 0x08;
constexpr uint8_t kInfoTs = 0x09;
constexpr uint8_t kNackFrag = 0x12;
constexpr uint8_t kData = 0x15;
constexpr uint8_t kDataFrag = 0x16;
// eProsima's network statistics submessage (FASTDDS_STATISTICS_NETWORK_SUBMESSAGE): a
// locator, a timestamp and a sequence, sizeof(StatisticsSubmessageData) = 56 bytes.
constexpr uint8_t kStatistics = 0x80;
constexpr std::size_t kStatisticsLength = 56;
constexpr uint8_t kFlagLittleEndian = 0x01;
constexpr uint8_t kFlagInlineQos = 0x02;
constexpr uint8_t kFlagData = 0x04;
constexpr uint8_t kFlagKey = 0x08;
constexpr uint16_t kPidSentinel = 0x0001;
constexpr uint16_t kPidStatusInfo = 0x0071;
constexpr uint8_t kStatusDisposedOrUnregistered = 0x03;
constexpr uint8_t kSpdpWriter[4] = {0x00, 0x01, 0x00, 0xc2};
constexpr std::size_t kHeaderSize = 20;  // "RTPS", version, vendor, GUID prefix
// Fast DDS discovery servers' GUID prefix, 44.53.<id>.5f.45.50.52.4f.53.49.4d.41.
constexpr uint8_t kServerPrefixHead[2] = {0x44, 0x53};
constexpr uint8_t kServerPrefixTail[9] = {0x5f, 0x45, 0x50, 0x52, 0x4f, 0x53, 0x49, 0x4d, 0x41};

uint16_t Read16(const uint8_t* p, bool le) {
  return le ? static_cast<uint16_t>(p[0] | (p[1] << 8)) : static_cast<uint16_t>((p[0] << 8) | p[1]);
}

uint32_t Read32(const uint8_t* p, bool le) {
  return le ? static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
                  static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24
            : static_cast<uint32_t>(p[3]) | static_cast<uint32_t>(p[2]) << 8 |
                  static_cast<uint32_t>(p[1]) << 16 | static_cast<uint32_t>(p[0]) << 24;
}

// The outcome of one submessage: fine, a participant dispose, or malformed (why).
struct Finding {
  DatagramVerdict verdict = DatagramVerdict::kPass;
  const char* why = "";
};
Finding Malformed(const char* why) { return {DatagramVerdict::kMalformed, why}; }

// An inline QoS parameter list at [q, end): its size through the sentinel, or 0 when it
// runs past the submessage; *disposed when it carries a status info that says disposed or
// unregistered. Stepped as Fast DDS 2.9.1 steps it (ParameterList.hpp): each parameter
// rounded up to 4 bytes, the sentinel's length ignored.
std::size_t InlineQosSize(const uint8_t* d, std::size_t q, std::size_t end, bool le, bool* disposed) {
  const std::size_t start = q;
  while (q + 4 <= end) {
    const uint16_t pid = Read16(d + q, le);
    const uint16_t length = Read16(d + q + 2, le);
    if (pid == kPidSentinel) return q + 4 - start;
    if (q + 4 + length > end) return 0;
    if (pid == kPidStatusInfo && length >= 4 && (d[q + 7] & kStatusDisposedOrUnregistered) != 0) {
      *disposed = true;
    }
    q += 4 + ((length + 3u) & ~3u);
  }
  return 0;
}

// Where the inline QoS starts: Fast DDS 2.9.1 reads it right after the fixed fields
// (`fixed` bytes after octetsToInlineQos) and skips forward only for a larger, positive
// octetsToInlineQos (MessageReceiver.cpp); past `end` when the offset is.
std::size_t InlineQosAt(const uint8_t* d, std::size_t body, bool le, std::size_t fixed) {
  const auto octets = static_cast<int16_t>(Read16(d + body + 2, le));
  return body + 4 + std::max<std::size_t>(fixed, octets > 0 ? static_cast<std::size_t>(octets) : 0);
}

// DATA: extraFlags (2), octetsToInlineQos (2), readerId (4), writerId (4), writerSN (8),
// [inline QoS], [serialized payload]. octetsToInlineQos counts from the end of its field.
Finding CheckData(const uint8_t* d, std::size_t body, std::size_t end, uint8_t flags) {
  if (end - body < 20) return Malformed("DATA shorter than its fixed fields");
  const bool le = (flags & kFlagLittleEndian) != 0;
  const std::size_t q = InlineQosAt(d, body, le, 16);
  if (q > end) return Malformed("DATA inline QoS offset past the submessage");
  bool disposed = false;
  if ((flags & kFlagInlineQos) != 0 && InlineQosSize(d, q, end, le, &disposed) == 0) {
    return Malformed("DATA inline QoS runs past the submessage");
  }
  const bool spdp = std::memcmp(d + body + 8, kSpdpWriter, 4) == 0;
  // A participant announcement carries data; one without, or with a disposed status, is
  // its departure.
  if (spdp && (disposed || (flags & (kFlagData | kFlagKey)) != kFlagData)) {
    return {DatagramVerdict::kParticipantDispose, "participant departure"};
  }
  return {};
}

// DATA_FRAG: extraFlags, octetsToInlineQos, readerId, writerId, writerSN (as DATA),
// fragmentStartingNum (4), fragmentsInSubmessage (2), fragmentSize (2), sampleSize (4),
// [inline QoS], the fragments. Fast DDS 2.9.1 does not check the fragments against the
// sample ("Validations??? XXX TODO" in MessageReceiver::proc_Submsg_DataFrag): a sample
// claimed far larger than the fragments sent, or fragments placed past the sample's end,
// reach the reassembly. They must be backed by the datagram and fit the sample.
Finding CheckDataFrag(const uint8_t* d, std::size_t body, std::size_t end, uint8_t flags) {
  if (end - body < 32) return Malformed("DATA_FRAG shorter than its fixed fields");
  const bool le = (flags & kFlagLittleEndian) != 0;
  const uint32_t first = Read32(d + body + 20, le);
  const uint32_t count = Read16(d + body + 24, le);
  const uint32_t fragment_size = Read16(d + body + 26, le);
  const uint32_t sample_size = Read32(d + body + 28, le);
  if (first == 0 || count == 0 || fragment_size == 0) {
    return Malformed("DATA_FRAG with no fragment (number, count or size 0)");
  }
  if (sample_size == 0 || sample_size > kMaxSampleBytes) {
    return Malformed("DATA_FRAG sample size 0 or over the largest sample a peer sends");
  }
  const uint64_t offset = static_cast<uint64_t>(first - 1) * fragment_size;
  if (offset + static_cast<uint64_t>(count - 1) * fragment_size >= sample_size) {
    return Malformed("DATA_FRAG fragments past the sample's end");
  }
  const std::size_t q = InlineQosAt(d, body, le, 28);
  if (q > end) return Malformed("DATA_FRAG inline QoS offset past the submessage");
  std::size_t payload_at = q;
  if ((flags & kFlagInlineQos) != 0) {
    bool disposed = false;
    const std::size_t size = InlineQosSize(d, q, end, le, &disposed);
    if (size == 0) return Malformed("DATA_FRAG inline QoS runs past the submessage");
    payload_at += size;
  }
  const uint64_t claimed =
      std::min<uint64_t>(static_cast<uint64_t>(count) * fragment_size, sample_size - offset);
  if (end - payload_at < claimed) return Malformed("DATA_FRAG fragments not backed by the datagram");
  return {};
}

// A sequence number set at p (bitmapBase, numBits, bitmap words) within [p, end); false
// when numBits exceeds 256 or the words run past the submessage. base_bytes: 8 for
// sequence numbers, 4 for fragment numbers.
bool NumberSetFits(const uint8_t* d, std::size_t p, std::size_t end, bool le, std::size_t base_bytes) {
  if (p + base_bytes + 4 > end) return false;
  const uint32_t bits = Read32(d + p + base_bytes, le);
  if (bits > 256) return false;
  return p + base_bytes + 4 + 4 * ((bits + 31) / 32) <= end;
}

Finding CheckSubmessage(const uint8_t* d, uint8_t id, uint8_t flags, std::size_t body,
                        std::size_t end, std::size_t n) {
  const bool le = (flags & kFlagLittleEndian) != 0;
  switch (id) {
    // Fast DDS 2.9.1 built with statistics (Debian's is) reads one of 56 bytes wherever it
    // is and asserts that it ends the datagram (RTPSStatisticsMessages.hpp:128): anywhere
    // else one datagram aborts the process. Its senders append it last.
    case kStatistics:
      return end - body == kStatisticsLength && end != n
                 ? Malformed("a statistics submessage before the datagram's end")
                 : Finding{};
    case kData:
      return CheckData(d, body, end, flags);
    case kDataFrag:
      return CheckDataFrag(d, body, end, flags);
    case kAckNack:  // readerId, writerId, readerSNState, count
      return NumberSetFits(d, body + 8, end, le, 8) ? Finding{} : Malformed("ACKNACK bitmap malformed");
    case kNackFrag:  // readerId, writerId, writerSN, fragmentNumberState, count
      return NumberSetFits(d, body + 16, end, le, 4) ? Finding{} : Malformed("NACK_FRAG bitmap malformed");
    case kGap:  // readerId, writerId, gapStart, gapList
      return NumberSetFits(d, body + 16, end, le, 8) ? Finding{} : Malformed("GAP bitmap malformed");
    default:
      return {};
  }
}

}  // namespace

const char* ToString(DatagramVerdict verdict) {
  switch (verdict) {
    case DatagramVerdict::kPass:
      return "pass";
    case DatagramVerdict::kParticipantDispose:
      return "participant departure";
    case DatagramVerdict::kServerDeparture:
      return "server-relayed departure";
    case DatagramVerdict::kMalformed:
      return "malformed";
    case DatagramVerdict::kNotRtps:
      return "not RTPS";
  }
  return "unknown";
}

DatagramVerdict ClassifyDatagram(const uint8_t* d, std::size_t n, const char** why) {
  const auto verdict = [&](DatagramVerdict v, const char* reason) {
    if (why != nullptr) *why = reason;
    return v;
  };
  if (d == nullptr || n < kHeaderSize || std::memcmp(d, "RTPS", 4) != 0) {
    return verdict(DatagramVerdict::kNotRtps, "not an RTPS message");
  }
  // The header's prefix is the sender's claim, anyone can write a server's: the transport
  // lets a server's departure through only from a server's address.
  const uint8_t* prefix = d + 8;
  const bool server_prefix = std::memcmp(prefix, kServerPrefixHead, 2) == 0 &&
                             std::memcmp(prefix + 3, kServerPrefixTail, 9) == 0;
  bool dispose = false;
  std::size_t pos = kHeaderSize;
  while (pos < n) {
    if (n - pos < 4) return verdict(DatagramVerdict::kMalformed, "a submessage header cut short");
    const uint8_t id = d[pos];
    const uint8_t flags = d[pos + 1];
    const uint16_t length = Read16(d + pos + 2, (flags & kFlagLittleEndian) != 0);
    const std::size_t body = pos + 4;
    // 0: the submessage runs to the end of the message (but for PAD and INFO_TS, RTPS 9.4.5.1.3).
    const std::size_t end = length == 0 && id != kPad && id != kInfoTs ? n : body + length;
    if (end > n) return verdict(DatagramVerdict::kMalformed, "a submessage longer than the datagram");
    const Finding f = CheckSubmessage(d, id, flags, body, end, n);
    if (f.verdict == DatagramVerdict::kMalformed) return verdict(f.verdict, f.why);
    dispose = dispose || f.verdict == DatagramVerdict::kParticipantDispose;
    // The next submessage where Fast DDS 2.9.1 reads it: 4-byte aligned (MessageReceiver.cpp).
    pos = body + ((static_cast<std::size_t>(end - body) + 3u) & ~std::size_t{3});
  }
  if (dispose) {
    return server_prefix ? verdict(DatagramVerdict::kServerDeparture, "a server's relayed departure")
                         : verdict(DatagramVerdict::kParticipantDispose, "participant departure");
  }
  return verdict(DatagramVerdict::kPass, "");
}

}  // namespace harrier::services
