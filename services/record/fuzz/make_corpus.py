#!/usr/bin/env python3
"""Writes the seed corpus of the MCAP reader fuzzer into tests/data/mcap_corpus/:
a small valid recording, the bad-input cases, and files with CRCs
(computed here with Python's zlib, independently of the C++ writer)."""
import os
import struct
import sys
import zlib

MAGIC = b"\x89MCAP0\r\n"


def s(text):
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def rec(op, content):
    return struct.pack("<BQ", op, len(content)) + content


def header():
    return rec(0x01, s("") + s("make_corpus"))


def schema(sid=1):
    return rec(0x03, struct.pack("<H", sid) + s("t::P") + s("omgidl") + s("module t { struct P { double x; }; };"))


def channel(cid=1, sid=1):
    meta = s("reliability") + s("RELIABLE")
    return rec(0x04, struct.pack("<HH", cid, sid) + s("t/p") + s("cdr") + struct.pack("<I", len(meta)) + meta)


def message(i, cid=1):
    data = b"\x00\x01\x00\x00" + struct.pack("<d", float(i))
    return rec(0x05, struct.pack("<HIQQ", cid, i, 1000 + i, 900 + i) + data)


def tail():
    return rec(0x0F, struct.pack("<I", 0)) + rec(0x02, struct.pack("<QQI", 0, 0, 0)) + MAGIC


def statistics(messages, start, end):
    counts = struct.pack("<HQ", 1, messages)
    return rec(0x0B, struct.pack("<QHIIIIQQ", messages, 1, 1, 0, 0, 1, start, end) + struct.pack("<I", len(counts)) + counts)


def crc_tail(data_section, summary):
    """DataEnd with the CRC of data_section (every byte before it), the summary records,
    the Footer with the CRC of the summary and its own first fields, magic."""
    data_end = rec(0x0F, struct.pack("<I", zlib.crc32(data_section)))
    footer_head = struct.pack("<BQQQ", 0x02, 20, len(data_section) + len(data_end), 0)
    return data_end + summary + footer_head + struct.pack("<I", zlib.crc32(summary + footer_head)) + MAGIC


def crc_cases():
    """A file with every CRC set (a chunk's too), and the same with a flipped byte in a
    message payload (data section CRC) and in the Statistics record (summary CRC)."""
    inner = schema() + channel() + message(1)
    chunk = rec(0x06, struct.pack("<QQQI", 1001, 1001, len(inner), zlib.crc32(inner)) + s("") + struct.pack("<Q", len(inner)) + inner)
    data = MAGIC + header() + chunk + message(2) + message(3)
    summary = schema() + channel() + statistics(3, 1001, 1003)
    valid = data + crc_tail(data, summary)
    payload_at = len(data) - 1  # last byte of message 3's payload
    stats_at = len(data) + 9 + 4 + len(schema()) + len(channel()) + 9 + 8  # schema_count
    return {
        "crc_valid.mcap": valid,
        "data_crc_mismatch.mcap": flip(valid, payload_at),
        "summary_crc_mismatch.mcap": flip(valid, stats_at),
    }


def flip(data, at):
    return data[:at] + bytes([data[at] ^ 0x01]) + data[at + 1:]


def main(out_dir):
    body = header() + schema() + channel() + b"".join(message(i) for i in range(1, 4))
    valid = MAGIC + body + tail()
    inner = schema() + channel() + message(1)
    chunk = rec(0x06, struct.pack("<QQQI", 1001, 1001, len(inner), 0) + s("") + struct.pack("<Q", len(inner)) + inner)
    cases = {
        "valid.mcap": valid,
        "empty.mcap": b"",
        "truncated_mid_record.mcap": valid[: len(MAGIC) + len(body) - 5],
        "no_footer.mcap": MAGIC + body,
        "wrong_magic.mcap": b"\x89MCAP1\r\n" + body + tail(),
        "unknown_opcode.mcap": MAGIC + header() + schema() + channel() + rec(0x42, b"abc") + message(1) + tail(),
        "missing_schema.mcap": MAGIC + header() + channel(1, 7) + message(1) + tail(),
        "corrupt_length.mcap": MAGIC + header() + schema() + struct.pack("<BQ", 0x04, 1 << 62) + b"xx",
        "zero_opcode.mcap": MAGIC + header() + rec(0x00, b"") + tail(),
        "chunked.mcap": MAGIC + header() + chunk + tail(),
        "compressed_chunk.mcap": MAGIC + header() + rec(0x06, struct.pack("<QQQI", 0, 0, 4, 0) + s("zstd") + struct.pack("<Q", 4) + b"abcd") + tail(),
        "bad_string_length.mcap": MAGIC + header() + rec(0x03, struct.pack("<H", 1) + struct.pack("<I", 1000) + b"t") + tail(),
        **crc_cases(),
    }
    os.makedirs(out_dir, exist_ok=True)
    for name, data in cases.items():
        with open(os.path.join(out_dir, name), "wb") as f:
            f.write(data)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "../../../tests/data/mcap_corpus"))
