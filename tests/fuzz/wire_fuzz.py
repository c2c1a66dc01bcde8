#!/usr/bin/env python3
"""Fuzzes the wire of a running stack: real RTPS traffic, mutated, sent back at it.

    wire_fuzz.py PCAP COUNT [--rate N] [--seed S] [--stats FILE]
    wire_fuzz.py PCAP COUNT --attack departure --name NAME   forged departures of NAME
    wire_fuzz.py PCAP COUNT --attack fragment                malformed fragments
    wire_fuzz.py PCAP COUNT --attack sequence --name NAME    NAME's samples numbered 2^40
    wire_fuzz.py PCAP COUNT --attack rewrite --name NAME     NAME's announcement, lease 0

PCAP holds traffic captured from the stack (tcpdump -i any -w PCAP udp). Every UDP payload
that is an RTPS message becomes a seed; COUNT datagrams are made from the seeds by the
mutations below and sent, at most RATE a second, to the unicast ports the seeds were sent
to, on 127.0.0.1 (loopback only: no traffic leaves the machine).

Mutations: a submessage's length (0, shorter, longer, huge), its flags, a DATA turned into a
DATA_FRAG claiming a sample far larger than it carries, fragment numbers and sizes (0,
past the sample), the GUID prefix (another participant's, random), an inline QoS status
info that says disposed (a forged departure), octetsToInlineQos and parameter lengths past
the end, bytes flipped, the datagram cut or padded, submessages repeated. The run is seeded:
the same seed sends the same datagrams.

The attacks need no credential, only UDP to the participants' ports: `departure` sends the
participant departure (an SPDP DATA whose status info says disposed and unregistered) of the
participant named NAME, as if from it, to every port; `fragment` sends, in turn, a DATA_FRAG
to the discovery readers that claims a 32 MB sample and carries 64 bytes, and one whose
inline QoS offset lies inside its fixed fields; `sequence` resends the
captured samples of NAME's own writers, as if from it, numbered 2^40, and their HEARTBEATs
saying the first sample is 2^40, to every port (a best-effort reader ignores every sample
numbered below the last it delivered, a reliable one every sample below a HEARTBEAT's first);
`rewrite` sends NAME's own announcement with its lease set to 0, as its next one and under
a stranger's prefix, to every port.
"""

import argparse
import json
import random
import socket
import struct
import sys
import time

SPDP_WRITER = b"\x00\x01\x00\xc2"


def read_pcap(path):
    """(destination port, UDP payload) of every UDP datagram in a pcap (Linux cooked or
    Ethernet), IPv4 only."""
    data = open(path, "rb").read()
    if len(data) < 24:
        return []
    magic = struct.unpack("<I", data[:4])[0]
    endian = "<" if magic in (0xA1B2C3D4, 0xA1B23C4D) else ">"
    linktype = struct.unpack(endian + "I", data[20:24])[0]
    offset = 24
    out = []
    fragments = {}
    while offset + 16 <= len(data):
        _, _, incl, _ = struct.unpack(endian + "IIII", data[offset:offset + 16])
        frame = data[offset + 16:offset + 16 + incl]
        offset += 16 + incl
        if linktype == 113:  # Linux cooked (SLL)
            if len(frame) < 16 or struct.unpack(">H", frame[14:16])[0] != 0x0800:
                continue
            ip = frame[16:]
        elif linktype == 276:  # Linux cooked v2 (SLL2)
            if len(frame) < 20 or struct.unpack(">H", frame[0:2])[0] != 0x0800:
                continue
            ip = frame[20:]
        elif linktype == 1:  # Ethernet
            if len(frame) < 14 or struct.unpack(">H", frame[12:14])[0] != 0x0800:
                continue
            ip = frame[14:]
        else:
            continue
        if len(ip) < 20 or ip[9] != 17:
            continue
        ihl = (ip[0] & 0x0F) * 4
        total = struct.unpack(">H", ip[2:4])[0]
        flags_offset = struct.unpack(">H", ip[6:8])[0]
        more, frag_at = flags_offset & 0x2000, (flags_offset & 0x1FFF) * 8
        if more or frag_at:  # an IP fragment: reassembled once its last part is in
            key = (ip[12:20], ip[4:6])
            parts = fragments.setdefault(key, {})
            parts[frag_at] = ip[ihl:total]
            if more:
                continue
            whole, at = b"", 0
            while at in parts:
                whole += parts[at]
                at += len(parts[at])
            del fragments[key]
            if at != frag_at + len(ip[ihl:total]):
                continue  # a part is missing
            udp = whole
        else:
            udp = ip[ihl:total]
        if len(udp) < 8:
            continue
        port = struct.unpack(">H", udp[2:4])[0]
        dst = ip[16:20]
        if dst[0] >= 224:  # multicast: sent on to the unicast ports instead
            port = None
        out.append((port, udp[8:]))
    return out


def submessages(msg):
    """(offset, id, flags, length) of each submessage of an RTPS message."""
    pos, out = 20, []
    while pos + 4 <= len(msg):
        sid, flags = msg[pos], msg[pos + 1]
        le = "<" if flags & 1 else ">"
        length = struct.unpack(le + "H", msg[pos + 2:pos + 4])[0]
        out.append((pos, sid, flags, length))
        if length == 0 and sid not in (0x01, 0x09):
            break
        pos += 4 + length
    return out


def set16(msg, at, value, le):
    msg[at:at + 2] = struct.pack(("<" if le else ">") + "H", value & 0xFFFF)


def mutate(seed, rng, prefixes):
    msg = bytearray(seed)
    subs = submessages(msg)
    kind = rng.randrange(11)
    if subs:
        pos, sid, flags, length = rng.choice(subs)
        le = bool(flags & 1)
    if kind == 0 and subs:  # the submessage's length
        set16(msg, pos + 2, rng.choice([0, 1, length // 2, length + 4, length + 1000, 0xFFFF]), le)
    elif kind == 1 and subs:  # its flags
        msg[pos + 1] = rng.randrange(256)
    elif kind == 2 and subs:  # a DATA claiming to be a huge fragmented sample
        datas = [s for s in subs if s[1] == 0x15 and s[3] >= 20]
        if datas:
            pos, _, flags, length = rng.choice(datas)
            le = bool(flags & 1)
            p = "<" if le else ">"
            body = msg[pos + 4:pos + 4 + length]
            frag = body[:20] + struct.pack(p + "IHHI", rng.choice([0, 1, 2, 1000]),
                                           rng.choice([0, 1, 5]), rng.choice([0, 1, 64, 1400]),
                                           rng.choice([32 << 20, 0xFFFFFFFF, 1 << 20, 65]))
            frag = bytearray(frag + body[20:])
            set16(frag, 2, 28, le)  # octetsToInlineQos of a DATA_FRAG
            sub = bytes([0x16, flags & ~0x0E & 0xFF]) + struct.pack(p + "H", len(frag)) + bytes(frag)
            msg = msg[:pos] + sub + msg[pos + 4 + length:]
    elif kind == 3 and subs:  # fragment numbers and sizes of a DATA_FRAG, or any 4 bytes
        at = pos + 4 + rng.randrange(max(1, min(length, 32)))
        msg[at:at + 4] = struct.pack("<I", rng.choice([0, 1, 0xFFFF, 0xFFFFFFFF, rng.getrandbits(32)]))
    elif kind == 4:  # another participant's GUID prefix, or a random one
        msg[8:20] = rng.choice(prefixes) if prefixes and rng.random() < 0.7 else rng.randbytes(12)
    elif kind == 5 and subs:  # a forged departure: an SPDP DATA that says disposed
        for pos, sid, flags, length in subs:
            if sid == 0x15 and length >= 20:
                le = bool(flags & 1)
                p = "<" if le else ">"
                msg[pos + 4 + 8:pos + 4 + 12] = SPDP_WRITER
                qos = struct.pack(p + "HH", 0x71, 4) + b"\x00\x00\x00\x03" + struct.pack(p + "HH", 1, 0)
                body_start = pos + 4 + 20
                msg = msg[:body_start] + qos + msg[body_start:]
                msg[pos + 1] = (flags | 0x02 | 0x08) & ~0x04
                set16(msg, pos + 2, length + len(qos), le)
                break
    elif kind == 6 and subs:  # octetsToInlineQos or a parameter length past the end
        at = pos + 4 + rng.choice([2, 20, 22, 26])
        if at + 2 <= len(msg):
            set16(msg, at, rng.choice([0xFFFF, 0x8000, length + 8]), le)
    elif kind == 7:  # bytes flipped
        for _ in range(rng.randrange(1, 8)):
            i = rng.randrange(len(msg))
            msg[i] ^= 1 << rng.randrange(8)
    elif kind == 8:  # cut
        msg = msg[:rng.randrange(max(1, len(msg)))]
    elif kind == 9:  # padded with junk
        msg += rng.randbytes(rng.randrange(1, 64))
    elif subs:  # a submessage repeated
        pos, sid, flags, length = rng.choice(subs)
        msg += msg[pos:pos + 4 + length] * rng.randrange(1, 4)
    return bytes(msg)


PID_ENTITY_NAME = 0x0062


def participant_names(captured):
    """GUID prefix -> participant name, from the SPDP announcements (plain DDS only)."""
    names = {}
    for _, p in captured:
        for pos, sid, flags, length in submessages(bytearray(p)):
            if sid != 0x15 or length < 24 or p[pos + 12:pos + 16] != SPDP_WRITER or not flags & 0x04:
                continue
            le = "<" if flags & 1 else ">"
            body = p[pos + 4:pos + 4 + length]
            q = 4 + struct.unpack(le + "H", body[2:4])[0]
            if flags & 0x02:  # skip the inline QoS
                while q + 4 <= len(body):
                    pid, plen = struct.unpack(le + "HH", body[q:q + 4])
                    q += 4 + plen
                    if pid == 1:
                        break
            q += 4  # the payload's encapsulation header
            while q + 4 <= len(body):
                pid, plen = struct.unpack("<HH", body[q:q + 4])
                if pid == 1:
                    break
                if pid == PID_ENTITY_NAME and plen >= 4:
                    n = struct.unpack("<I", body[q + 4:q + 8])[0]
                    names[bytes(p[8:20])] = body[q + 8:q + 8 + n].rstrip(b"\0").decode(errors="replace")
                q += 4 + plen
    return names


def forged_departure(prefix):
    """The SPDP departure of the participant with GUID prefix `prefix`, as it sends one."""
    head = b"RTPS" + bytes([2, 3, 1, 15]) + prefix
    ts = bytes([0x09, 0x01]) + struct.pack("<H", 8) + struct.pack("<iI", int(time.time()), 0)
    qos = (struct.pack("<HH", 0x70, 16) + prefix + b"\x00\x00\x01\xc1" +
           struct.pack("<HH", 0x71, 4) + b"\x00\x00\x00\x03" + struct.pack("<HH", 1, 0))
    # the serialized key: PL_CDR_LE, PID_PARTICIPANT_GUID, the sentinel (Fast DDS refuses
    # a key flag without one)
    key = b"\x00\x03\x00\x00" + struct.pack("<HH", 0x50, 16) + prefix + b"\x00\x00\x01\xc1" + b"\x01\x00\x00\x00"
    body = (struct.pack("<HH", 0, 16) + b"\x00\x01\x00\xc7" + SPDP_WRITER + struct.pack("<iI", 0, 99) + qos +
            key)
    return head + ts + bytes([0x15, 0x01 | 0x02 | 0x08]) + struct.pack("<H", len(body)) + body


def malformed_fragments(prefix):
    """Two DATA_FRAGs: one to the discovery readers claiming a 32 MB sample and carrying
    64 bytes; one to any reader with an inline QoS (a sentinel) and octetsToInlineQos 0,
    which Fast DDS 2.9.1 sizes 28 bytes past the datagram and then frees a pointer into its
    receive buffer."""
    head = b"RTPS" + bytes([2, 3, 1, 15]) + prefix
    body = (struct.pack("<HH", 0, 28) + b"\x00\x01\x00\xc7" + SPDP_WRITER + struct.pack("<iI", 0, 7) +
            struct.pack("<IHHI", 1, 1, 64, 32 << 20) + b"\x41" * 64)
    huge = head + bytes([0x16, 0x01]) + struct.pack("<H", len(body)) + body
    body = (struct.pack("<HH", 0, 0) + b"\x00\x00\x00\x00" + b"\x00\x00\x01\x03" + struct.pack("<iI", 0, 1) +
            struct.pack("<IHHI", 1, 1, 4, 4) + b"\x01\x00\x00\x00" + b"\xde\xad\xbe\xef")
    bad_free = head + bytes([0x16, 0x01 | 0x02]) + struct.pack("<H", len(body)) + body
    return [huge, bad_free]


def renumbered(captured, prefix):
    """The captured datagrams from `prefix` that carry samples of its user writers (entity
    kind 0x02 or 0x03), every DATA renumbered 2^40, and a HEARTBEAT of each such writer."""
    samples = []
    for _, p in captured:
        if bytes(p[8:20]) != prefix:
            continue
        msg, hit = bytearray(p), False
        for pos, sid, flags, length in submessages(msg):
            if sid == 0x15 and length >= 20 and msg[pos + 4 + 11] in (0x02, 0x03):
                le = "<" if flags & 1 else ">"
                msg[pos + 4 + 12:pos + 4 + 20] = struct.pack(le + "iI", 1 << 8, 0)
                hit = True
        if hit:
            samples.append(bytes(msg))
    # First, a HEARTBEAT of each of those writers to every reader saying its first sample
    # is 2^40: a reliable reader takes every sample below as lost.
    out = []
    writers = sorted({bytes(p[pos + 12:pos + 16]) for _, p in captured if bytes(p[8:20]) == prefix
                      for pos, sid, _, length in submessages(bytearray(p))
                      if sid == 0x15 and length >= 20 and p[pos + 15] in (0x02, 0x03)})
    for k, writer in enumerate(writers):
        body = b"\x00\x00\x00\x00" + writer + struct.pack("<iIiII", 1 << 8, 0, 1 << 8, 0, 0x40000000 + k)
        out.append(b"RTPS" + bytes([2, 3, 1, 15]) + prefix + bytes([0x07, 0x01]) +
                   struct.pack("<H", len(body)) + body)
    return out + samples


def rewritten_announcements(captured, prefix, rng):
    """NAME's own announcement with its lease set to 0, renumbered 2, under its prefix; and
    the same under a random prefix, numbered 1 (Fast DDS takes either as NAME's update and
    drops NAME at once)."""
    for _, p in captured:
        if bytes(p[8:20]) != prefix:
            continue
        msg = bytearray(p)
        for pos, sid, flags, length in submessages(msg):
            if sid != 0x15 or length < 24 or msg[pos + 12:pos + 16] != SPDP_WRITER or not flags & 0x04:
                continue
            le = "<" if flags & 1 else ">"
            body = pos + 4
            q = body + 4 + struct.unpack(le + "H", msg[body + 2:body + 4])[0]
            if flags & 0x02:  # skip the inline QoS
                while q + 4 <= len(msg):
                    pid, plen = struct.unpack(le + "HH", msg[q:q + 4])
                    q += 4 + plen
                    if pid == 1:
                        break
            q += 4  # the payload's encapsulation (PL_CDR_LE)
            while q + 4 <= len(msg):
                pid, plen = struct.unpack("<HH", msg[q:q + 4])
                if pid == 1:
                    break
                if pid == 0x0002 and plen == 8:  # PID_PARTICIPANT_LEASE_DURATION
                    msg[q + 4:q + 12] = bytes(8)
                    own = bytearray(msg)
                    own[body + 12:body + 20] = struct.pack(le + "iI", 0, 2)
                    other = bytearray(msg)
                    other[8:20] = rng.randbytes(12)
                    return [bytes(own), bytes(other)]
                q += 4 + ((plen + 3) & ~3)
    return []


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pcap")
    ap.add_argument("count", type=int)
    ap.add_argument("--rate", type=float, default=5000.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--stats", default="")
    ap.add_argument("--domain", type=int, help="only the traffic to this DDS domain's ports")
    ap.add_argument("--attack", choices=["departure", "fragment", "sequence", "rewrite"])
    ap.add_argument("--name", default="tracker", help="--attack departure, sequence or rewrite: whose")
    a = ap.parse_args()
    captured = [(port, p) for port, p in read_pcap(a.pcap) if p[:4] == b"RTPS" and len(p) >= 20]
    if a.domain is not None:  # RTPS 9.6.1.1: a domain's ports are 7400 + 250 d and up
        lo = 7400 + 250 * a.domain
        captured = [(port, p) for port, p in captured if port is None or lo <= port < lo + 250]
    ports = sorted({port for port, _ in captured if port is not None})
    if not captured or not ports:
        sys.exit(f"wire_fuzz: no RTPS datagram to a unicast port in {a.pcap}")
    prefixes = sorted({bytes(p[8:20]) for _, p in captured})
    rng = random.Random(a.seed)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent, errors, start = 0, 0, time.monotonic()
    attack = None
    if a.attack in ("departure", "sequence", "rewrite"):
        names = participant_names(captured)
        victim = [prefix for prefix, name in names.items() if name == a.name]
        if not victim:
            sys.exit(f"wire_fuzz: no participant named {a.name} in {a.pcap} (seen: {sorted(names.values())})")
        attack = {"departure": lambda: [forged_departure(victim[0])],
                  "sequence": lambda: renumbered(captured, victim[0]),
                  "rewrite": lambda: rewritten_announcements(captured, victim[0], rng)}[a.attack]()
        if not attack:
            sys.exit(f"wire_fuzz: no sample of {a.name}'s writers in {a.pcap}")
    elif a.attack == "fragment":
        attack = malformed_fragments(rng.randbytes(12))
    for i in range(a.count):
        port, seed = rng.choice(captured)
        if port is None:
            port = rng.choice(ports)
        # every forged datagram to every port in turn
        datagram = attack[(i // len(ports)) % len(attack)] if attack is not None else mutate(seed, rng, prefixes)
        if attack is not None:
            port = ports[i % len(ports)]
        try:
            sock.sendto(datagram, ("127.0.0.1", port))
            sent += 1
        except OSError:
            errors += 1
        due = start + (i + 1) / a.rate
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    stats = {"seeds": len(captured), "ports": ports, "participants": len(prefixes), "sent": sent,
             "send_errors": errors, "seconds": round(time.monotonic() - start, 2)}
    print(f"wire_fuzz: {sent} mutated datagrams from {len(captured)} captured ones, to {len(ports)} "
          f"ports of {len(prefixes)} participants, in {stats['seconds']} s ({errors} send errors)")
    if a.stats:
        json.dump(stats, open(a.stats, "w"))


if __name__ == "__main__":
    main()
