// harrier_mcap: round trip, the killed-writer prefix, and every kind of bad input
// (truncation at every byte, wrong magic, unknown opcode, missing schema, corrupt
// lengths): the reader returns a valid prefix and an error with its offset, never more.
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

TEST(McapTest, UnknownOpcodeIsSkippedWithAWarning) {
  // Given an unknown record (opcode 0x42) between the 2nd and 3rd message
  std::string bytes = WriteTestFile("opcode", 4);
  const std::size_t at = RecordOffset(bytes, 5);  // Header, Schema, Channel, Msg, Msg
  const std::string unknown = std::string("\x42", 1) + std::string("\x03\0\0\0\0\0\0\0", 8) + "abc";
  bytes.insert(at, unknown);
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

TEST(McapTest, UncompressedChunkIsRead) {
  // Given a hand-built file whose schema, channel and message sit in an uncompressed chunk
  const std::string clean = WriteTestFile("chunksrc", 1);
  const std::size_t schema_at = RecordOffset(clean, 1);
  const std::size_t data_end_at = RecordOffset(clean, 4);
  const std::string inner = clean.substr(schema_at, data_end_at - schema_at);
  std::string chunk;
  auto u64 = [&chunk](uint64_t v) { for (int i = 0; i < 8; ++i) chunk.push_back(static_cast<char>(v >> (8 * i))); };
  u64(0); u64(0); u64(inner.size());
  chunk.append(std::string(4, '\0'));  // crc
  chunk.append(std::string(4, '\0'));  // compression ""
  u64(inner.size());
  chunk.append(inner);
  std::string record = std::string("\x06", 1);
  for (int i = 0; i < 8; ++i) record.push_back(static_cast<char>(static_cast<uint64_t>(chunk.size()) >> (8 * i)));
  record += chunk;
  const std::string bytes = clean.substr(0, schema_at) + record + clean.substr(data_end_at);
  const ReadResult r = ReadAll(bytes);
  EXPECT_EQ(r.status, Reader::Status::kEnd) << r.error.what;
  ASSERT_EQ(r.messages.size(), 1u);
  ExpectPrefix(r.messages, TestMessages(1));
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
