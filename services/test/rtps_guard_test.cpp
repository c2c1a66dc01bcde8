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

TEST(RtpsGuardTest, ADepartureADiscoveryServerRelaysPasses) {
  const std::vector<uint8_t> server = {0x44, 0x53, 0x01, 0x5f, 0x45, 0x50, 0x52, 0x4f, 0x53, 0x49, 0x4d, 0x41};
  const auto m = Message({Data(kSpdpWriter, 0x08, 3, 16)}, server);
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kPass);
}

TEST(RtpsGuardTest, AnEndpointsDisposeIsNotAParticipants) {
  // A user (or SEDP) writer's dispose: an endpoint leaving, which peers must see at once
  const auto m = Message({Data(kUserWriter, 0x08, 3)});
  EXPECT_EQ(ClassifyDatagram(m.data(), Size(m)), DatagramVerdict::kPass);
}

TEST(RtpsGuardTest, NothingIsReadPastTheDatagram) {
  // A submessage that claims more than the datagram holds, and a datagram cut anywhere
  const auto m = Message({Data(kSpdpWriter, 0x08, 3, 16)});
  for (std::size_t n = 0; n <= m.size(); ++n) {
    const std::vector<uint8_t> cut(m.begin(), m.begin() + static_cast<long>(n));
    ClassifyDatagram(cut.data(), cut.size());  // must not read past cut.size() (ASan, valgrind)
  }
  const auto lying = Message({Data(kSpdpWriter, 0x08, 3, 16, 60000)});
  EXPECT_EQ(ClassifyDatagram(lying.data(), Size(lying)), DatagramVerdict::kPass);
  EXPECT_EQ(ClassifyDatagram(nullptr, 0), DatagramVerdict::kNotRtps);
  const std::vector<uint8_t> junk(40, 0x41);
  EXPECT_EQ(ClassifyDatagram(junk.data(), junk.size()), DatagramVerdict::kNotRtps);
}

}  // namespace
}  // namespace harrier::services
