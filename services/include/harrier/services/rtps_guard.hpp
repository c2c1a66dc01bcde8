#pragma once
// What every Harrier participant lets through, in front of Fast DDS 2.9.1's receive path
// (RTPS 2.3, sec. 8.3 and 9.4), and what it never sends. Debian 12's build
// (2.9.1+ds-1+deb12u2) carries fixes up to October 2023 and none after; what it takes on
// trust, the guard checks first (docs/security.md, "The RTPS guard").
//
// The datagram is walked as Fast DDS 2.9.1 walks it (submessages and parameters 4-byte
// aligned, a length of 0 running to the end, the inline QoS right after the fixed fields,
// INFO_SRC naming the sender of what follows), so nothing hides from the guard in a stride
// Fast DDS reads differently. Dropped and counted:
//
// Departures. An SPDP participant dispose (a DATA from the SPDP writer 00.01.00.c2 whose
// status info says disposed or unregistered, or that carries no data): the peer is
// dropped at its lease (1 s) instead, as a killed one is. Fast DDS 2.9.1 aborts a process
// that handles a departure while the peer's lease timer fires, and one forged departure
// unmatched a peer for good (CVE-2023-50257's class).
//
// Announcements that rewrite a peer. An SPDP announcement is the sender's own word in
// 2.9.1, even with DDS Security, and Fast DDS overwrites a known participant's lease,
// locators and tokens with whatever a later one says (ParticipantProxyData::updateData):
// one announcement with a live peer's GUID and a lease of 0 dropped the peer. So an
// announcement of another participant than its sender, and one that differs from the
// first a participant made (a participant announces the same bytes all its life), are
// dropped; the announced participant is read from its GUID and its key hash, as Fast DDS
// reads it. Discovery servers relay their clients' announcements and departures: those
// pass only from the address of a server the participant is configured with, or from
// loopback when it has servers (the server's GUID prefix,
// 44.53.<id>.5f.45.50.52.4f.53.49.4d.41, is anyone's to write).
//
// Malformed datagrams. A submessage longer than the datagram; an inline QoS running past
// its submessage or before the fixed fields end; a sequence or fragment number set wider
// than 256 bits; a sequence number below 1 or at 2^48 and above (no writer gets there; a
// HEARTBEAT's last of 2^63-1 trips an assertion); GAPs over more than kMaxGapRange
// numbers in one datagram (Fast DDS walks every one under the reader's lock); a DATA_FRAG whose fragments
// are not backed by the datagram or do not fit its sample, or of a sample over
// kMaxSampleBytes (one claiming 32 MB killed io_bridge, CVE-2026-22590's class), or of a
// discovery or handshake sample (never fragmented, and its contents must be checked); a
// statistics submessage (0x80, 56 bytes) anywhere but last (Debian's build asserts on it);
// a discovery payload whose strings, sequences, counts or tokens do not fit their
// parameter (Fast DDS's readers resize to a claimed length before checking it); and, on a
// secure participant, a submessage in the clear for an endpoint that the governance
// protects, or of a secure builtin endpoint (only SPDP, the authentication handshake and
// the unused plain builtin endpoints are in the clear).
//
// Sequence jumps. A DATA, DATA_FRAG, HEARTBEAT, HEARTBEAT_FRAG or GAP of a writer whose
// number (or a HEARTBEAT's, HEARTBEAT_FRAG's, ACKNACK's or NACK_FRAG's count, which peers
// take only when above the last) is more than SequenceWindow's slack plus its top rate
// times the time since that endpoint's last datagram above the highest it let through. Fast DDS takes the sender's
// word: a best-effort reader ignores every sample at or below the last it delivered, a
// reliable one every sample below a HEARTBEAT's first, so one datagram under a live
// writer's GUID numbered 2^40 silenced that writer at the reader for good. A real writer
// numbers its samples one by one at a bounded rate and never leaves the window.
//
// Sent datagrams: none while the guard is muted. A participant mutes its guard before it
// is deleted, so it leaves without a departure message whatever the peers run.
//
// ClassifyDatagram is a pure parser: it never reads past `size` and never throws.
#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <unordered_map>
#include <vector>

namespace harrier::services {

// The largest sample a Harrier peer sends, discovery data with DDS Security's tokens
// included, is a few kB; a fragmented one claiming more than this is refused.
constexpr uint32_t kMaxSampleBytes = 1u << 20;
// Sequence numbers a writer reaches: 2^48 is 445 years at 20 kHz.
constexpr int64_t kMaxSequence = int64_t{1} << 48;
// The most numbers one GAP may declare irrelevant: a reader cut off for 5 min at 200 Hz.
constexpr int64_t kMaxGapRange = int64_t{1} << 16;

enum class DatagramVerdict {
  kPass,
  kParticipantDispose,  // dropped
  kServerRelay,         // under a discovery server's prefix, a departure or an announcement
                        // of another participant: passed only from a configured server
  kMalformed,           // dropped
  kNotRtps,             // not an RTPS message (left to Fast DDS, which ignores it)
};
const char* ToString(DatagramVerdict verdict);

using GuidPrefix = std::array<uint8_t, 12>;
using Guid = std::array<uint8_t, 16>;

/// A writer's sequence number as one datagram states it: a sample's (DATA, DATA_FRAG,
/// HEARTBEAT_FRAG), the larger of a HEARTBEAT's first and last, the last a GAP declares
/// irrelevant.
struct SequenceClaim {
  // What is claimed: a sequence number, or the count of the endpoint's HEARTBEATs,
  // HEARTBEAT_FRAGs (a writer's), ACKNACKs or NACK_FRAGs (a reader's), which a peer takes
  // only when above the last it took.
  enum class Kind : uint8_t { kSequence, kHeartbeatCount, kHeartbeatFragCount, kAckNackCount, kNackFragCount };
  Guid writer{};  // GUID prefix and entity id (of the writer, or the reader for its counts)
  int64_t sequence = 0;
  Kind kind = Kind::kSequence;
};

/// An SPDP announcement: the participant it announces (its sender, else it is not passed)
/// and a digest of what it says.
struct Announcement {
  GuidPrefix participant{};
  uint64_t digest = 0;
};

/// What a passed datagram states, for the guard's state (SequenceWindow, AnnouncementPins).
struct DatagramFacts {
  std::vector<SequenceClaim> claims;
  std::vector<Announcement> announcements;
  void clear() {
    claims.clear();
    announcements.clear();
  }
};

/// The verdict on one received datagram; *why (when given) says what was found, *facts
/// (when given, cleared first) what it states. `secure`: the receiving participant runs
/// DDS Security with Harrier's governance (every topic protected).
DatagramVerdict ClassifyDatagram(const uint8_t* data, std::size_t size, const char** why = nullptr,
                                 DatagramFacts* facts = nullptr, bool secure = false);

/// Per writer, the highest sequence number let through and when. Thread-safe: the
/// transports' receive threads share it.
class SequenceWindow {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr int64_t kSlack = 64;             // samples, whatever the time since
  static constexpr double kTopRateHz = 20000.0;     // samples a second a writer may send
  static constexpr std::size_t kMaxWriters = 4096;  // then records unseen for kForget go
  static constexpr std::chrono::seconds kForget{30};

  /// True when every claim is within its writer's window at `now`, and then records them;
  /// false (nothing recorded) when one is beyond. A writer not seen before is admitted.
  bool Admit(const std::vector<SequenceClaim>& claims, Clock::time_point now);
  std::size_t writers() const;

  using Key = std::array<uint8_t, 17>;  // the GUID and the claim's kind

 private:
  struct Record {
    int64_t highest = 0;
    Clock::time_point seen;
  };
  struct Hash {
    std::size_t operator()(const Key& key) const;
  };
  mutable std::mutex mutex_;
  std::unordered_map<Key, Record, Hash> records_;
};

/// Per participant, the digest of the first announcement let through. Thread-safe.
class AnnouncementPins {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr std::size_t kMaxParticipants = 4096;  // then pins unseen for kForget go
  static constexpr std::chrono::seconds kForget{30};

  /// True when every announcement says what its participant first said (or is its first,
  /// or its pin went unheard for kForget), and then records them; false (nothing
  /// recorded) otherwise.
  bool Admit(const std::vector<Announcement>& announcements, Clock::time_point now);
  std::size_t participants() const;

 private:
  struct Pin {
    uint64_t digest = 0;
    Clock::time_point seen;
  };
  struct Hash {
    std::size_t operator()(const GuidPrefix& prefix) const;
  };
  mutable std::mutex mutex_;
  std::unordered_map<GuidPrefix, Pin, Hash> pins_;
};

/// A participant's guard: shared by its transports and the participant that mutes it.
struct GuardState {
  std::atomic<bool> muted{false};
  std::atomic<uint64_t> disposes_dropped{0};
  std::atomic<uint64_t> malformed_dropped{0};
  std::atomic<uint64_t> jumps_dropped{0};
  std::atomic<uint64_t> announcements_dropped{0};
  std::atomic<uint64_t> sends_muted{0};
  SequenceWindow sequences;
  AnnouncementPins announcements;
  // Set before the participant is created and read-only after: DDS Security on, and the
  // addresses (Fast DDS Locator_t::address) of its discovery servers.
  bool secure = false;
  std::vector<std::array<uint8_t, 16>> server_addresses;
};

}  // namespace harrier::services
