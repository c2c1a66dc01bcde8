#pragma once
// What every Harrier participant lets through, in front of Fast DDS 2.9.1's receive path
// (RTPS 2.3, sec. 8.3 and 9.4), and what it never sends.
//
// Received datagrams: a datagram carrying an SPDP participant dispose (a DATA from the
// SPDP builtin participant writer, ENTITYID 00.01.00.c2, whose inline QoS status info says
// disposed or unregistered, or that carries no data) is dropped and counted. A departed
// peer is then dropped at its lease (1 s), as a killed one always is. Departures a Fast DDS
// discovery server relays (its GUID prefix 44.53.<id>.5f.45.50.52.4f.53.49.4d.41 in the
// header) pass: with servers, they are how a client learns that a peer went.
// Why: Fast DDS 2.9.1 aborts a process that handles a departure while the peer's lease
// timer fires (PDP::remove_remote_participant; docs/design.md, "Shutdown, rejoins and the
// RTPS guard"), and a forged dispose, one datagram from anyone on the network, unmatches a
// peer for good.
//
// Sent datagrams: none while the guard is muted. A participant mutes its guard before it
// is deleted, so it leaves the domain without a departure message (peers drop it at the
// lease), whatever the peers run.
//
// ClassifyDatagram is a pure parser: it never reads past `size` and never throws.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace harrier::services {

enum class DatagramVerdict {
  kPass,
  kParticipantDispose,  // dropped
  kNotRtps,             // not an RTPS message (left to Fast DDS, which ignores it)
};

DatagramVerdict ClassifyDatagram(const uint8_t* data, std::size_t size);

/// A participant's guard: shared by its transports (one per locator kind) and the
/// participant that mutes it.
struct GuardState {
  std::atomic<bool> muted{false};
  std::atomic<uint64_t> disposes_dropped{0};
  std::atomic<uint64_t> sends_muted{0};
};

}  // namespace harrier::services
