// The datagram walk of the RTPS guard (rtps_guard.hpp): submessages as Fast DDS 2.9.1
// reads them (MessageReceiver.cpp), and the facts the guard's state needs.
#include "harrier/services/rtps_guard.hpp"

#include <algorithm>
#include <cstring>

#include "rtps_guard_payload.hpp"

namespace harrier::services {
namespace {

using guard_detail::Read16;
using guard_detail::Read32;

// Submessage ids (RTPS 2.3, 9.4.5.1.1) and flags.
constexpr uint8_t kPad = 0x01;
constexpr uint8_t kAckNack = 0x06;
constexpr uint8_t kHeartbeat = 0x07;
constexpr uint8_t kGap = 0x08;
constexpr uint8_t kInfoTs = 0x09;
constexpr uint8_t kInfoSrc = 0x0c;
constexpr uint8_t kNackFrag = 0x12;
constexpr uint8_t kHeartbeatFrag = 0x13;
constexpr uint8_t kData = 0x15;
constexpr uint8_t kDataFrag = 0x16;
constexpr uint8_t kSecPrefix = 0x31;   // DDS Security 7.3.6.3
constexpr uint8_t kSecPostfix = 0x32;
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
constexpr std::size_t kHeaderSize = 20;  // "RTPS", version, vendor, GUID prefix
// Builtin writers (RTPS 9.3.1.5; DDS Security 7.4.3 for the stateless one).
constexpr uint8_t kSpdpWriter[4] = {0x00, 0x01, 0x00, 0xc2};
constexpr uint8_t kSedpPublicationsWriter[4] = {0x00, 0x00, 0x03, 0xc2};
constexpr uint8_t kSedpSubscriptionsWriter[4] = {0x00, 0x00, 0x04, 0xc2};
constexpr uint8_t kStatelessWriter[4] = {0x00, 0x02, 0x01, 0xc3};
// Fast DDS discovery servers' GUID prefix, 44.53.<id>.5f.45.50.52.4f.53.49.4d.41.
constexpr uint8_t kServerPrefixHead[2] = {0x44, 0x53};
constexpr uint8_t kServerPrefixTail[9] = {0x5f, 0x45, 0x50, 0x52, 0x4f, 0x53, 0x49, 0x4d, 0x41};

bool Is(const uint8_t* entity, const uint8_t (&id)[4]) { return std::memcmp(entity, id, 4) == 0; }
bool IsServerPrefix(const uint8_t* prefix) {
  return std::memcmp(prefix, kServerPrefixHead, 2) == 0 &&
         std::memcmp(prefix + 3, kServerPrefixTail, 9) == 0;
}

// A sequence number (RTPS 9.3.2: high int32, then low uint32).
int64_t ReadSequence(const uint8_t* p, bool le) {
  const auto high = static_cast<int32_t>(Read32(p, le));
  return static_cast<int64_t>(high) * (int64_t{1} << 32) + Read32(p + 4, le);
}
bool InRange(int64_t sequence, int64_t lowest = 1) {
  return sequence >= lowest && sequence < kMaxSequence;
}

// The outcome of one submessage: fine, a departure, a relay, or malformed (why).
struct Finding {
  DatagramVerdict verdict = DatagramVerdict::kPass;
  const char* why = "";
};
Finding Malformed(const char* why) { return {DatagramVerdict::kMalformed, why}; }

// One datagram's walk: where it is, whose submessages follow, what it found.
struct Walk {
  const uint8_t* d;
  std::size_t n;
  const uint8_t* source;  // GUID prefix of the sender of what follows (INFO_SRC changes it)
  bool secure;
  bool wrapped;  // between SEC_PREFIX and SEC_POSTFIX: protected, Fast DDS checks it
  DatagramFacts* facts;
  int64_t gap_span;  // numbers the datagram's GAPs declare irrelevant so far
};

// A claim of the sender's endpoint `entity_id` (a writer's sequence number, or a count).
void Claim(const Walk& w, const uint8_t* entity_id, int64_t value,
           SequenceClaim::Kind kind = SequenceClaim::Kind::kSequence) {
  if (w.facts == nullptr) return;
  SequenceClaim c;
  std::copy(w.source, w.source + 12, c.writer.begin());
  std::copy(entity_id, entity_id + 4, c.writer.begin() + 12);
  c.sequence = value;
  c.kind = kind;
  w.facts->claims.push_back(c);
}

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

// Where a DATA's or DATA_FRAG's inline QoS starts (octetsToInlineQos counts from the end
// of its own field), or 0 when octetsToInlineQos points inside the `fixed` fields: Fast
// DDS then reads the inline QoS after them but sizes the payload from octetsToInlineQos,
// past the datagram, and frees a pointer into the receive buffer (CVE-2023-50716's class;
// Debian fixed it for DATA only). Fast DDS writers send exactly `fixed`.
std::size_t InlineQosAt(const uint8_t* d, std::size_t body, bool le, std::size_t fixed) {
  const auto octets = static_cast<int16_t>(Read16(d + body + 2, le));
  if (octets < static_cast<int>(fixed)) return 0;
  return body + 4 + static_cast<std::size_t>(octets);
}

// On a secure participant every topic is protected (deploy/security_setup.sh's
// governance): endpoint submessages in the clear exist only for the builtin endpoints,
// and samples in the clear only from SPDP and the authentication handshake.
bool ClearOnSecure(const uint8_t* writer_id, bool sample) {
  if (sample) return Is(writer_id, kSpdpWriter) || Is(writer_id, kStatelessWriter);
  // a builtin entity kind, but not a secure builtin endpoint's (ff.xx.xx.xx: discovery,
  // liveliness and key exchange, always protected)
  return (writer_id[3] & 0xc0) == 0xc0 && writer_id[0] != 0xff;
}

// DATA: extraFlags (2), octetsToInlineQos (2), readerId (4), writerId (4), writerSN (8),
// [inline QoS], [serialized payload].
Finding CheckData(const Walk& w, std::size_t body, std::size_t end, uint8_t flags) {
  const uint8_t* d = w.d;
  if (end - body < 20) return Malformed("DATA shorter than its fixed fields");
  const bool le = (flags & kFlagLittleEndian) != 0;
  const uint8_t* writer = d + body + 8;
  if (w.secure && !w.wrapped && !ClearOnSecure(writer, true)) {
    return Malformed("a sample in the clear of a protected endpoint");
  }
  const int64_t sequence = ReadSequence(d + body + 12, le);
  if (!InRange(sequence)) return Malformed("DATA sequence number out of range");
  const std::size_t q = InlineQosAt(d, body, le, 16);
  if (q == 0) return Malformed("DATA inline QoS offset inside its fixed fields");
  if (q > end) return Malformed("DATA inline QoS offset past the submessage");
  std::size_t payload_at = q;
  bool disposed = false;
  if ((flags & kFlagInlineQos) != 0) {
    const std::size_t size = InlineQosSize(d, q, end, le, &disposed);
    if (size == 0) return Malformed("DATA inline QoS runs past the submessage");
    payload_at += size;
  }
  Claim(w, writer, sequence);
  const bool has_data = (flags & (kFlagData | kFlagKey)) == kFlagData;
  if (Is(writer, kSpdpWriter)) {
    // An announcement carries data; one without, or with a disposed status, is a departure.
    if (disposed || !has_data) {
      return IsServerPrefix(w.source) ? Finding{DatagramVerdict::kServerRelay, "a server's relayed departure"}
                                      : Finding{DatagramVerdict::kParticipantDispose, "participant departure"};
    }
    Announcement a;
    const char* why = guard_detail::CheckAnnouncement(d + payload_at, end - payload_at, &a);
    if (why != nullptr) return Malformed(why);
    if (std::memcmp(a.participant.data(), w.source, 12) != 0) {
      if (!IsServerPrefix(w.source)) return Malformed("an announcement of another participant than its sender");
      return {DatagramVerdict::kServerRelay, "a server's relayed announcement"};
    }
    if (w.facts != nullptr) w.facts->announcements.push_back(a);
    return {};
  }
  if (has_data && (Is(writer, kSedpPublicationsWriter) || Is(writer, kSedpSubscriptionsWriter))) {
    const char* why = guard_detail::CheckEndpointData(d + payload_at, end - payload_at);
    if (why != nullptr) return Malformed(why);
  }
  if (has_data && Is(writer, kStatelessWriter)) {
    const char* why = guard_detail::CheckHandshake(d + payload_at, end - payload_at);
    if (why != nullptr) return Malformed(why);
  }
  return {};
}

// DATA_FRAG: extraFlags, octetsToInlineQos, readerId, writerId, writerSN (as DATA),
// fragmentStartingNum (4), fragmentsInSubmessage (2), fragmentSize (2), sampleSize (4),
// [inline QoS], the fragments. Fast DDS 2.9.1 does not check the fragments against the
// sample ("Validations??? XXX TODO" in MessageReceiver::proc_Submsg_DataFrag): a sample
// claimed far larger than the fragments sent, or fragments placed past the sample's end,
// reach the reassembly. They must be backed by the datagram and fit the sample.
Finding CheckDataFrag(const Walk& w, std::size_t body, std::size_t end, uint8_t flags) {
  const uint8_t* d = w.d;
  if (end - body < 32) return Malformed("DATA_FRAG shorter than its fixed fields");
  const bool le = (flags & kFlagLittleEndian) != 0;
  const uint8_t* writer = d + body + 8;
  if (w.secure && !w.wrapped && !ClearOnSecure(writer, true)) {
    return Malformed("a sample in the clear of a protected endpoint");
  }
  // Discovery and handshake samples are a few kB, never fragmented; reassembled, their
  // contents would reach Fast DDS unchecked.
  if (Is(writer, kSpdpWriter) || Is(writer, kSedpPublicationsWriter) ||
      Is(writer, kSedpSubscriptionsWriter) || Is(writer, kStatelessWriter)) {
    return Malformed("a fragmented discovery or handshake sample");
  }
  const int64_t sequence = ReadSequence(d + body + 12, le);
  if (!InRange(sequence)) return Malformed("DATA_FRAG sequence number out of range");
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
  if (q == 0) return Malformed("DATA_FRAG inline QoS offset inside its fixed fields");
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
  Claim(w, writer, sequence);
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

// HEARTBEAT, HEARTBEAT_FRAG, GAP, ACKNACK and NACK_FRAG: readerId, writerId, then their own.
Finding CheckControl(Walk& w, uint8_t id, std::size_t body, std::size_t end, uint8_t flags) {
  const uint8_t* d = w.d;
  const bool le = (flags & kFlagLittleEndian) != 0;
  if (end - body < 8) return Malformed("a submessage shorter than its entity ids");
  const uint8_t* writer = d + body + 4;
  if (w.secure && !w.wrapped && !ClearOnSecure(writer, false)) {
    return Malformed("a submessage in the clear of a protected endpoint");
  }
  switch (id) {
    case kHeartbeat: {  // firstSN, lastSN, count
      if (end - body < 28) return Malformed("HEARTBEAT shorter than its fields");
      const int64_t first = ReadSequence(d + body + 8, le);
      const int64_t last = ReadSequence(d + body + 16, le);
      if (!InRange(first) || !InRange(last, 0)) return Malformed("HEARTBEAT sequence number out of range");
      Claim(w, writer, std::max(first, last));
      // A reader ignores every HEARTBEAT whose count is not above the last it took.
      Claim(w, writer, Read32(d + body + 24, le), SequenceClaim::Kind::kHeartbeatCount);
      return {};
    }
    case kHeartbeatFrag: {  // writerSN, lastFragmentNum, count
      if (end - body < 24) return Malformed("HEARTBEAT_FRAG shorter than its fields");
      const int64_t sequence = ReadSequence(d + body + 8, le);
      if (!InRange(sequence)) return Malformed("HEARTBEAT_FRAG sequence number out of range");
      Claim(w, writer, sequence);
      Claim(w, writer, Read32(d + body + 20, le), SequenceClaim::Kind::kHeartbeatFragCount);
      return {};
    }
    case kGap: {  // gapStart, gapList
      if (!NumberSetFits(d, body + 16, end, le, 8)) return Malformed("GAP bitmap malformed");
      const int64_t start = ReadSequence(d + body + 8, le);
      const int64_t base = ReadSequence(d + body + 16, le);
      if (!InRange(start) || !InRange(base)) return Malformed("GAP sequence number out of range");
      // Fast DDS marks every number from gapStart to the bitmap's base one by one.
      // So does a datagram of many GAPs, one after the other.
      w.gap_span += std::max<int64_t>(0, base - start);
      if (w.gap_span > kMaxGapRange) return Malformed("GAPs over more numbers than a reader can miss");
      const uint32_t bits = Read32(d + body + 24, le);
      int64_t highest = base - 1;
      for (uint32_t i = 0; i < bits; ++i) {
        if ((Read32(d + body + 28 + 4 * (i / 32), le) >> (31 - i % 32)) & 1u) highest = base + i;
      }
      Claim(w, writer, highest);
      return {};
    }
    case kAckNack: {  // readerSNState, count
      if (!NumberSetFits(d, body + 8, end, le, 8)) return Malformed("ACKNACK bitmap malformed");
      // base 0: a reader that has nothing yet
      if (!InRange(ReadSequence(d + body + 8, le), 0)) return Malformed("ACKNACK sequence number out of range");
      const std::size_t count_at = body + 8 + 12 + 4 * ((Read32(d + body + 16, le) + 31) / 32);
      if (end - count_at < 4) return Malformed("ACKNACK without its count");
      // A writer ignores every ACKNACK of that reader whose count is not above the last.
      Claim(w, d + body, Read32(d + count_at, le), SequenceClaim::Kind::kAckNackCount);
      return {};
    }
    case kNackFrag: {  // writerSN, fragmentNumberState, count
      if (!NumberSetFits(d, body + 16, end, le, 4)) return Malformed("NACK_FRAG bitmap malformed");
      if (!InRange(ReadSequence(d + body + 8, le))) return Malformed("NACK_FRAG sequence number out of range");
      const std::size_t count_at = body + 16 + 8 + 4 * ((Read32(d + body + 20, le) + 31) / 32);
      if (end - count_at < 4) return Malformed("NACK_FRAG without its count");
      Claim(w, d + body, Read32(d + count_at, le), SequenceClaim::Kind::kNackFragCount);
      return {};
    }
    default:
      return {};
  }
}

Finding CheckSubmessage(Walk& w, uint8_t id, uint8_t flags, std::size_t body, std::size_t end) {
  switch (id) {
    case kData:
      return CheckData(w, body, end, flags);
    case kDataFrag:
      return CheckDataFrag(w, body, end, flags);
    case kHeartbeat:
    case kHeartbeatFrag:
    case kGap:
    case kAckNack:
    case kNackFrag:
      return CheckControl(w, id, body, end, flags);
    // Fast DDS 2.9.1 built with statistics (Debian's is) reads one of 56 bytes wherever it
    // is and asserts that it ends the datagram (RTPSStatisticsMessages.hpp:128): anywhere
    // else one datagram aborts the process. Its senders append it last.
    case kStatistics:
      return end - body == kStatisticsLength && end != w.n
                 ? Malformed("a statistics submessage before the datagram's end")
                 : Finding{};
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
    case DatagramVerdict::kServerRelay:
      return "server relay";
    case DatagramVerdict::kMalformed:
      return "malformed";
    case DatagramVerdict::kNotRtps:
      return "not RTPS";
  }
  return "unknown";
}

DatagramVerdict ClassifyDatagram(const uint8_t* d, std::size_t n, const char** why,
                                 DatagramFacts* facts, bool secure) {
  const auto verdict = [&](DatagramVerdict v, const char* reason) {
    if (why != nullptr) *why = reason;
    return v;
  };
  if (facts != nullptr) facts->clear();
  if (d == nullptr || n < kHeaderSize || std::memcmp(d, "RTPS", 4) != 0) {
    return verdict(DatagramVerdict::kNotRtps, "not an RTPS message");
  }
  Walk w{d, n, d + 8, secure, false, facts, 0};
  Finding outcome;  // the first departure or relay found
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
    const Finding f = CheckSubmessage(w, id, flags, body, end);
    if (f.verdict == DatagramVerdict::kMalformed) return verdict(f.verdict, f.why);
    if (f.verdict == DatagramVerdict::kParticipantDispose ||
        (f.verdict == DatagramVerdict::kServerRelay && outcome.verdict == DatagramVerdict::kPass)) {
      outcome = f;
    }
    if (id == kSecPrefix) w.wrapped = true;
    if (id == kSecPostfix) w.wrapped = false;
    // Fast DDS takes INFO_SRC's prefix only from one of exactly 20 bytes (proc_Submsg_InfoSRC).
    if (id == kInfoSrc && end - body == 20) w.source = d + body + 8;
    // The next submessage where Fast DDS 2.9.1 reads it: 4-byte aligned (MessageReceiver.cpp).
    pos = body + ((static_cast<std::size_t>(end - body) + 3u) & ~std::size_t{3});
  }
  // A departure anywhere in the datagram drops it whole, a relay passes it only from a server.
  return verdict(outcome.verdict, outcome.why);
}

}  // namespace harrier::services
