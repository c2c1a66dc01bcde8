#pragma once
// What every Harrier participant lets through, in front of Fast DDS 2.9.1's receive path
// (RTPS 2.3, sec. 8.3 and 9.4), and what it never sends.
//
// Received datagrams: a datagram carrying an SPDP participant dispose (a DATA from the
// SPDP builtin participant writer, ENTITYID 00.01.00.c2, whose inline QoS status info says
// disposed or unregistered, or that carries no data) is dropped and counted. A departed
// peer is then dropped at its lease (1 s), as a killed one always is. Departures a Fast DDS
// discovery server relays (its GUID prefix 44.53.<id>.5f.45.50.52.4f.53.49.4d.41 in the
// header) pass only when they come from the address of a server the participant is
// configured with: with servers, they are how a client learns that a peer went, and the
// prefix alone is anyone's to write. The datagram is walked as Fast DDS 2.9.1 walks it
// (submessages and parameters 4-byte aligned, the inline QoS at octetsToInlineQos or
// right after the fixed fields), so no departure hides from the guard in a stride Fast DDS
// reads differently.
// Why: Fast DDS 2.9.1 aborts a process that handles a departure while the peer's lease
// timer fires (PDP::remove_remote_participant; docs/design.md, "Shutdown, rejoins and the
// RTPS guard"), and a forged dispose, one datagram from anyone on the network, unmatches a
// peer for good.
//
// A malformed datagram is dropped and counted too: a submessage longer than the datagram,
// an inline QoS list running past its submessage, a sequence or fragment number set wider
// than 256 bits or past its submessage, and a DATA_FRAG whose fragments are not backed by
// the datagram or do not fit the sample it claims (or claims a sample over
// kMaxSampleBytes). Fast DDS 2.9.1 trusts DATA_FRAG's sizes: one datagram claiming a 32 MB
// sample and carrying 64 bytes killed io_bridge with SIGSEGV (the class Fast DDS fixed
// later, CVE-2026-22590, not in Debian's 2.9.1); and a 56-byte eProsima statistics
// submessage (0x80) anywhere but last, on which Debian's Fast DDS (statistics and
// assertions built in) aborts the process.
//
// Sent datagrams: none while the guard is muted. A participant mutes its guard before it
// is deleted, so it leaves the domain without a departure message (peers drop it at the
// lease), whatever the peers run.
//
// ClassifyDatagram is a pure parser: it never reads past `size` and never throws.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace harrier::services {

// The largest sample a Harrier peer sends, discovery data with DDS Security's tokens
// included, is a few kB; a fragmented one claiming more than this is refused.
constexpr uint32_t kMaxSampleBytes = 1u << 20;

enum class DatagramVerdict {
  kPass,
  kParticipantDispose,  // dropped
  kServerDeparture,     // a departure under a discovery server's prefix: passed only from
                        // a configured server's address
  kMalformed,           // dropped
  kNotRtps,             // not an RTPS message (left to Fast DDS, which ignores it)
};
const char* ToString(DatagramVerdict verdict);

/// The verdict on one received datagram; *why (when given) says what was found.
DatagramVerdict ClassifyDatagram(const uint8_t* data, std::size_t size, const char** why = nullptr);

/// A participant's guard: shared by its transports and the participant that mutes it.
struct GuardState {
  std::atomic<bool> muted{false};
  std::atomic<uint64_t> disposes_dropped{0};
  std::atomic<uint64_t> malformed_dropped{0};
  std::atomic<uint64_t> sends_muted{0};
  // The addresses (Fast DDS Locator_t::address) of the participant's discovery servers,
  // set before the participant is created and read-only after.
  std::vector<std::array<uint8_t, 16>> server_addresses;
};

}  // namespace harrier::services
