// harrier_mcap: round trip, the killed-writer prefix, and every kind of bad input
// (truncation at every byte, wrong magic, unknown opcode, missing schema, corrupt
// lengths, bytes that fail a CRC): the reader returns a valid prefix and an error with
// its offset, never more.
#include <dirent.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "harrier/record/mcap.hpp"

namespace harrier::record::mcap {
namespace {

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/harrier_mcap_" + name + ".mcap";
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Schema TestSchema() { return {1, "test::Point", "omgidl", "module test { struct Point { double x; }; };"}; }
Channel TestChannel() {
  Channel ch;
  ch.id = 3;
  ch.schema_id = 1;
  ch.topic = "test/point";
  ch.message_encoding = "cdr";
  ch.metadata = {{"reliability", "RELIABLE"}, {"durability", "VOLATILE"}};
  return ch;
}
std::vector<Message> TestMessages(int n) {
  std::vector<Message> out;
  for (int i = 0; i < n; ++i) {
    Message m;
    m.channel_id = 3;
    m.sequence = static_cast<uint32_t>(i + 1);
    m.log_time_ns = 1000000000ULL + static_cast<uint64_t>(i) * 5000000ULL;
    m.publish_time_ns = m.log_time_ns - 100000;
    m.data = std::string("\x00\x01\x00\x00", 4) + std::string(8, static_cast<char>(i));
    out.push_back(m);
  }
  return out;
}

// Writes a small complete file and returns its bytes.
std::string WriteTestFile(const std::string& name, int n, bool close = true) {
  const std::string path = TempPath(name);
  Writer w;
  w.Open(path);
  EXPECT_TRUE(w.AddSchema(TestSchema()));
  EXPECT_TRUE(w.AddChannel(TestChannel()));
  for (const Message& m : TestMessages(n)) EXPECT_TRUE(w.WriteMessage(m));
  if (close) {
    EXPECT_TRUE(w.Close());
  } else {
    EXPECT_TRUE(w.Flush());
    const std::string bytes = ReadFile(path);  // as a killed writer leaves it
    return bytes;
  }
  return ReadFile(path);
}

struct ReadResult {
  std::vector<Message> messages;
  Reader::Status status = Reader::Status::kEnd;
  ReadError error;
  std::vector<ReadError> warnings;
  bool complete = false;
  bool data_section_corrupt = false;
  std::size_t valid_bytes = 0;
};

ReadResult ReadAll(const std::string& bytes) {
  Reader r;
  r.OpenBuffer(bytes);
  ReadResult out;
  Message m;
  // Every record is at least 9 bytes, so a terminating reader needs fewer calls than this.
  for (std::size_t calls = 0; calls < bytes.size() + 2; ++calls) {
    out.status = r.Next(&m);
    if (out.status != Reader::Status::kMessage) break;
    out.messages.push_back(m);
  }
  out.error = r.error();
  out.warnings = r.warnings();
  out.complete = r.complete();
  out.data_section_corrupt = r.data_section_corrupt();
  out.valid_bytes = r.valid_bytes();
  return out;
}

void ExpectPrefix(const std::vector<Message>& got, const std::vector<Message>& all) {
  ASSERT_LE(got.size(), all.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].sequence, all[i].sequence);
    EXPECT_EQ(got[i].log_time_ns, all[i].log_time_ns);
    EXPECT_EQ(got[i].publish_time_ns, all[i].publish_time_ns);
    EXPECT_EQ(got[i].data, all[i].data);
  }
}

TEST(McapTest, RoundTripKeepsSchemasChannelsAndMessages) {
  // Given a file written and closed cleanly
  const std::string bytes = WriteTestFile("roundtrip", 10);
  // When it is read back
  Reader r;
  r.OpenBuffer(bytes);
  std::vector<Message> got;
  Message m;
  Reader::Status s;
  while ((s = r.Next(&m)) == Reader::Status::kMessage) got.push_back(m);
  // Then everything is there and the file is complete
  EXPECT_EQ(s, Reader::Status::kEnd) << r.error().what;
  EXPECT_TRUE(r.complete());
  EXPECT_TRUE(r.warnings().empty());
  ASSERT_EQ(got.size(), 10u);
  ExpectPrefix(got, TestMessages(10));
  ASSERT_EQ(r.schemas().count(1), 1u);
  EXPECT_EQ(r.schemas().at(1).data, TestSchema().data);
  EXPECT_EQ(r.schemas().at(1).encoding, "omgidl");
  ASSERT_EQ(r.channels().count(3), 1u);
  EXPECT_EQ(r.channels().at(3).metadata, TestChannel().metadata);
  EXPECT_EQ(r.channels().at(3).message_encoding, "cdr");
  EXPECT_EQ(bytes.substr(0, kMagicSize), std::string(kMagic, kMagicSize));
  EXPECT_EQ(bytes.substr(bytes.size() - kMagicSize), std::string(kMagic, kMagicSize));
}

TEST(McapTest, SummarizeCountsPerChannel) {
  const std::string path = TempPath("summary");
  WriteTestFile("summary", 7);
  Reader r;
  ASSERT_TRUE(r.Open(path));
  const FileSummary s = Summarize(r);
  EXPECT_TRUE(s.complete);
  EXPECT_FALSE(s.error);
  EXPECT_EQ(s.messages, 7u);
  EXPECT_EQ(s.counts.at(3), 7u);
  EXPECT_EQ(s.start_ns, 1000000000ULL);
  EXPECT_EQ(s.end_ns, 1000000000ULL + 6 * 5000000ULL);
}

TEST(McapTest, KilledWriterLeavesReadablePrefix) {
  // Given a writer that flushed but never closed (killed)
  const std::string bytes = WriteTestFile("killed", 5, /*close=*/false);
  // When read
  const ReadResult r = ReadAll(bytes);
  // Then all flushed messages come back and the error says the footer is missing
  EXPECT_EQ(r.status, Reader::Status::kError);
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.messages.size(), 5u);
  EXPECT_EQ(r.error.offset, bytes.size());
  EXPECT_NE(r.error.what.find("without a Footer"), std::string::npos) << r.error.what;
}

TEST(McapTest, TruncationAtEveryByteGivesAPrefixAndAnOffset) {
  const std::string bytes = WriteTestFile("truncate", 6);
  const std::vector<Message> all = TestMessages(6);
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const ReadResult r = ReadAll(bytes.substr(0, n));
    ExpectPrefix(r.messages, all);
    if (r.status == Reader::Status::kEnd) {
      // Only the last 8 bytes (closing magic) may go missing with a clean footer read.
      EXPECT_GE(n, bytes.size() - kMagicSize) << n;
      EXPECT_FALSE(r.warnings.empty());
      continue;
    }
    EXPECT_EQ(r.status, Reader::Status::kError) << n;
    EXPECT_LE(r.error.offset, n) << n;
    EXPECT_FALSE(r.error.what.empty());
  }
}

TEST(McapTest, WrongMagicIsRefusedAtOffsetZero) {
  std::string bytes = WriteTestFile("magic", 2);
  bytes[1] = 'X';
  const ReadResult r = ReadAll(bytes);
  EXPECT_EQ(r.status, Reader::Status::kError);
  EXPECT_EQ(r.error.offset, 0u);
  EXPECT_NE(r.error.what.find("wrong magic"), std::string::npos);
  EXPECT_TRUE(r.messages.empty());
  EXPECT_EQ(ReadAll("").error.offset, 0u);
  EXPECT_EQ(ReadAll("\x89MC").status, Reader::Status::kError);
}

// Splits a clean file at the start of its `index`-th record (0 = Header).
std::size_t RecordOffset(const std::string& bytes, int index) {
  std::size_t pos = kMagicSize;
  for (int i = 0; i < index; ++i) {
    uint64_t len = 0;
    for (int b = 0; b < 8; ++b) len |= static_cast<uint64_t>(static_cast<uint8_t>(bytes[pos + 1 + b])) << (8 * b);
    pos += 9 + len;
  }
  return pos;
}

uint64_t GetInt(const std::string& bytes, std::size_t at, int size) {
  uint64_t v = 0;
  for (int b = 0; b < size; ++b)
    v |= static_cast<uint64_t>(static_cast<uint8_t>(bytes[at + b])) << (8 * b);
  return v;
}
uint64_t GetU64(const std::string& bytes, std::size_t at) { return GetInt(bytes, at, 8); }

void PutU32At(std::string* bytes, std::size_t at, uint32_t v) {
  for (int b = 0; b < 4; ++b) (*bytes)[at + b] = static_cast<char>(v >> (8 * b));
}

// Offset of the first record with `opcode` after the magic (npos if none).
std::size_t FindRecord(const std::string& bytes, uint8_t opcode) {
  std::size_t pos = kMagicSize;
  while (pos + 9 <= bytes.size()) {
    if (static_cast<uint8_t>(bytes[pos]) == opcode) return pos;
    pos += 9 + GetU64(bytes, pos + 1);
  }
  return std::string::npos;
}

// The Footer of a clean file: the last 20 + 9 bytes before the closing magic.
std::size_t FooterOffset(const std::string& bytes) { return bytes.size() - kMagicSize - 29; }

// As a writer that computes no CRC leaves them: 0 in DataEnd and Footer. For files edited
// by hand, whose CRCs and summary offsets no longer hold.
void ClearCrcs(std::string* bytes) {
  PutU32At(bytes, FindRecord(*bytes, kOpDataEnd) + 9, 0);
  PutU32At(bytes, FooterOffset(*bytes) + 9 + 16, 0);
}

TEST(McapTest, Crc32IsTheStandardCrc) {
  // The CRC-32 check value, in one call and appended in two.
  EXPECT_EQ(Crc32(0, "123456789", 9), 0xCBF43926u);
  EXPECT_EQ(Crc32(Crc32(0, "1234", 4), "56789", 5), 0xCBF43926u);
  EXPECT_EQ(Crc32(0, "", 0), 0u);
}

TEST(McapTest, WriterSetsDataSectionAndSummaryCrcs) {
  const std::string bytes = WriteTestFile("crcs", 3);
  const std::size_t data_end_at = FindRecord(bytes, kOpDataEnd);
  ASSERT_EQ(data_end_at, RecordOffset(bytes, 6));  // Header, Schema, Channel, 3 messages
  EXPECT_EQ(GetInt(bytes, data_end_at + 9, 4), Crc32(0, bytes.data(), data_end_at));
  const std::size_t footer_at = FooterOffset(bytes);
  ASSERT_EQ(static_cast<uint8_t>(bytes[footer_at]), kOpFooter);
  const uint64_t summary_start = GetU64(bytes, footer_at + 9);
  EXPECT_EQ(summary_start, data_end_at + 9 + 4);
  EXPECT_EQ(GetInt(bytes, footer_at + 25, 4),
            Crc32(0, bytes.data() + summary_start, footer_at + 25 - summary_start));
}

TEST(McapTest, FlippedPayloadByteIsADataSectionCrcMismatch) {
  // Given a clean file with one bit flipped in the payload of its second message
  std::string bytes = WriteTestFile("datacrc", 4);
  const std::size_t message_at = RecordOffset(bytes, 4);
  const std::size_t flipped_at = message_at + 9 + 22 + 5;  // past the message's fixed fields
  bytes[flipped_at] ^= 0x10;
  const std::size_t data_end_at = FindRecord(bytes, kOpDataEnd);
  // When read: every message still parses, but the DataEnd's CRC does not match
  const ReadResult r = ReadAll(bytes);
  // Then the section [0, DataEnd) is reported damaged, holding the flipped byte, and the
  // messages already returned are flagged unverified
  EXPECT_EQ(r.status, Reader::Status::kError);
  ASSERT_EQ(r.messages.size(), 4u);
  EXPECT_NE(r.messages[1].data, TestMessages(4)[1].data);
  EXPECT_EQ(r.error.offset, 0u);
  EXPECT_LT(flipped_at, data_end_at);
  EXPECT_NE(r.error.what.find("data section CRC mismatch"), std::string::npos) << r.error.what;
  EXPECT_NE(r.error.what.find("over bytes [0, " + std::to_string(data_end_at) + ")"),
            std::string::npos)
      << r.error.what;
  EXPECT_TRUE(r.data_section_corrupt);
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.valid_bytes, 0u);
  // And Summarize (harrier_bag info) says so too
  Reader again;
  again.OpenBuffer(bytes);
  const FileSummary summary = Summarize(again);
  EXPECT_TRUE(summary.error);
  EXPECT_TRUE(summary.data_section_corrupt);
  EXPECT_FALSE(summary.complete);
}

TEST(McapTest, FlippedSummaryByteIsASummaryCrcMismatch) {
  // Given a clean file with one bit flipped in its Statistics record (the summary section),
  // read from memory and from a file
  std::string bytes = WriteTestFile("summarycrc", 3);
  const std::size_t stats_at = FindRecord(bytes, kOpStatistics);
  ASSERT_NE(stats_at, std::string::npos);
  bytes[stats_at + 9 + 8] ^= 0x01;  // schema_count, which the reader does not use
  const std::string path = TempPath("summarycrc_flipped");
  std::ofstream(path, std::ios::binary) << bytes;
  const uint64_t summary_start = GetU64(bytes, FooterOffset(bytes) + 9);
  const std::string range = "over bytes [" + std::to_string(summary_start) + ", " +
                            std::to_string(FooterOffset(bytes) + 25) + ")";
  for (const bool from_file : {false, true}) {
    Reader r;
    if (from_file) {
      ASSERT_TRUE(r.Open(path));
    } else {
      r.OpenBuffer(bytes);
    }
    const FileSummary s = Summarize(r);
    // Then every message is there and verified (the data section CRC held), and the
    // summary section is reported damaged at its start
    EXPECT_EQ(s.messages, 3u) << from_file;
    EXPECT_TRUE(s.error) << from_file;
    EXPECT_FALSE(s.data_section_corrupt);
    EXPECT_FALSE(s.complete);
    EXPECT_EQ(s.error_detail.offset, summary_start);
    EXPECT_NE(s.error_detail.what.find("summary CRC mismatch"), std::string::npos)
        << s.error_detail.what;
    EXPECT_NE(s.error_detail.what.find(range), std::string::npos) << s.error_detail.what;
    EXPECT_EQ(r.valid_bytes(), summary_start);
  }
}

TEST(McapTest, ZeroCrcsAreNotChecked) {
  // Given a file whose CRCs are 0 (a writer that computes none), with a flipped payload
  // bit and a flipped summary bit that a CRC would catch
  std::string bytes = WriteTestFile("zerocrc", 3);
  ClearCrcs(&bytes);
  bytes[RecordOffset(bytes, 3) + 9 + 22] ^= 0x01;
  bytes[FindRecord(bytes, kOpStatistics) + 9 + 8] ^= 0x01;
  // When read: a clean end, no error, no warning
  const ReadResult r = ReadAll(bytes);
  EXPECT_EQ(r.status, Reader::Status::kEnd) << r.error.what;
  EXPECT_TRUE(r.complete);
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_EQ(r.messages.size(), 3u);
}

TEST(McapTest, UnknownOpcodeIsSkippedWithAWarning) {
  // Given an unknown record (opcode 0x42) between the 2nd and 3rd message
  std::string bytes = WriteTestFile("opcode", 4);
  const std::size_t at = RecordOffset(bytes, 5);  // Header, Schema, Channel, Msg, Msg
  const std::string unknown = std::string("\x42", 1) + std::string("\x03\0\0\0\0\0\0\0", 8) + "abc";
  bytes.insert(at, unknown);
  ClearCrcs(&bytes);
  // When read: all messages, one warning naming opcode and offset
  const ReadResult r = ReadAll(bytes);
  EXPECT_EQ(r.status, Reader::Status::kEnd) << r.error.what;
  EXPECT_EQ(r.messages.size(), 4u);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0].offset, at);
  EXPECT_NE(r.warnings[0].what.find("unknown opcode 0x42"), std::string::npos);
}

TEST(McapTest, MissingSchemaStopsAtTheChannel) {
  // Given a channel that names schema 9, which was never written
  const std::string path = TempPath("noschema");
  {
    Writer w;
    w.Open(path);
    ASSERT_TRUE(w.AddSchema(TestSchema()));
    ASSERT_TRUE(w.AddChannel(TestChannel()));
    for (const Message& m : TestMessages(2)) ASSERT_TRUE(w.WriteMessage(m));
    ASSERT_TRUE(w.Close());
  }
  std::string bytes = ReadFile(path);
  // Patch the channel's schema id (record 2: u8 op, u64 len, u16 id, u16 schema_id).
  const std::size_t channel_at = RecordOffset(bytes, 2);
  bytes[channel_at + 9 + 2] = 9;
  const ReadResult r = ReadAll(bytes);
  EXPECT_EQ(r.status, Reader::Status::kError);
  EXPECT_EQ(r.error.offset, channel_at);
  EXPECT_NE(r.error.what.find("missing schema"), std::string::npos) << r.error.what;
  EXPECT_TRUE(r.messages.empty());
}

TEST(McapTest, CorruptLengthIsATruncatedRecordWithItsOffset) {
  std::string bytes = WriteTestFile("length", 3);
  const std::size_t at = RecordOffset(bytes, 4);  // second message
  bytes[at + 8] = '\x7f';                          // top byte of its length
  const ReadResult r = ReadAll(bytes);
  EXPECT_EQ(r.status, Reader::Status::kError);
  EXPECT_EQ(r.error.offset, at);
  EXPECT_NE(r.error.what.find("truncated record"), std::string::npos) << r.error.what;
  EXPECT_EQ(r.messages.size(), 1u);
}

TEST(McapTest, MessageOnUnknownChannelIsAnError) {
  std::string bytes = WriteTestFile("channel", 2);
  const std::size_t at = RecordOffset(bytes, 3);
  bytes[at + 9] = 7;  // channel id of the first message
  const ReadResult r = ReadAll(bytes);
  EXPECT_EQ(r.status, Reader::Status::kError);
  EXPECT_EQ(r.error.offset, at);
  EXPECT_TRUE(r.messages.empty());
}

// A clean file of one message whose schema, channel and message are moved into an
// uncompressed chunk, with its uncompressed_crc set or 0; *records_at is where the chunk's
// records start in the file. The outer CRCs are cleared (the file was edited).
std::string ChunkedFile(const std::string& name, bool with_crc, std::size_t* records_at) {
  const std::string clean = WriteTestFile(name, 1);
  const std::size_t schema_at = RecordOffset(clean, 1);
  const std::size_t data_end_at = RecordOffset(clean, 4);
  const std::string inner = clean.substr(schema_at, data_end_at - schema_at);
  std::string chunk;
  auto u64 = [&chunk](uint64_t v) { for (int i = 0; i < 8; ++i) chunk.push_back(static_cast<char>(v >> (8 * i))); };
  u64(0); u64(0); u64(inner.size());
  const uint32_t crc = with_crc ? Crc32(0, inner.data(), inner.size()) : 0;
  for (int i = 0; i < 4; ++i) chunk.push_back(static_cast<char>(crc >> (8 * i)));
  chunk.append(std::string(4, '\0'));  // compression ""
  u64(inner.size());
  chunk.append(inner);
  std::string record = std::string("\x06", 1);
  for (int i = 0; i < 8; ++i) record.push_back(static_cast<char>(static_cast<uint64_t>(chunk.size()) >> (8 * i)));
  record += chunk;
  *records_at = schema_at + record.size() - inner.size();
  std::string bytes = clean.substr(0, schema_at) + record + clean.substr(data_end_at);
  ClearCrcs(&bytes);
  return bytes;
}

TEST(McapTest, UncompressedChunkIsRead) {
  // Given a hand-built file whose schema, channel and message sit in an uncompressed chunk,
  // with and without a CRC
  for (const bool with_crc : {false, true}) {
    std::size_t records_at = 0;
    const ReadResult r = ReadAll(ChunkedFile("chunksrc", with_crc, &records_at));
    EXPECT_EQ(r.status, Reader::Status::kEnd) << r.error.what;
    ASSERT_EQ(r.messages.size(), 1u);
    ExpectPrefix(r.messages, TestMessages(1));
  }
}

TEST(McapTest, ChunkCrcMismatchStopsBeforeTheChunk) {
  // Given a chunk with a CRC and one bit flipped in its message's payload
  std::size_t records_at = 0;
  std::string bytes = ChunkedFile("chunkcrc", true, &records_at);
  const std::size_t chunk_at = RecordOffset(bytes, 1);
  bytes[FindRecord(bytes, kOpDataEnd) - 1] ^= 0x04;  // the chunk's last byte: payload
  // When read: nothing of the chunk is used, the error names the chunk and its records
  const ReadResult r = ReadAll(bytes);
  EXPECT_EQ(r.status, Reader::Status::kError);
  EXPECT_TRUE(r.messages.empty());
  EXPECT_EQ(r.error.offset, chunk_at);
  EXPECT_NE(r.error.what.find("Chunk CRC mismatch at offset " + std::to_string(chunk_at)),
            std::string::npos)
      << r.error.what;
  EXPECT_NE(r.error.what.find("bytes [" + std::to_string(records_at) + ", "), std::string::npos)
      << r.error.what;
}

TEST(McapTest, AttachmentCrcIsChecked) {
  // Given an Attachment record after the first message, with its CRC set
  std::string attachment;
  auto u64 = [&attachment](uint64_t v) {
    for (int i = 0; i < 8; ++i) attachment.push_back(static_cast<char>(v >> (8 * i)));
  };
  auto str = [&attachment](const std::string& t) {
    for (int i = 0; i < 4; ++i) attachment.push_back(static_cast<char>(t.size() >> (8 * i)));
    attachment += t;
  };
  u64(5);
  u64(0);
  str("calibration.txt");
  str("text/plain");
  u64(5);
  attachment += "k=1.0";
  const uint32_t crc = Crc32(0, attachment.data(), attachment.size());
  for (int i = 0; i < 4; ++i) attachment.push_back(static_cast<char>(crc >> (8 * i)));
  std::string record = std::string("\x09", 1);
  for (int i = 0; i < 8; ++i)
    record.push_back(static_cast<char>(static_cast<uint64_t>(attachment.size()) >> (8 * i)));
  record += attachment;
  std::string bytes = WriteTestFile("attachment", 2);
  const std::size_t at = RecordOffset(bytes, 4);
  bytes.insert(at, record);
  ClearCrcs(&bytes);
  // When read intact: both messages, a clean end
  const ReadResult ok = ReadAll(bytes);
  EXPECT_EQ(ok.status, Reader::Status::kEnd) << ok.error.what;
  EXPECT_EQ(ok.messages.size(), 2u);
  // When one bit of its data is flipped: an error at the attachment, the message before kept
  bytes[at + record.size() - 4 - 1] ^= 0x01;
  const ReadResult bad = ReadAll(bytes);
  EXPECT_EQ(bad.status, Reader::Status::kError);
  EXPECT_EQ(bad.messages.size(), 1u);
  EXPECT_EQ(bad.error.offset, at);
  EXPECT_NE(bad.error.what.find("Attachment CRC mismatch at offset " + std::to_string(at)),
            std::string::npos)
      << bad.error.what;
}

TEST(McapTest, RandomCorruptionNeverHangsOrReturnsMore) {
  // Seeded random byte flips: always a terminating read with at most the original count.
  const std::string clean = WriteTestFile("random", 8);
  std::mt19937 rng(42);
  for (int trial = 0; trial < 2000; ++trial) {
    std::string bytes = clean;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int i = 0; i < flips; ++i) bytes[rng() % bytes.size()] = static_cast<char>(rng());
    const ReadResult r = ReadAll(bytes);
    EXPECT_NE(r.status, Reader::Status::kMessage);
    EXPECT_LE(r.messages.size(), 8u);
  }
}

TEST(McapTest, CorpusFilesReadWithoutCrashing) {
  // The fuzz corpus (tests/data/mcap_corpus): every file terminates with a status.
  DIR* dir = opendir(HARRIER_MCAP_CORPUS);
  ASSERT_NE(dir, nullptr) << HARRIER_MCAP_CORPUS;
  int files = 0;
  while (dirent* e = readdir(dir)) {
    const std::string name = e->d_name;
    if (name == "." || name == ".." || name == "README.md") continue;
    const ReadResult r = ReadAll(ReadFile(std::string(HARRIER_MCAP_CORPUS) + "/" + name));
    EXPECT_NE(r.status, Reader::Status::kMessage) << name;
    ++files;
  }
  closedir(dir);
  EXPECT_GT(files, 0);
}

TEST(McapTest, CorpusCrcFilesAreChecked) {
  // CRCs computed by make_corpus.py (Python's zlib): accepted when right, and a flipped bit
  // in the data section or in the summary reported with the section's offset.
  const std::string dir = std::string(HARRIER_MCAP_CORPUS) + "/";
  const ReadResult valid = ReadAll(ReadFile(dir + "crc_valid.mcap"));
  EXPECT_EQ(valid.status, Reader::Status::kEnd) << valid.error.what;
  EXPECT_EQ(valid.messages.size(), 3u);
  const ReadResult data = ReadAll(ReadFile(dir + "data_crc_mismatch.mcap"));
  EXPECT_EQ(data.status, Reader::Status::kError);
  EXPECT_EQ(data.error.offset, 0u);
  EXPECT_NE(data.error.what.find("data section CRC mismatch"), std::string::npos)
      << data.error.what;
  const std::string summary_bytes = ReadFile(dir + "summary_crc_mismatch.mcap");
  const ReadResult summary = ReadAll(summary_bytes);
  EXPECT_EQ(summary.status, Reader::Status::kError);
  EXPECT_EQ(summary.messages.size(), 3u);
  EXPECT_EQ(summary.error.offset, FindRecord(summary_bytes, kOpDataEnd) + 9 + 4);
  EXPECT_NE(summary.error.what.find("summary CRC mismatch"), std::string::npos)
      << summary.error.what;
}

TEST(McapTest, WriterRefusesUnknownChannelAndDuplicateIds) {
  Writer w;
  w.Open(TempPath("refuse"));
  EXPECT_TRUE(w.AddSchema(TestSchema()));
  EXPECT_FALSE(w.AddSchema(TestSchema()));
  Channel bad = TestChannel();
  bad.schema_id = 5;
  EXPECT_FALSE(w.AddChannel(bad));
  EXPECT_FALSE(w.WriteMessage(TestMessages(1)[0]));
  EXPECT_TRUE(w.AddChannel(TestChannel()));
  EXPECT_TRUE(w.WriteMessage(TestMessages(1)[0]));
  EXPECT_TRUE(w.Close());
  EXPECT_THROW(Writer().Open("/nonexistent_dir/x.mcap"), std::runtime_error);
}

}  // namespace
}  // namespace harrier::record::mcap
