#pragma once
// MCAP (https://mcap.dev/spec) writer and reader for Harrier recordings. No DDS here: the
// recorder and replayer wrap these; tools, tests and the fuzzer use them directly.
//
// File layout written (unchunked, as eProsima DDS Record & Replay allows):
//   magic "\x89MCAP0\r\n"
//   Header(profile "", library "harrier_mcap")
//   data section: Schema (encoding "omgidl", the IDL text) and Channel (message encoding
//     "cdr", QoS in the metadata) before the first Message of that channel; Messages
//     (log_time = receive time, publish_time = DDS source timestamp, both [ns] system clock)
//   -- only on a clean Close(): --
//   DataEnd, summary section (every Schema, every Channel, Statistics), Summary Offsets,
//   Footer, magic.
// Every record is `opcode u8, length u64, content`, little endian. Flush() hands what was
// written to the OS, so a writer killed later leaves a file whose flushed prefix reads
// back (the reader reports "no footer" and lists everything before).
// CRCs (CRC-32 as zlib's crc32): DataEnd's data_section_crc covers every byte before the
// DataEnd record, magic included; the Footer's summary_crc covers summary_start up to and
// including the Footer's summary_offset_start field. A killed writer leaves neither.
//
// The reader never trusts a length: each record must fit in the file and each field in
// its record, otherwise it stops with a ReadError naming the offset; the records before
// stay valid. Unknown opcodes are skipped (the spec's forward-compatibility rule) and
// reported as warnings. Uncompressed chunks are read; compressed ones are an error.
// Every CRC present is checked (0 means "not computed" and is accepted): the data section
// CRC at DataEnd, the summary CRC at the Footer, a Chunk's uncompressed_crc before its
// records are used, an Attachment's crc. A mismatch is a ReadError at the offset of the
// section or record the CRC covers. The data section CRC can only be checked after its
// messages were returned: a mismatch there (data_section_corrupt()) makes every message
// of the file suspect, not just what follows.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <istream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace harrier::record::mcap {

inline constexpr char kMagic[] = "\x89MCAP0\r\n";  // 8 bytes, without the terminator
inline constexpr std::size_t kMagicSize = 8;

enum Opcode : uint8_t {
  kOpHeader = 0x01,
  kOpFooter = 0x02,
  kOpSchema = 0x03,
  kOpChannel = 0x04,
  kOpMessage = 0x05,
  kOpChunk = 0x06,
  kOpMessageIndex = 0x07,
  kOpChunkIndex = 0x08,
  kOpAttachment = 0x09,
  kOpAttachmentIndex = 0x0A,
  kOpStatistics = 0x0B,
  kOpMetadata = 0x0C,
  kOpMetadataIndex = 0x0D,
  kOpSummaryOffset = 0x0E,
  kOpDataEnd = 0x0F,
};

struct Schema {
  uint16_t id = 0;  // > 0
  std::string name;      // type name, e.g. "harrier::msg::StateEstimate"
  std::string encoding;  // "omgidl"
  std::string data;      // the IDL text
};

struct Channel {
  uint16_t id = 0;
  uint16_t schema_id = 0;  // 0: no schema
  std::string topic;
  std::string message_encoding;  // "cdr"
  std::map<std::string, std::string> metadata;
};

struct Message {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time_ns = 0;      // receive time [ns]
  uint64_t publish_time_ns = 0;  // source timestamp [ns]
  std::string data;              // CDR with its 4-byte encapsulation header
};

struct ChannelStats {
  uint64_t count = 0;
};

/// CRC-32 of `size` bytes appended to a running `crc` (0 to start), the checksum MCAP uses.
uint32_t Crc32(uint32_t crc, const void* data, std::size_t size);

/// Unchunked MCAP writer. Not thread-safe: the caller serialises access.
class Writer {
 public:
  Writer() = default;
  ~Writer();  // Close() if still open
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Creates (truncates) `path` and writes magic and Header. Throws
  /// std::runtime_error("mcap::Writer::Open(): ...") when the file cannot be created.
  void Open(const std::string& path, const std::string& profile = "");
  bool is_open() const { return file_ != nullptr; }

  /// Returns false on a duplicate id or after a write failure (never throws).
  bool AddSchema(const Schema& schema);
  bool AddChannel(const Channel& channel);
  /// Appends a message on a channel added before; false if the channel is unknown or
  /// the write failed.
  bool WriteMessage(const Message& message);
  /// Same, with the payload given as a span (no copy into a Message).
  bool WriteMessage(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                    uint64_t publish_time_ns, const uint8_t* data, std::size_t size);
  /// Hands the buffered bytes to the OS (survives the process being killed).
  bool Flush();
  /// DataEnd, summary, Footer, magic; closes the file. False if any write failed.
  bool Close();

  uint64_t messages_written() const { return message_count_; }
  uint64_t bytes_written() const { return offset_; }
  bool failed() const { return failed_; }

 private:
  void WriteRecord(uint8_t opcode, const std::string& content);
  void WriteRaw(const void* data, std::size_t size);

  std::FILE* file_ = nullptr;
  uint64_t offset_ = 0;
  uint32_t crc_ = 0;  // of what was written since the start of the file, then of the summary
  bool failed_ = false;
  std::map<uint16_t, Schema> schemas_;
  std::map<uint16_t, Channel> channels_;
  std::map<uint16_t, uint64_t> channel_counts_;
  uint64_t message_count_ = 0;
  uint64_t start_time_ = 0;
  uint64_t end_time_ = 0;
};

/// Where a file stops being valid.
struct ReadError {
  uint64_t offset = 0;  // byte offset of the offending record or field, or of the section or
                        // record a failed CRC covers
  std::string what;
};

/// Sequential MCAP reader over a stream of known size.
class Reader {
 public:
  enum class Status {
    kMessage,  // *out holds the next message
    kEnd,      // clean end: Footer and closing magic read
    kError,    // error() says what and where; everything returned before is valid
               // (structurally; unverified if data_section_corrupt())
  };

  /// Opens a file; false (error() set) if it cannot be opened.
  bool Open(const std::string& path);
  /// Reads from memory (tests, fuzzer).
  void OpenBuffer(const std::string& bytes);

  /// Next message (schemas and channels are collected on the way). After kEnd or
  /// kError every further call returns the same status.
  Status Next(Message* out);

  const std::map<uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<uint16_t, Channel>& channels() const { return channels_; }
  const std::string& profile() const { return profile_; }
  const ReadError& error() const { return error_; }
  /// Non-fatal findings (unknown opcodes skipped, missing closing magic, ...).
  const std::vector<ReadError>& warnings() const { return warnings_; }
  /// True once the Footer was read (the writer closed the file).
  bool complete() const { return complete_; }
  /// True once DataEnd was read: the summary section follows, not new data.
  bool in_summary() const { return in_summary_; }
  /// True when the data section CRC did not match: some byte before DataEnd differs from
  /// what was written, so every message returned is unverified.
  bool data_section_corrupt() const { return data_section_corrupt_; }
  uint64_t file_size() const { return size_; }
  /// Length of the valid prefix: up to the last record read and checked successfully, and
  /// not past the error (a failed CRC invalidates the bytes it covers).
  uint64_t valid_bytes() const {
    return final_status_ == Status::kError ? std::min(valid_end_, error_.offset) : valid_end_;
  }

 private:
  bool Fail(uint64_t offset, const std::string& what);
  bool ReadBytes(void* out, std::size_t size);
  // Handles one record's content; may queue messages. Returns false on a fatal error.
  // Checks that the record may appear where it is, then calls the handler of its opcode.
  bool HandleRecord(uint8_t opcode, const std::string& content, uint64_t record_offset,
                    bool inside_chunk);
  // One handler per opcode, same contract.
  bool HandleHeader(const std::string& content, uint64_t record_offset);
  bool HandleSchema(const std::string& content, uint64_t record_offset);
  bool HandleChannel(const std::string& content, uint64_t record_offset);
  bool HandleMessage(const std::string& content, uint64_t record_offset);
  bool HandleChunk(const std::string& content, uint64_t record_offset);
  bool HandleDataEnd(const std::string& content, uint64_t record_offset);
  // Ends the read (kEnd) once the summary CRC holds.
  bool HandleFooter(const std::string& content, uint64_t record_offset);
  bool HandleUnknown(uint8_t opcode, const std::string& content, uint64_t record_offset);
  void CheckClosingMagic();  // a missing magic or trailing bytes are warnings
  bool CheckAttachmentCrc(const std::string& content, uint64_t record_offset);
  // Checks the summary_crc of the Footer at `record_offset`.
  bool CheckSummaryCrc(uint64_t summary_start, uint32_t stored, uint64_t record_offset);
  // CRC-32 of the file's bytes [begin, end), read again; false if they cannot be read.
  bool CrcOfRange(uint64_t begin, uint64_t end, uint32_t* crc);

  std::unique_ptr<std::istream> in_;
  uint64_t size_ = 0;
  uint64_t offset_ = 0;
  uint64_t valid_end_ = 0;
  bool started_ = false;
  bool done_ = false;
  Status final_status_ = Status::kEnd;
  bool complete_ = false;
  bool in_summary_ = false;
  bool have_header_ = false;
  uint32_t data_crc_ = 0;       // of every byte read before DataEnd
  uint64_t data_end_stop_ = 0;  // offset just past the DataEnd record (0: none read)
  bool data_section_corrupt_ = false;
  std::string profile_;
  std::map<uint16_t, Schema> schemas_;
  std::map<uint16_t, Channel> channels_;
  std::vector<Message> pending_;  // messages of an uncompressed chunk not yet returned
  std::size_t pending_next_ = 0;
  ReadError error_;
  std::vector<ReadError> warnings_;
};

/// What a whole file holds, read to its end or first error (the info command).
struct FileSummary {
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  std::map<uint16_t, uint64_t> counts;
  std::map<uint16_t, uint64_t> first_log_ns;
  std::map<uint16_t, uint64_t> last_log_ns;
  uint64_t messages = 0;
  uint64_t start_ns = 0;
  uint64_t end_ns = 0;
  uint64_t file_size = 0;
  bool complete = false;
  bool error = false;
  bool data_section_corrupt = false;  // the messages counted are unverified (Reader)
  ReadError error_detail;
  std::vector<ReadError> warnings;
};

/// Reads `reader` to the end (or first error), counting messages per channel.
FileSummary Summarize(Reader& reader);

}  // namespace harrier::record::mcap
