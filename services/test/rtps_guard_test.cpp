#include "harrier/services/rtps_guard.hpp"

#include <gtest/gtest.h>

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

// A little-endian DATA submessage from `writer` with `flags` (beyond E) and, when
// `status` >= 0, an inline QoS with PID_STATUS_INFO = status; `payload` bytes of data.
std::vector<uint8_t> Data(const std::vector<uint8_t>& writer, uint8_t flags, int status,
                          int payload = 8, uint16_t length_override = 0) {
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
  for (int i = 0; i < payload; ++i) body.push_back(0x55);
  std::vector<uint8_t> s = {0x15, static_cast<uint8_t>(flags | 0x01)};
  Put16(&s, length_override != 0 ? length_override : static_cast<uint16_t>(body.size()));
  s.insert(s.end(), body.begin(), body.end());
  return s;
}

const std::vector<uint8_t> kSpdpWriter = {0x00, 0x01, 0x00, 0xc2};
const std::vector<uint8_t> kUserWriter = {0x00, 0x00, 0x12, 0x03};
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
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kServerDeparture);
  // A server's announcement is an announcement
  const auto alive = Message({Data(kSpdpWriter, 0x04, -1)}, server);
  EXPECT_EQ(ClassifyDatagram(alive.data(), Size(alive)), DatagramVerdict::kPass);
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
  // octetsToInlineQos 0: the inline QoS right after writerSN all the same
  auto zero = Data(kSpdpWriter, 0x08, 3, 16);
  zero[6] = 0;
  zero[7] = 0;
  m = Message({zero});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kParticipantDispose);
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

}  // namespace
}  // namespace harrier::services
