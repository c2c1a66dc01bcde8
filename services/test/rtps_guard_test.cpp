#include "harrier/services/rtps_guard.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <limits>
#include <vector>

namespace harrier::services {
namespace {

// An RTPS message from `prefix`: the header, then `submessages` as given.
std::vector<uint8_t> Message(const std::vector<std::vector<uint8_t>>& submessages,
                             std::vector<uint8_t> prefix = {}) {
  std::vector<uint8_t> m = {'R', 'T', 'P', 'S', 2, 3, 0x01, 0x0f};
  if (prefix.empty()) {
    for (int i = 0; i < 12; ++i) prefix.push_back(static_cast<uint8_t>(0xa0 + i));
  }
  m.insert(m.end(), prefix.begin(), prefix.end());
  for (const auto& s : submessages) m.insert(m.end(), s.begin(), s.end());
  return m;
}

void Put16(std::vector<uint8_t>* v, uint16_t x) {  // little-endian
  v->push_back(static_cast<uint8_t>(x & 0xff));
  v->push_back(static_cast<uint8_t>(x >> 8));
}

const std::vector<uint8_t> kSpdpWriter = {0x00, 0x01, 0x00, 0xc2};
const std::vector<uint8_t> kUserWriter = {0x00, 0x00, 0x12, 0x03};
const std::vector<uint8_t> kDefaultPrefix = {0xa0, 0xa1, 0xa2, 0xa3, 0xa4, 0xa5,
                                             0xa6, 0xa7, 0xa8, 0xa9, 0xaa, 0xab};

// A participant's announcement payload (PL_CDR_LE): its GUID, `extra` parameters, the sentinel.
std::vector<uint8_t> Announcement(const std::vector<uint8_t>& prefix,
                                  const std::vector<uint8_t>& extra = {}) {
  std::vector<uint8_t> p = {0x00, 0x03, 0x00, 0x00, 0x50, 0x00, 16, 0};
  p.insert(p.end(), prefix.begin(), prefix.end());
  p.insert(p.end(), {0x00, 0x00, 0x01, 0xc1});
  p.insert(p.end(), extra.begin(), extra.end());
  p.insert(p.end(), {0x01, 0x00, 0x00, 0x00});
  return p;
}

// A little-endian DATA submessage from `writer` with `flags` (beyond E) and, when
// `status` >= 0, an inline QoS with PID_STATUS_INFO = status; `payload` bytes of data (an
// SPDP writer's data is the announcement of `guid_prefix`).
std::vector<uint8_t> Data(const std::vector<uint8_t>& writer, uint8_t flags, int status,
                          int payload = 8, uint16_t length_override = 0,
                          const std::vector<uint8_t>& guid_prefix = kDefaultPrefix) {
  std::vector<uint8_t> body;
  Put16(&body, 0);   // extraFlags
  Put16(&body, 16);  // octetsToInlineQos: readerId + writerId + writerSN
  body.insert(body.end(), {0x00, 0x01, 0x00, 0xc7});  // readerId (SPDP reader)
  body.insert(body.end(), writer.begin(), writer.end());
  for (int i = 0; i < 8; ++i) body.push_back(i == 4 ? 1 : 0);  // writerSN 1
  if (status >= 0) {
    flags |= 0x02;
    Put16(&body, 0x0071);
    Put16(&body, 4);
    body.insert(body.end(), {0, 0, 0, static_cast<uint8_t>(status)});
    Put16(&body, 0x0001);  // sentinel
    Put16(&body, 0);
  }
  if (writer == kSpdpWriter && (flags & 0x0c) == 0x04 && payload > 0) {
    const auto a = Announcement(guid_prefix);
    body.insert(body.end(), a.begin(), a.end());
  } else {
    for (int i = 0; i < payload; ++i) body.push_back(0x55);
  }
  std::vector<uint8_t> s = {0x15, static_cast<uint8_t>(flags | 0x01)};
  Put16(&s, length_override != 0 ? length_override : static_cast<uint16_t>(body.size()));
  s.insert(s.end(), body.begin(), body.end());
  return s;
}

const std::vector<uint8_t> kInfoTs = {0x09, 0x01, 8, 0, 1, 2, 3, 4, 5, 6, 7, 8};

std::size_t Size(const std::vector<uint8_t>& v) { return v.size(); }

TEST(RtpsGuardTest, AParticipantAnnouncementPasses) {
  const auto m = Message({kInfoTs, Data(kSpdpWriter, 0x04, -1)});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kPass);
  // and with a status info that says alive
  const auto alive = Message({Data(kSpdpWriter, 0x04, 0)});
  EXPECT_EQ(ClassifyDatagram(alive.data(), Size(alive)), DatagramVerdict::kPass);
}

TEST(RtpsGuardTest, AParticipantDisposeIsDropped) {
  // disposed | unregistered, as Fast DDS announces a departure: key only, status info 3
  const auto m = Message({kInfoTs, Data(kSpdpWriter, 0x08, 3, 16)});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kParticipantDispose);
  // unregistered only, with data; and no data at all
  const auto u = Message({Data(kSpdpWriter, 0x04, 2)});
  EXPECT_EQ(ClassifyDatagram(u.data(), Size(u)), DatagramVerdict::kParticipantDispose);
  const auto none = Message({Data(kSpdpWriter, 0x00, -1, 0)});
  EXPECT_EQ(ClassifyDatagram(none.data(), Size(none)), DatagramVerdict::kParticipantDispose);
  // behind other submessages too
  const auto late = Message({kInfoTs, Data(kUserWriter, 0x04, -1), Data(kSpdpWriter, 0x08, 1)});
  EXPECT_EQ(ClassifyDatagram(late.data(), Size(late)), DatagramVerdict::kParticipantDispose);
}

// The prefix is the sender's claim: the verdict says what it claims, the transport checks
// the address it came from.
TEST(RtpsGuardTest, ADepartureUnderADiscoveryServersPrefixIsSetApart) {
  const std::vector<uint8_t> server = {0x44, 0x53, 0x01, 0x5f, 0x45, 0x50, 0x52, 0x4f, 0x53, 0x49, 0x4d, 0x41};
  const auto m = Message({Data(kSpdpWriter, 0x08, 3, 16)}, server);
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kServerRelay);
  // A server's own announcement is an announcement; its client's, a relay
  const auto own = Message({Data(kSpdpWriter, 0x04, -1, 8, 0, server)}, server);
  EXPECT_EQ(ClassifyDatagram(own.data(), Size(own)), DatagramVerdict::kPass);
  const auto relayed = Message({Data(kSpdpWriter, 0x04, -1)}, server);
  EXPECT_EQ(ClassifyDatagram(relayed.data(), Size(relayed)), DatagramVerdict::kServerRelay);
}

// Fast DDS 2.9.1 steps submessages and inline QoS parameters 4-byte aligned and reads the
// inline QoS right after the fixed fields when octetsToInlineQos is smaller: a departure
// placed where Fast DDS reads it is found there too.
TEST(RtpsGuardTest, ADepartureIsFoundWhereFastDdsReadsIt) {
  // A PAD of length 1 (Fast DDS skips 4), then the departure
  const std::vector<uint8_t> pad1 = {0x01, 0x01, 1, 0, 0, 0, 0, 0};
  auto m = Message({pad1, Data(kSpdpWriter, 0x08, 3, 16)});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kParticipantDispose);
  // INFO_TS of length 9 (Fast DDS skips 12)
  const std::vector<uint8_t> ts9 = {0x09, 0x01, 9, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 0, 0, 0};
  m = Message({ts9, Data(kSpdpWriter, 0x08, 3, 16)});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kParticipantDispose);
  // octetsToInlineQos 0: Fast DDS reads the inline QoS after writerSN but sizes the payload
  // from the offset, past the datagram; dropped whatever it carries
  auto zero = Data(kSpdpWriter, 0x08, 3, 16);
  zero[6] = 0;
  zero[7] = 0;
  m = Message({zero});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kMalformed);
  // A vendor parameter of odd length (aligned to 4) before the status info
  std::vector<uint8_t> body;
  Put16(&body, 0);
  Put16(&body, 16);
  body.insert(body.end(), {0x00, 0x01, 0x00, 0xc7});
  body.insert(body.end(), kSpdpWriter.begin(), kSpdpWriter.end());
  for (int i = 0; i < 8; ++i) body.push_back(i == 4 ? 1 : 0);
  Put16(&body, 0x8000);
  Put16(&body, 1);
  body.insert(body.end(), {0xaa, 0, 0, 0});  // 1 byte and its padding
  Put16(&body, 0x0071);
  Put16(&body, 4);
  body.insert(body.end(), {0, 0, 0, 3});
  Put16(&body, 0x0001);
  Put16(&body, 0);
  for (int i = 0; i < 8; ++i) body.push_back(0x55);  // data: only the status says it left
  std::vector<uint8_t> odd = {0x15, 0x07};  // E | Q | D
  Put16(&odd, static_cast<uint16_t>(body.size()));
  odd.insert(odd.end(), body.begin(), body.end());
  m = Message({odd});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kParticipantDispose);
}

TEST(RtpsGuardTest, AnEndpointsDisposeIsNotAParticipants) {
  // A user (or SEDP) writer's dispose: an endpoint leaving, which peers must see at once
  const auto m = Message({Data(kUserWriter, 0x08, 3)});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kPass);
}

TEST(RtpsGuardTest, NothingIsReadPastTheDatagram) {
  // A datagram cut anywhere is read within its bytes (ASan, valgrind) and a cut
  // submessage is malformed
  const auto m = Message({kInfoTs, Data(kSpdpWriter, 0x08, 3, 16)});
  // Cut after the header or after INFO_TS, it is a whole (short) message
  const std::size_t whole[] = {20, 20 + kInfoTs.size()};
  for (std::size_t n = 0; n < m.size(); ++n) {
    const std::vector<uint8_t> cut(m.begin(), m.begin() + static_cast<long>(n));
    const DatagramVerdict v = ClassifyDatagram(cut.data(), cut.size());
    if (n == whole[0] || n == whole[1]) {
      EXPECT_EQ(v, DatagramVerdict::kPass) << n;
    } else {
      EXPECT_NE(v, DatagramVerdict::kPass) << n;
    }
  }
  EXPECT_EQ(ClassifyDatagram(nullptr, 0), DatagramVerdict::kNotRtps);
  const std::vector<uint8_t> junk(40, 0x41);
  EXPECT_EQ(ClassifyDatagram(junk.data(), junk.size()), DatagramVerdict::kNotRtps);
}

TEST(RtpsGuardTest, ASubmessageLongerThanTheDatagramIsMalformed) {
  const auto lying = Message({Data(kUserWriter, 0x04, -1, 16, 60000)});
  const char* why = nullptr;
  EXPECT_EQ(ClassifyDatagram(lying.data(), Size(lying), &why), DatagramVerdict::kMalformed);
  EXPECT_STREQ(why, "a submessage longer than the datagram");
}

TEST(RtpsGuardTest, AnInlineQosRunningPastItsSubmessageIsMalformed) {
  auto m = Data(kUserWriter, 0x04, 0, 0);
  // The status info parameter claims 40 bytes where 4 follow
  m[4 + 20 + 2] = 40;
  const auto msg = Message({m});
  EXPECT_EQ(ClassifyDatagram(msg.data(), Size(msg)), DatagramVerdict::kMalformed);
}

// A little-endian DATA_FRAG: `count` fragments of `fragment_size` from `first`, of a sample
// of `sample_size`, carrying `payload` bytes.
std::vector<uint8_t> DataFrag(uint32_t first, uint16_t count, uint16_t fragment_size,
                              uint32_t sample_size, std::size_t payload) {
  std::vector<uint8_t> body;
  Put16(&body, 0);
  Put16(&body, 28);  // octetsToInlineQos
  body.insert(body.end(), {0x00, 0x00, 0x12, 0x04});  // readerId
  body.insert(body.end(), kUserWriter.begin(), kUserWriter.end());
  for (int i = 0; i < 8; ++i) body.push_back(i == 4 ? 1 : 0);
  for (int i = 0; i < 4; ++i) body.push_back(static_cast<uint8_t>(first >> (8 * i)));
  Put16(&body, count);
  Put16(&body, fragment_size);
  for (int i = 0; i < 4; ++i) body.push_back(static_cast<uint8_t>(sample_size >> (8 * i)));
  body.insert(body.end(), payload, 0x77);
  std::vector<uint8_t> s = {0x16, 0x01};
  Put16(&s, static_cast<uint16_t>(body.size()));
  s.insert(s.end(), body.begin(), body.end());
  return s;
}

TEST(RtpsGuardTest, FragmentsMustBeBackedByTheDatagramAndFitTheirSample) {
  const auto check = [](const std::vector<uint8_t>& sub) {
    const auto m = Message({kInfoTs, sub});
    return ClassifyDatagram(m.data(), m.size());
  };
  // A sample of 3000 bytes in fragments of 1024: the first two, and the last (952 bytes)
  EXPECT_EQ(check(DataFrag(1, 2, 1024, 3000, 2048)), DatagramVerdict::kPass);
  EXPECT_EQ(check(DataFrag(3, 1, 1024, 3000, 952)), DatagramVerdict::kPass);
  // 32 MB claimed, 64 bytes carried (the datagram that killed io_bridge)
  EXPECT_EQ(check(DataFrag(1, 1, 64, 32u << 20, 64)), DatagramVerdict::kMalformed);
  // fragments not backed by the datagram
  EXPECT_EQ(check(DataFrag(1, 2, 1024, 3000, 1500)), DatagramVerdict::kMalformed);
  // placed past the sample's end
  EXPECT_EQ(check(DataFrag(4, 1, 1024, 3000, 1024)), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(DataFrag(3, 2, 1024, 3000, 2048)), DatagramVerdict::kMalformed);
  // no fragment at all
  EXPECT_EQ(check(DataFrag(0, 1, 1024, 3000, 1024)), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(DataFrag(1, 1, 0, 3000, 16)), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(DataFrag(1, 0, 1024, 3000, 16)), DatagramVerdict::kMalformed);
}

TEST(RtpsGuardTest, ANumberSetWiderThanRtpsAllowsIsMalformed) {
  // ACKNACK: readerId, writerId, bitmapBase (8), numBits, bitmap words, count
  const auto acknack = [](uint32_t bits, std::size_t words) {
    std::vector<uint8_t> body(16, 0);
    body[12] = 1;  // bitmapBase 1
    for (int i = 0; i < 4; ++i) body.push_back(static_cast<uint8_t>(bits >> (8 * i)));
    body.insert(body.end(), 4 * words + 4, 0);
    std::vector<uint8_t> s = {0x06, 0x01};
    Put16(&s, static_cast<uint16_t>(body.size()));
    s.insert(s.end(), body.begin(), body.end());
    return Message({s});
  };
  const auto ok = acknack(64, 2);
  EXPECT_EQ(ClassifyDatagram(ok.data(), ok.size()), DatagramVerdict::kPass);
  const auto wide = acknack(100000, 2);
  EXPECT_EQ(ClassifyDatagram(wide.data(), wide.size()), DatagramVerdict::kMalformed);
  const auto short_bitmap = acknack(256, 2);
  EXPECT_EQ(ClassifyDatagram(short_bitmap.data(), short_bitmap.size()), DatagramVerdict::kMalformed);
}

// eProsima's statistics submessage (id 0x80, 56 bytes), with `length` in its header.
std::vector<uint8_t> Statistics(uint16_t length = 56) {
  std::vector<uint8_t> s = {0x80, 0x01};
  Put16(&s, length);
  s.insert(s.end(), 56, 0);
  return s;
}

TEST(RtpsGuardTest, AStatisticsSubmessageMustEndTheDatagram) {
  const auto check = [](const std::vector<std::vector<uint8_t>>& subs) {
    const auto m = Message(subs);
    return ClassifyDatagram(m.data(), m.size());
  };
  // As Fast DDS sends it: last
  EXPECT_EQ(check({kInfoTs, Data(kUserWriter, 0x04, -1), Statistics()}), DatagramVerdict::kPass);
  // Length 0: it runs to the end, so it ends the datagram
  EXPECT_EQ(check({kInfoTs, Statistics(0)}), DatagramVerdict::kPass);
  // Anywhere else Fast DDS 2.9.1 asserts on it
  EXPECT_EQ(check({Statistics(), kInfoTs}), DatagramVerdict::kMalformed);
  EXPECT_EQ(check({kInfoTs, Statistics(), Data(kUserWriter, 0x04, -1)}), DatagramVerdict::kMalformed);
  EXPECT_EQ(check({Statistics(), Statistics()}), DatagramVerdict::kMalformed);
}

// A little-endian HEARTBEAT of kUserWriter: first and last sequence numbers.
std::vector<uint8_t> Heartbeat(int64_t first, int64_t last, uint16_t length = 28) {
  std::vector<uint8_t> s = {0x07, 0x01};
  Put16(&s, length);
  s.insert(s.end(), 4, 0);  // readerId unknown
  s.insert(s.end(), kUserWriter.begin(), kUserWriter.end());
  for (const int64_t sn : {first, last}) {
    const auto high = static_cast<uint32_t>(sn >> 32);
    const auto low = static_cast<uint32_t>(sn);
    for (int i = 0; i < 4; ++i) s.push_back(static_cast<uint8_t>(high >> (8 * i)));
    for (int i = 0; i < 4; ++i) s.push_back(static_cast<uint8_t>(low >> (8 * i)));
  }
  s.insert(s.end(), {7, 0, 0, 0});  // count
  s.resize(4 + length, 0);
  return s;
}

// A DATA of kUserWriter numbered `sn`.
std::vector<uint8_t> DataNumbered(int64_t sn) {
  auto s = Data(kUserWriter, 0x04, -1);
  for (int i = 0; i < 4; ++i) s[4 + 12 + i] = static_cast<uint8_t>(static_cast<uint64_t>(sn) >> (32 + 8 * i));
  for (int i = 0; i < 4; ++i) s[4 + 16 + i] = static_cast<uint8_t>(static_cast<uint64_t>(sn) >> (8 * i));
  return s;
}

std::vector<SequenceClaim> Claims(const std::vector<uint8_t>& m) {
  DatagramFacts facts;
  const char* why = "";
  EXPECT_EQ(ClassifyDatagram(m.data(), m.size(), &why, &facts), DatagramVerdict::kPass) << why;
  return facts.claims;
}

TEST(RtpsGuardTest, SamplesHeartbeatsAndGapsClaimTheirWritersSequenceNumbers) {
  const auto claims = Claims(Message({kInfoTs, DataNumbered(41), Heartbeat(3, 1L << 40)}));
  ASSERT_EQ(claims.size(), 3u);
  EXPECT_EQ(claims[0].sequence, 41);
  EXPECT_EQ(claims[1].sequence, 1L << 40);
  EXPECT_EQ(claims[0].writer, claims[1].writer);
  // and the HEARTBEAT's count, which a reader takes only when above the last
  EXPECT_EQ(claims[2].kind, SequenceClaim::Kind::kHeartbeatCount);
  EXPECT_EQ(claims[2].sequence, 7);
  EXPECT_EQ(claims[0].writer[0], 0xa0);  // the header's prefix
  EXPECT_EQ(claims[0].writer[15], 0x03);  // the writer's entity id
  // A HEARTBEAT whose first is beyond its last claims the first
  EXPECT_EQ(Claims(Message({Heartbeat(1L << 40, 5)}))[0].sequence, 1L << 40);
  // INFO_SRC names whose writers follow
  std::vector<uint8_t> info_src = {0x0c, 0x01, 20, 0, 0, 0, 0, 0, 2, 3, 1, 15};
  for (int i = 0; i < 12; ++i) info_src.push_back(static_cast<uint8_t>(0x30 + i));
  const auto relayed = Claims(Message({info_src, DataNumbered(9)}));
  ASSERT_EQ(relayed.size(), 1u);
  EXPECT_EQ(relayed[0].writer[0], 0x30);
  // GAP: gapStart 5, gapList base 10, 40 bits, bit 33 set: 43 is the highest irrelevant
  std::vector<uint8_t> gap = {0x08, 0x01};
  Put16(&gap, 4 + 4 + 8 + 8 + 4 + 8);
  gap.insert(gap.end(), 4, 0);
  gap.insert(gap.end(), kUserWriter.begin(), kUserWriter.end());
  gap.insert(gap.end(), {0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0, 10, 0, 0, 0, 40, 0, 0, 0});
  gap.insert(gap.end(), {0, 0, 0, 0, 0x00, 0x00, 0x00, 0x40});  // word 1, bit 1 (MSB first)
  EXPECT_EQ(Claims(Message({gap}))[0].sequence, 43);
  // A HEARTBEAT shorter than its fields is malformed
  const auto short_hb = Message({Heartbeat(1, 2, 20)});
  EXPECT_EQ(ClassifyDatagram(short_hb.data(), short_hb.size()), DatagramVerdict::kMalformed);
}

// A little-endian GAP of kUserWriter from `start` to `base`, no bits.
std::vector<uint8_t> Gap(int64_t start, int64_t base) {
  std::vector<uint8_t> s = {0x08, 0x01};
  Put16(&s, 28);
  s.insert(s.end(), 4, 0);
  s.insert(s.end(), kUserWriter.begin(), kUserWriter.end());
  for (const int64_t sn : {start, base}) {
    for (int i = 0; i < 4; ++i) s.push_back(static_cast<uint8_t>(static_cast<uint64_t>(sn) >> (32 + 8 * i)));
    for (int i = 0; i < 4; ++i) s.push_back(static_cast<uint8_t>(static_cast<uint64_t>(sn) >> (8 * i)));
  }
  s.insert(s.end(), 4, 0);  // numBits 0
  return s;
}

TEST(RtpsGuardTest, ASequenceNumberNoWriterReachesIsMalformed) {
  const auto check = [](const std::vector<uint8_t>& sub) {
    const auto m = Message({sub});
    return ClassifyDatagram(m.data(), m.size());
  };
  EXPECT_EQ(check(Heartbeat(1, 200)), DatagramVerdict::kPass);
  EXPECT_EQ(check(Heartbeat(1, 0)), DatagramVerdict::kPass);  // an empty writer
  // A HEARTBEAT's last of 2^63 - 1: Fast DDS asserts on the number after it
  EXPECT_EQ(check(Heartbeat(1, std::numeric_limits<int64_t>::max())), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(Heartbeat(kMaxSequence, kMaxSequence)), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(Heartbeat(-5, 3)), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(DataNumbered(0)), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(DataNumbered(-1)), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(DataNumbered(kMaxSequence - 1)), DatagramVerdict::kPass);
  // A GAP from 1 to 2^63 - 1: Fast DDS walks every number under the reader's lock
  EXPECT_EQ(check(Gap(1, 1 + kMaxGapRange)), DatagramVerdict::kPass);
  EXPECT_EQ(check(Gap(1, 2 + kMaxGapRange)), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(Gap(1, std::numeric_limits<int64_t>::max())), DatagramVerdict::kMalformed);
  EXPECT_EQ(check(Gap(0, 5)), DatagramVerdict::kMalformed);
}

TEST(RtpsGuardTest, AnInlineQosOffsetInsideTheFixedFieldsIsMalformed) {
  // DATA_FRAG with octetsToInlineQos 0 and a sentinel: Fast DDS sizes the payload from the
  // offset, 28 bytes past the datagram, and frees a pointer into the receive buffer
  auto frag = DataFrag(1, 1, 4, 4, 8);
  frag[1] |= 0x02;   // inline QoS
  frag[6] = 0;       // octetsToInlineQos 0
  frag[7] = 0;
  frag[4 + 32] = 0x01;  // PID_SENTINEL where the first fragment was
  frag[4 + 33] = 0;
  frag[4 + 34] = 0;
  frag[4 + 35] = 0;
  const auto m = Message({frag});
  const char* why = nullptr;
  EXPECT_EQ(ClassifyDatagram(m.data(), m.size(), &why), DatagramVerdict::kMalformed);
  EXPECT_STREQ(why, "DATA_FRAG inline QoS offset inside its fixed fields");
  // a negative offset too
  frag[6] = 0xf0;
  frag[7] = 0xff;
  const auto negative = Message({frag});
  EXPECT_EQ(ClassifyDatagram(negative.data(), negative.size()), DatagramVerdict::kMalformed);
}

TEST(RtpsGuardTest, AnAnnouncementOfAnotherParticipantIsDroppedAndOneThatChangesIsNotPinned) {
  // A live peer's GUID and a lease of 0 under the attacker's own prefix: Fast DDS takes it
  // as the peer's update and drops the peer at once
  const std::vector<uint8_t> peer = {1, 15, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88, 0x99, 0xaa};
  std::vector<uint8_t> lease0 = {0x02, 0x00, 8, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  std::vector<uint8_t> sub = Data(kSpdpWriter, 0x04, -1, 8, 0, peer);
  const auto forged = Message({sub});  // header: kDefaultPrefix
  const char* why = nullptr;
  EXPECT_EQ(ClassifyDatagram(forged.data(), forged.size(), &why), DatagramVerdict::kMalformed);
  EXPECT_STREQ(why, "an announcement of another participant than its sender");
  // Under the peer's own prefix it passes the parser; the pins keep the first it said
  const auto first = Message({Data(kSpdpWriter, 0x04, -1, 8, 0, peer)}, peer);
  DatagramFacts facts;
  ASSERT_EQ(ClassifyDatagram(first.data(), first.size(), nullptr, &facts), DatagramVerdict::kPass);
  ASSERT_EQ(facts.announcements.size(), 1u);
  AnnouncementPins pins;
  const auto t0 = AnnouncementPins::Clock::time_point{} + std::chrono::hours(1);
  EXPECT_TRUE(pins.Admit(facts.announcements, t0));
  EXPECT_TRUE(pins.Admit(facts.announcements, t0 + std::chrono::milliseconds(250)));  // again
  // the same participant, lease 0
  std::vector<uint8_t> body;
  Put16(&body, 0);
  Put16(&body, 16);
  body.insert(body.end(), {0x00, 0x01, 0x00, 0xc7, 0x00, 0x01, 0x00, 0xc2, 0, 0, 0, 0, 2, 0, 0, 0});
  const auto a = Announcement(peer, lease0);
  body.insert(body.end(), a.begin(), a.end());
  std::vector<uint8_t> rewritten = {0x15, 0x05};
  Put16(&rewritten, static_cast<uint16_t>(body.size()));
  rewritten.insert(rewritten.end(), body.begin(), body.end());
  const auto update = Message({rewritten}, peer);
  ASSERT_EQ(ClassifyDatagram(update.data(), update.size(), nullptr, &facts), DatagramVerdict::kPass);
  EXPECT_FALSE(pins.Admit(facts.announcements, t0 + std::chrono::seconds(1)));
  // a participant not heard for kForget may come back saying something else
  EXPECT_TRUE(pins.Admit(facts.announcements, t0 + std::chrono::seconds(2) + AnnouncementPins::kForget));
}

TEST(RtpsGuardTest, ADiscoveryPayloadMustFitItsParameters) {
  const auto announce = [](const std::vector<uint8_t>& extra) {
    std::vector<uint8_t> body;
    Put16(&body, 0);
    Put16(&body, 16);
    body.insert(body.end(), {0x00, 0x01, 0x00, 0xc7, 0x00, 0x01, 0x00, 0xc2, 0, 0, 0, 0, 1, 0, 0, 0});
    const auto a = Announcement(kDefaultPrefix, extra);
    body.insert(body.end(), a.begin(), a.end());
    std::vector<uint8_t> s = {0x15, 0x05};
    Put16(&s, static_cast<uint16_t>(body.size()));
    s.insert(s.end(), body.begin(), body.end());
    const auto m = Message({s});
    return ClassifyDatagram(m.data(), m.size());
  };
  // An identity token: class_id "ab", no properties, no binary properties
  const std::vector<uint8_t> token = {0x01, 0x10, 16, 0, 3, 0, 0, 0, 'a', 'b', 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(announce(token), DatagramVerdict::kPass);
  // class_id of 2^32 - 32 bytes: 32 bits of position plus it wrap, Fast DDS resizes to 4 GB
  const std::vector<uint8_t> wrap = {0x01, 0x10, 8, 0, 0xe0, 0xff, 0xff, 0xff, 0, 0, 0, 0};
  EXPECT_EQ(announce(wrap), DatagramVerdict::kMalformed);
  // a property count of 2^32 - 1 (Fast DDS resizes to it)
  const std::vector<uint8_t> props = {0x59, 0x00, 4, 0, 0xff, 0xff, 0xff, 0xff};
  EXPECT_EQ(announce(props), DatagramVerdict::kMalformed);
  // user data longer than its parameter
  const std::vector<uint8_t> user = {0x2c, 0x00, 8, 0, 200, 0, 0, 0, 1, 2, 3, 4};
  EXPECT_EQ(announce(user), DatagramVerdict::kMalformed);
  // an entity name that fits
  const std::vector<uint8_t> name = {0x62, 0x00, 8, 0, 4, 0, 0, 0, 'i', 'o', '!', 0};
  EXPECT_EQ(announce(name), DatagramVerdict::kPass);
  // a parameter longer than the payload, and no sentinel
  const std::vector<uint8_t> longer = {0x62, 0x00, 0xff, 0x0f};
  EXPECT_EQ(announce(longer), DatagramVerdict::kMalformed);
}

TEST(RtpsGuardTest, OnASecureParticipantOnlyBuiltinEndpointsSpeakInTheClear) {
  const auto verdict = [](const std::vector<uint8_t>& sub, bool secure) {
    const auto m = Message({kInfoTs, sub});
    return ClassifyDatagram(m.data(), m.size(), nullptr, nullptr, secure);
  };
  // a command sample in the clear: anyone's in plain mode, never a peer's in secure mode
  EXPECT_EQ(verdict(Data(kUserWriter, 0x04, -1), false), DatagramVerdict::kPass);
  EXPECT_EQ(verdict(Data(kUserWriter, 0x04, -1), true), DatagramVerdict::kMalformed);
  EXPECT_EQ(verdict(Heartbeat(1, 2), true), DatagramVerdict::kMalformed);
  // announcements and the plain builtin endpoints' bookkeeping
  EXPECT_EQ(verdict(Data(kSpdpWriter, 0x04, -1), true), DatagramVerdict::kPass);
  std::vector<uint8_t> sedp_hb = Heartbeat(1, 0);
  sedp_hb[8] = 0x00;
  sedp_hb[9] = 0x00;
  sedp_hb[10] = 0x03;
  sedp_hb[11] = 0xc2;
  EXPECT_EQ(verdict(sedp_hb, true), DatagramVerdict::kPass);
  // wrapped in SEC_PREFIX ... SEC_POSTFIX, a submessage is Fast DDS's to verify
  const std::vector<uint8_t> prefix = {0x31, 0x01, 4, 0, 1, 2, 3, 4};
  const std::vector<uint8_t> postfix = {0x32, 0x01, 4, 0, 1, 2, 3, 4};
  const auto m = Message({prefix, Heartbeat(1, 2), postfix});
  EXPECT_EQ(ClassifyDatagram(m.data(), m.size(), nullptr, nullptr, true), DatagramVerdict::kPass);
}

TEST(RtpsGuardTest, ACountFarAheadIsAJumpAndGapsAreBoundedPerDatagram) {
  SequenceWindow window;
  const auto t0 = SequenceWindow::Clock::time_point{} + std::chrono::hours(1);
  auto hb = Heartbeat(1, 10);
  EXPECT_TRUE(window.Admit(Claims(Message({hb})), t0));
  // count 0xffffffff: the reader would ignore every real HEARTBEAT of that writer after it
  hb[4 + 24] = 0xff;
  hb[4 + 25] = 0xff;
  hb[4 + 26] = 0xff;
  hb[4 + 27] = 0xff;
  EXPECT_FALSE(window.Admit(Claims(Message({hb})), t0 + std::chrono::milliseconds(100)));
  // Many GAPs in one datagram: their spans add up
  std::vector<std::vector<uint8_t>> gaps;
  for (int i = 0; i < 3; ++i) gaps.push_back(Gap(1, 1 + kMaxGapRange / 2));
  const auto m = Message(gaps);
  const char* why = nullptr;
  EXPECT_EQ(ClassifyDatagram(m.data(), m.size(), &why), DatagramVerdict::kMalformed);
  EXPECT_STREQ(why, "GAPs over more numbers than a reader can miss");
}

TEST(RtpsGuardTest, AnAnnouncementsKeyHashNamesItsSenderToo) {
  // PID_PARTICIPANT_GUID says the sender, PID_KEY_HASH (read last) a live peer
  std::vector<uint8_t> key = {0x70, 0x00, 16, 0};
  for (int i = 0; i < 12; ++i) key.push_back(static_cast<uint8_t>(0x11 * (i + 1)));
  key.insert(key.end(), {0, 0, 1, 0xc1});
  std::vector<uint8_t> body;
  Put16(&body, 0);
  Put16(&body, 16);
  body.insert(body.end(), {0x00, 0x01, 0x00, 0xc7, 0x00, 0x01, 0x00, 0xc2, 0, 0, 0, 0, 1, 0, 0, 0});
  const auto a = Announcement(kDefaultPrefix, key);
  body.insert(body.end(), a.begin(), a.end());
  std::vector<uint8_t> sub = {0x15, 0x05};
  Put16(&sub, static_cast<uint16_t>(body.size()));
  sub.insert(sub.end(), body.begin(), body.end());
  const auto m = Message({sub});
  const char* why = nullptr;
  EXPECT_EQ(ClassifyDatagram(m.data(), m.size(), &why), DatagramVerdict::kMalformed);
  EXPECT_STREQ(why, "an announcement naming two participants");
}

TEST(RtpsGuardTest, OnASecureParticipantSecureBuiltinEndpointsNeverSpeakInTheClear) {
  // a HEARTBEAT of the secure SEDP writer ff.00.03.c2 in the clear
  auto hb = Heartbeat(1L << 40, 1L << 40);
  hb[8] = 0xff;
  hb[9] = 0x00;
  hb[10] = 0x03;
  hb[11] = 0xc2;
  const auto m = Message({hb});
  EXPECT_EQ(ClassifyDatagram(m.data(), m.size(), nullptr, nullptr, true), DatagramVerdict::kMalformed);
  EXPECT_EQ(ClassifyDatagram(m.data(), m.size(), nullptr, nullptr, false), DatagramVerdict::kPass);
}

TEST(RtpsGuardTest, AWritersSequenceNumberMayNotRunAheadOfItsRate) {
  SequenceWindow window;
  using namespace std::chrono_literals;
  const auto t0 = SequenceWindow::Clock::time_point{} + 1h;
  const auto at = [&](int64_t sn, std::chrono::microseconds after) {
    return window.Admit(Claims(Message({DataNumbered(sn)})), t0 + after);
  };
  EXPECT_TRUE(at(1000, 0us));  // first seen: taken as it is
  EXPECT_TRUE(at(1001, 5000us));
  EXPECT_TRUE(at(900, 5000us));  // a repair of an old sample
  // 2^40 five milliseconds later: the sample that silences the writer at a reader
  EXPECT_FALSE(at(1L << 40, 10000us));
  EXPECT_FALSE(window.Admit(Claims(Message({Heartbeat(1L << 40, 1L << 40)})), t0 + 10000us));
  // Within the slack and the rate: samples lost on the way, or a burst
  EXPECT_TRUE(at(1001 + SequenceWindow::kSlack + 100, 10000us));
  // Ten seconds unheard at the top rate, a link cut: its numbers have moved on
  EXPECT_TRUE(at(1165 + 190000, 10s));
  EXPECT_FALSE(at(1165 + 190000 + 300000, 10s + 1ms));
  // A datagram with one claim beyond is dropped whole and records nothing
  EXPECT_FALSE(window.Admit(Claims(Message({DataNumbered(191166), DataNumbered(1L << 41)})), t0 + 10s));
  EXPECT_TRUE(at(191165 + SequenceWindow::kSlack, 10s));
  EXPECT_EQ(window.writers(), 1u);
}

TEST(RtpsGuardTest, AFloodOfWritersLeavesTheWindowBounded) {
  SequenceWindow window;
  const auto t0 = SequenceWindow::Clock::time_point{} + std::chrono::hours(1);
  std::vector<SequenceClaim> claims(1);
  for (uint32_t i = 0; i < 3 * SequenceWindow::kMaxWriters; ++i) {
    for (int b = 0; b < 4; ++b) claims[0].writer[b] = static_cast<uint8_t>(i >> (8 * b));
    claims[0].sequence = 1;
    EXPECT_TRUE(window.Admit(claims, t0));
  }
  EXPECT_EQ(window.writers(), SequenceWindow::kMaxWriters);
  // Once the flood is older than kForget, new writers are tracked again
  claims[0].writer.fill(0xee);
  EXPECT_TRUE(window.Admit(claims, t0 + SequenceWindow::kForget + std::chrono::seconds(1)));
  EXPECT_EQ(window.writers(), 1u);
}

}  // namespace
}  // namespace harrier::services
