#include "rtps_guard_payload.hpp"

#include <algorithm>
#include <cstring>

namespace harrier::services::guard_detail {
namespace {

// Parameter ids (RTPS 2.3, 9.6.2.2.2; DDS Security 7.4.1.5; eProsima's 0x8000 range).
constexpr uint16_t kPidSentinel = 0x0001;
constexpr uint16_t kPidTopicName = 0x0005;
constexpr uint16_t kPidTypeName = 0x0007;
constexpr uint16_t kPidPartition = 0x0029;
constexpr uint16_t kPidKeyHash = 0x0070;
constexpr uint16_t kPidUserData = 0x002c;
constexpr uint16_t kPidGroupData = 0x002d;
constexpr uint16_t kPidTopicData = 0x002e;
constexpr uint16_t kPidContentFilterProperty = 0x0035;
constexpr uint16_t kPidParticipantGuid = 0x0050;
constexpr uint16_t kPidPropertyList = 0x0059;
constexpr uint16_t kPidEntityName = 0x0062;
constexpr uint16_t kPidDataRepresentation = 0x0073;
constexpr uint16_t kPidIdentityToken = 0x1001;
constexpr uint16_t kPidPermissionsToken = 0x1002;
constexpr uint16_t kPidDataSharing = 0x8006;

// A CDR cursor over [pos, end) of a payload starting at `base`: Fast DDS aligns strings
// and sequences to 4 bytes from the payload's start (CDRMessage.hpp). Every read checks
// that what it claims fits before `end`; once one fails, the cursor stays failed.
class Cdr {
 public:
  Cdr(const uint8_t* base, std::size_t pos, std::size_t end, bool le)
      : base_(base), pos_(pos), end_(end), le_(le) {}
  bool ok() const { return ok_; }
  std::size_t left() const { return ok_ && pos_ <= end_ ? end_ - pos_ : 0; }

  uint32_t U32() {
    if (left() < 4) return Fail();
    const uint32_t v = Read32(base_ + pos_, le_);
    pos_ += 4;
    return v;
  }
  void Skip(std::size_t n) {
    if (left() < n) {
      Fail();
      return;
    }
    pos_ += n;
  }
  void Align() { pos_ = std::min(end_, (pos_ + 3) & ~std::size_t{3}); }
  // octet sequence: a 32-bit length, that many bytes, padding to 4.
  void Bytes() {
    const uint32_t n = U32();
    Skip(n);
    Align();
  }
  // string: as an octet sequence, its length counting a terminating NUL that is there
  // (Fast DDS copies a string_255 up to its NUL, and property strings go to strlen).
  void String() {
    const uint32_t n = U32();
    if (n == 0 || left() < n || base_[pos_ + n - 1] != 0) {
      Fail();
      return;
    }
    pos_ += n;
    Align();
  }
  // A count of elements of at least `min_size` bytes each, bounded by what is left.
  uint32_t Count(std::size_t min_size) {
    const uint32_t n = U32();
    if (static_cast<uint64_t>(n) * min_size > left()) return Fail();
    return n;
  }
  // PropertySeq: count x (name, value), each at least 8 bytes.
  void Properties() {
    for (uint32_t i = 0, n = Count(16); ok_ && i < n; ++i) {
      String();
      String();
    }
  }
  // BinaryPropertySeq: count x (name, octets).
  void BinaryProperties() {
    for (uint32_t i = 0, n = Count(12); ok_ && i < n; ++i) {
      String();
      Bytes();
    }
  }
  // DataHolder (a token): class_id, properties, binary properties.
  void DataHolder() {
    String();
    Properties();
    BinaryProperties();
  }

 private:
  uint32_t Fail() {
    ok_ = false;
    return 0;
  }
  const uint8_t* base_;
  std::size_t pos_;
  std::size_t end_;
  bool le_;
  bool ok_ = true;
};

// One parameter's contents, [at, at + length) of the payload: whether what it nests fits.
bool ParameterFits(const uint8_t* p, std::size_t at, std::size_t length, bool le, uint16_t pid) {
  Cdr c(p, at, at + length, le);
  switch (pid) {
    case kPidTopicName:
    case kPidTypeName:
    case kPidEntityName:
      c.String();
      break;
    case kPidUserData:
    case kPidGroupData:
    case kPidTopicData:
      c.Bytes();
      break;
    case kPidPartition:
      for (uint32_t i = 0, n = c.Count(8); c.ok() && i < n; ++i) c.String();
      break;
    case kPidPropertyList:  // properties (names and values 8 bytes at least each)
      for (uint32_t i = 0, n = c.Count(16); c.ok() && i < n; ++i) {
        c.String();
        c.String();
      }
      break;
    case kPidIdentityToken:
    case kPidPermissionsToken:
      c.DataHolder();
      break;
    case kPidContentFilterProperty:
      // content filtered topic, related topic, filter class and expression, parameters
      for (int i = 0; i < 4; ++i) c.String();
      for (uint32_t i = 0, n = c.Count(8); c.ok() && i < n; ++i) c.String();
      break;
    case kPidDataRepresentation:
      c.Skip(2 * static_cast<std::size_t>(c.Count(2)));
      break;
    case kPidDataSharing:  // domain ids (uint64); Fast DDS loops over the count it reads
      c.Skip(8 * static_cast<std::size_t>(c.Count(8)));
      break;
    default:
      break;
  }
  return c.ok();
}

// A PL_CDR payload (ParameterList.hpp: readParameterListfromCDRMsg): the encapsulation,
// then parameters, each 4-byte aligned, to the sentinel. nullptr when sound; *guid (when
// given) receives PID_PARTICIPANT_GUID's, *has_guid whether there is one.
const char* CheckParameterList(const uint8_t* p, std::size_t n, const uint8_t** guid) {
  if (n < 4 || (p[1] != 0x02 && p[1] != 0x03)) return "a discovery payload not in PL_CDR";
  const bool le = p[1] == 0x03;
  std::size_t q = 4;
  while (true) {
    if (n - q < 4) return "a discovery payload without its sentinel";
    const uint16_t pid = Read16(p + q, le);
    const uint16_t length = Read16(p + q + 2, le);
    if (pid == kPidSentinel) return nullptr;
    if (length > n - q - 4) return "a discovery parameter longer than its payload";
    if (!ParameterFits(p, q + 4, length, le, pid)) {
      return "a discovery parameter whose contents do not fit it";
    }
    // Fast DDS takes the participant from PID_PARTICIPANT_GUID and from PID_KEY_HASH, the
    // last one read winning (ParticipantProxyData::readFromCDRMessage): all must agree.
    if ((pid == kPidParticipantGuid || pid == kPidKeyHash) && guid != nullptr) {
      if (length < 16) return "a participant GUID shorter than 16 bytes";
      if (*guid != nullptr && std::memcmp(*guid, p + q + 4, 12) != 0) {
        return "an announcement naming two participants";
      }
      *guid = p + q + 4;
    }
    q += (4 + static_cast<std::size_t>(length) + 3) & ~std::size_t{3};
    if (q > n) return "a discovery payload without its sentinel";
  }
}

}  // namespace

const char* CheckAnnouncement(const uint8_t* payload, std::size_t size, Announcement* a) {
  const uint8_t* guid = nullptr;
  if (const char* why = CheckParameterList(payload, size, &guid)) return why;
  if (guid == nullptr) return "an announcement without a participant GUID";
  std::copy(guid, guid + 12, a->participant.begin());
  a->digest = Fnv1a(payload, size);
  return nullptr;
}

const char* CheckEndpointData(const uint8_t* payload, std::size_t size) {
  return CheckParameterList(payload, size, nullptr);
}

const char* CheckHandshake(const uint8_t* payload, std::size_t size) {
  // CDR_BE (0x0000) or CDR_LE (0x0001)
  if (size < 4 || payload[0] != 0 || payload[1] > 0x01) return "a handshake payload not in CDR";
  Cdr c(payload, 4, size, payload[1] == 0x01);
  // message_identity, related_message_identity (GUID + int64 each), destination
  // participant, destination endpoint and source endpoint GUIDs
  c.Skip(24 + 24 + 16 + 16 + 16);
  c.String();  // message_class_id
  for (uint32_t i = 0, n = c.Count(16); c.ok() && i < n; ++i) c.DataHolder();
  return c.ok() ? nullptr : "a handshake message whose contents do not fit it";
}

}  // namespace harrier::services::guard_detail
