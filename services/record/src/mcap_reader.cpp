#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "harrier/record/mcap.hpp"

namespace harrier::record::mcap {

uint32_t Crc32(uint32_t crc, const void* data, std::size_t size) {
  // zlib takes a uInt length: larger buffers go in pieces.
  const auto* p = static_cast<const Bytef*>(data);
  uLong c = crc;
  while (size > 0) {
    const std::size_t n = std::min<std::size_t>(size, std::numeric_limits<uInt>::max());
    c = crc32(c, p, static_cast<uInt>(n));
    p += n;
    size -= n;
  }
  return static_cast<uint32_t>(c);
}

namespace {

std::string Hex(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof(buf), "0x%02llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string Crc(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", static_cast<unsigned>(v));
  return buf;
}

std::string Range(uint64_t begin, uint64_t end) {
  return "[" + std::to_string(begin) + ", " + std::to_string(end) + ")";
}

// Bounds-checked little-endian field decoder over one record's content. The first
// failure sticks; `failed_at` is the offset of the field that did not fit.
class Fields {
 public:
  Fields(const std::string& content, uint64_t content_offset)
      : c_(content), base_(content_offset) {}
  bool ok() const { return ok_; }
  uint64_t failed_at() const { return base_ + fail_pos_; }
  std::size_t pos() const { return pos_; }
  std::size_t remaining() const { return c_.size() - pos_; }

  uint64_t Int(int bytes) {
    if (!Need(static_cast<std::size_t>(bytes))) return 0;
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) {
      v |= static_cast<uint64_t>(static_cast<uint8_t>(c_[pos_ + static_cast<std::size_t>(i)]))
           << (8 * i);
    }
    pos_ += static_cast<std::size_t>(bytes);
    return v;
  }
  std::string Bytes(uint64_t n) {
    if (!Need(n)) return {};
    std::string s = c_.substr(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return s;
  }
  std::string String() {
    const uint64_t n = Int(4);
    return ok_ ? Bytes(n) : std::string();
  }
  void Skip(uint64_t n) {
    if (Need(n)) pos_ += static_cast<std::size_t>(n);
  }
  std::string Rest() { return Bytes(remaining()); }

 private:
  bool Need(uint64_t n) {
    if (!ok_) return false;
    if (n > remaining()) {
      ok_ = false;
      fail_pos_ = pos_;
      return false;
    }
    return true;
  }
  const std::string& c_;
  uint64_t base_;
  std::size_t pos_ = 0;
  std::size_t fail_pos_ = 0;
  bool ok_ = true;
};

const char* OpName(uint8_t op) {
  switch (op) {
    case kOpHeader: return "Header";
    case kOpFooter: return "Footer";
    case kOpSchema: return "Schema";
    case kOpChannel: return "Channel";
    case kOpMessage: return "Message";
    case kOpChunk: return "Chunk";
    case kOpMessageIndex: return "MessageIndex";
    case kOpChunkIndex: return "ChunkIndex";
    case kOpAttachment: return "Attachment";
    case kOpAttachmentIndex: return "AttachmentIndex";
    case kOpStatistics: return "Statistics";
    case kOpMetadata: return "Metadata";
    case kOpMetadataIndex: return "MetadataIndex";
    case kOpSummaryOffset: return "SummaryOffset";
    case kOpDataEnd: return "DataEnd";
    default: return "unknown";
  }
}

// "Schema record at offset 123", the subject of a record's error messages.
std::string Where(uint8_t op, uint64_t record_offset) {
  return std::string(OpName(op)) + " record at offset " + std::to_string(record_offset);
}

std::string Malformed(uint8_t op, uint64_t record_offset, uint64_t field_offset) {
  return "malformed " + Where(op, record_offset) + ": field at offset " +
         std::to_string(field_offset) + " runs past the record end";
}

bool SameSchema(const Schema& a, const Schema& b) {
  return a.name == b.name && a.encoding == b.encoding && a.data == b.data;
}
bool SameChannel(const Channel& a, const Channel& b) {
  return a.schema_id == b.schema_id && a.topic == b.topic &&
         a.message_encoding == b.message_encoding && a.metadata == b.metadata;
}

}  // namespace

bool Reader::Open(const std::string& path) {
  auto file = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!*file) {
    error_ = {0, "cannot open '" + path + "': " + std::strerror(errno)};
    done_ = true;
    final_status_ = Status::kError;
    return false;
  }
  file->seekg(0, std::ios::end);
  const std::streamoff end = file->tellg();
  file->seekg(0, std::ios::beg);
  size_ = end > 0 ? static_cast<uint64_t>(end) : 0;
  in_ = std::move(file);
  return true;
}

void Reader::OpenBuffer(const std::string& bytes) {
  size_ = bytes.size();
  in_ = std::make_unique<std::istringstream>(bytes);
}

bool Reader::Fail(uint64_t offset, const std::string& what) {
  error_ = {offset, what};
  done_ = true;
  final_status_ = Status::kError;
  return false;
}

bool Reader::ReadBytes(void* out, std::size_t size) {
  in_->read(static_cast<char*>(out), static_cast<std::streamsize>(size));
  if (static_cast<std::size_t>(in_->gcount()) != size) return false;
  offset_ += size;
  return true;
}

Reader::Status Reader::Next(Message* out) {
  while (true) {
    if (pending_next_ < pending_.size()) {
      *out = std::move(pending_[pending_next_++]);
      if (pending_next_ == pending_.size()) {
        pending_.clear();
        pending_next_ = 0;
      }
      return Status::kMessage;
    }
    if (done_) return final_status_;
    if (in_ == nullptr) {
      Fail(0, "no file opened");
      continue;
    }
    if (!started_) {
      started_ = true;
      char magic[kMagicSize];
      if (size_ < kMagicSize || !ReadBytes(magic, kMagicSize)) {
        Fail(0, "not an MCAP file: " + std::to_string(size_) +
                    " bytes, shorter than the 8-byte magic");
        continue;
      }
      if (std::memcmp(magic, kMagic, kMagicSize) != 0) {
        Fail(0, "not an MCAP file: wrong magic (expected \\x89MCAP0\\r\\n)");
        continue;
      }
      data_crc_ = Crc32(data_crc_, magic, kMagicSize);
      valid_end_ = offset_;
    }
    const uint64_t record_offset = offset_;
    if (record_offset == size_) {
      Fail(record_offset, "file ends at offset " + std::to_string(size_) +
                              " without a Footer: not closed cleanly (writer killed?); "
                              "everything before is valid");
      continue;
    }
    if (size_ - record_offset < 9) {
      Fail(record_offset, "truncated record header at offset " + std::to_string(record_offset) +
                              ": " + std::to_string(size_ - record_offset) +
                              " bytes left, a record needs at least 9");
      continue;
    }
    uint8_t prefix[9];
    if (!ReadBytes(prefix, 9)) {
      Fail(record_offset, "read error at offset " + std::to_string(record_offset));
      continue;
    }
    const uint8_t opcode = prefix[0];
    uint64_t length = 0;
    for (int i = 0; i < 8; ++i) length |= static_cast<uint64_t>(prefix[1 + i]) << (8 * i);
    const uint64_t left = size_ - offset_;
    if (length > left) {
      Fail(record_offset, std::string("truncated record at offset ") +
                              std::to_string(record_offset) + ": " + OpName(opcode) + " (opcode " +
                              Hex(opcode) + ") declares " + std::to_string(length) +
                              " bytes, only " + std::to_string(left) + " remain");
      continue;
    }
    std::string content(static_cast<std::size_t>(length), '\0');
    if (length > 0 && !ReadBytes(content.data(), content.size())) {
      Fail(record_offset, "read error at offset " + std::to_string(record_offset));
      continue;
    }
    if (!have_header_ && opcode != kOpHeader) {
      Fail(record_offset, std::string("first record at offset ") + std::to_string(record_offset) +
                              " is " + OpName(opcode) + " (opcode " + Hex(opcode) +
                              "), not the Header");
      continue;
    }
    if (!in_summary_ && opcode != kOpDataEnd) {
      data_crc_ = Crc32(data_crc_, prefix, sizeof(prefix));
      data_crc_ = Crc32(data_crc_, content.data(), content.size());
    }
    if (HandleRecord(opcode, content, record_offset, false)) valid_end_ = offset_;
  }
}

bool Reader::HandleRecord(uint8_t opcode, const std::string& content, uint64_t record_offset,
                          bool inside_chunk) {
  // A chunk holds only schemas, channels and messages.
  auto not_in_chunk = [&](const char* what) {
    return Fail(record_offset, Where(opcode, record_offset) + ": " + what);
  };
  switch (opcode) {
    case kOpHeader: return HandleHeader(content, record_offset);
    case kOpSchema: return HandleSchema(content, record_offset);
    case kOpChannel: return HandleChannel(content, record_offset);
    case kOpMessage: return HandleMessage(content, record_offset);
    case kOpChunk:
      if (inside_chunk) return not_in_chunk("chunk inside a chunk");
      return HandleChunk(content, record_offset);
    case kOpDataEnd:
      if (inside_chunk) return not_in_chunk("DataEnd inside a chunk");
      return HandleDataEnd(content, record_offset);
    case kOpFooter:
      if (inside_chunk) return not_in_chunk("Footer inside a chunk");
      return HandleFooter(content, record_offset);
    case kOpAttachment:
      if (inside_chunk) return not_in_chunk("not allowed inside a chunk");
      return CheckAttachmentCrc(content, record_offset);
    case kOpMessageIndex:
    case kOpChunkIndex:
    case kOpAttachmentIndex:
    case kOpStatistics:
    case kOpMetadata:
    case kOpMetadataIndex:
    case kOpSummaryOffset:
      if (inside_chunk) return not_in_chunk("not allowed inside a chunk");
      return true;  // indexes, statistics, metadata: not needed for a sequential read
    default:
      return HandleUnknown(opcode, content, record_offset);
  }
}

bool Reader::HandleHeader(const std::string& content, uint64_t record_offset) {
  if (have_header_) {
    return Fail(record_offset, "second Header at offset " + std::to_string(record_offset));
  }
  Fields f(content, record_offset + 9);
  profile_ = f.String();
  f.String();  // library
  if (!f.ok()) return Fail(f.failed_at(), Malformed(kOpHeader, record_offset, f.failed_at()));
  have_header_ = true;
  return true;
}

bool Reader::HandleSchema(const std::string& content, uint64_t record_offset) {
  Fields f(content, record_offset + 9);
  Schema s;
  s.id = static_cast<uint16_t>(f.Int(2));
  s.name = f.String();
  s.encoding = f.String();
  s.data = f.String();
  if (!f.ok()) return Fail(f.failed_at(), Malformed(kOpSchema, record_offset, f.failed_at()));
  const std::string where = Where(kOpSchema, record_offset);
  if (s.id == 0) return Fail(record_offset, where + ": schema id 0 is reserved");
  const auto it = schemas_.find(s.id);
  if (it != schemas_.end()) {
    if (!SameSchema(it->second, s)) {
      return Fail(record_offset, where + ": schema id " + std::to_string(s.id) +
                                     " redefined differently");
    }
    return true;
  }
  if (in_summary_) {
    warnings_.push_back({record_offset, where + ": schema " + std::to_string(s.id) +
                                            " only in the summary section"});
  }
  schemas_[s.id] = std::move(s);
  return true;
}

bool Reader::HandleChannel(const std::string& content, uint64_t record_offset) {
  Fields f(content, record_offset + 9);
  Channel ch;
  ch.id = static_cast<uint16_t>(f.Int(2));
  ch.schema_id = static_cast<uint16_t>(f.Int(2));
  ch.topic = f.String();
  ch.message_encoding = f.String();
  const uint64_t map_len = f.Int(4);
  const std::string map = f.Bytes(map_len);
  if (!f.ok()) return Fail(f.failed_at(), Malformed(kOpChannel, record_offset, f.failed_at()));
  const std::string where = Where(kOpChannel, record_offset);
  Fields m(map, record_offset + 9 + f.pos() - map.size());
  while (m.ok() && m.remaining() > 0) {
    std::string k = m.String();
    std::string v = m.String();
    if (m.ok()) ch.metadata[std::move(k)] = std::move(v);
  }
  if (!m.ok()) {
    return Fail(m.failed_at(), "malformed " + where + ": metadata entry at offset " +
                                   std::to_string(m.failed_at()) + " runs past the map end");
  }
  if (ch.schema_id != 0 && schemas_.count(ch.schema_id) == 0) {
    return Fail(record_offset, where + ": channel " + std::to_string(ch.id) + " ('" + ch.topic +
                                   "') uses schema " + std::to_string(ch.schema_id) +
                                   ", which no Schema record before it defines (missing schema)");
  }
  const auto it = channels_.find(ch.id);
  if (it != channels_.end()) {
    if (!SameChannel(it->second, ch)) {
      return Fail(record_offset, where + ": channel id " + std::to_string(ch.id) +
                                     " redefined differently");
    }
    return true;
  }
  channels_[ch.id] = std::move(ch);
  return true;
}

bool Reader::HandleMessage(const std::string& content, uint64_t record_offset) {
  // The hot path: `where` is built only for an error.
  if (in_summary_) {
    return Fail(record_offset,
                Where(kOpMessage, record_offset) + ": Message in the summary section");
  }
  Fields f(content, record_offset + 9);
  Message msg;
  msg.channel_id = static_cast<uint16_t>(f.Int(2));
  msg.sequence = static_cast<uint32_t>(f.Int(4));
  msg.log_time_ns = f.Int(8);
  msg.publish_time_ns = f.Int(8);
  if (!f.ok()) return Fail(f.failed_at(), Malformed(kOpMessage, record_offset, f.failed_at()));
  msg.data = f.Rest();
  if (channels_.count(msg.channel_id) == 0) {
    return Fail(record_offset, Where(kOpMessage, record_offset) + ": message on channel " +
                                   std::to_string(msg.channel_id) +
                                   ", which no Channel record before it defines");
  }
  pending_.push_back(std::move(msg));
  return true;
}

bool Reader::HandleDataEnd(const std::string& content, uint64_t record_offset) {
  Fields f(content, record_offset + 9);
  const auto stored = static_cast<uint32_t>(f.Int(4));
  if (!f.ok()) return Fail(f.failed_at(), Malformed(kOpDataEnd, record_offset, f.failed_at()));
  if (in_summary_) return true;  // a repeated DataEnd: the section was checked at the first
  if (stored != 0 && stored != data_crc_) {
    // Only now is the damage known, after every message of the section was returned.
    data_section_corrupt_ = true;
    return Fail(0, "data section CRC mismatch: stored " + Crc(stored) + ", computed " +
                       Crc(data_crc_) + " over bytes " + Range(0, record_offset) +
                       ", up to the DataEnd record: the messages before it are unverified");
  }
  in_summary_ = true;
  data_end_stop_ = offset_;
  return true;
}

bool Reader::HandleFooter(const std::string& content, uint64_t record_offset) {
  Fields f(content, record_offset + 9);
  const uint64_t summary_start = f.Int(8);
  f.Int(8);  // summary_offset_start
  const auto summary_crc = static_cast<uint32_t>(f.Int(4));
  if (!f.ok()) return Fail(f.failed_at(), Malformed(kOpFooter, record_offset, f.failed_at()));
  if (!CheckSummaryCrc(summary_start, summary_crc, record_offset)) return false;
  complete_ = true;
  done_ = true;
  final_status_ = Status::kEnd;
  CheckClosingMagic();
  return true;
}

void Reader::CheckClosingMagic() {
  char magic[kMagicSize];
  const uint64_t magic_offset = offset_;
  if (size_ - offset_ < kMagicSize || !ReadBytes(magic, kMagicSize) ||
      std::memcmp(magic, kMagic, kMagicSize) != 0) {
    warnings_.push_back({magic_offset, "no closing magic after the Footer at offset " +
                                           std::to_string(magic_offset)});
  } else if (offset_ != size_) {
    warnings_.push_back({offset_, std::to_string(size_ - offset_) +
                                      " trailing bytes after the closing magic at offset " +
                                      std::to_string(offset_)});
  }
}

bool Reader::HandleUnknown(uint8_t opcode, const std::string& content, uint64_t record_offset) {
  if (opcode == 0x00) {
    return Fail(record_offset, "invalid opcode 0x00 (reserved) at offset " +
                                   std::to_string(record_offset) + ": corrupt data");
  }
  // Forward compatibility: a later spec's record is skipped, not fatal.
  warnings_.push_back({record_offset, "unknown opcode " + Hex(opcode) + " at offset " +
                                          std::to_string(record_offset) + " (" +
                                          std::to_string(content.size()) + " bytes) skipped"});
  return true;
}

bool Reader::HandleChunk(const std::string& content, uint64_t record_offset) {
  Fields f(content, record_offset + 9);
  f.Int(8);  // message_start_time
  f.Int(8);  // message_end_time
  f.Int(8);  // uncompressed_size
  const auto stored_crc = static_cast<uint32_t>(f.Int(4));
  const std::string compression = f.String();
  const uint64_t records_len = f.Int(8);
  if (!f.ok()) {
    return Fail(f.failed_at(), "malformed Chunk record at offset " + std::to_string(record_offset));
  }
  if (!compression.empty()) {
    return Fail(record_offset, "Chunk at offset " + std::to_string(record_offset) +
                                   " is compressed with '" + compression +
                                   "', which this reader does not support");
  }
  const uint64_t records_offset = record_offset + 9 + f.pos();
  const std::string records = f.Bytes(records_len);
  if (!f.ok()) {
    return Fail(records_offset, "malformed Chunk record at offset " +
                                    std::to_string(record_offset) + ": records length " +
                                    std::to_string(records_len) + " runs past the record end");
  }
  // Before any record of the chunk is used: a mismatch leaves the valid prefix before it.
  if (stored_crc != 0) {
    const uint32_t computed = Crc32(0, records.data(), records.size());
    if (computed != stored_crc) {
      return Fail(record_offset, "Chunk CRC mismatch at offset " + std::to_string(record_offset) +
                                     ": stored " + Crc(stored_crc) + ", computed " + Crc(computed) +
                                     " over its records, bytes " +
                                     Range(records_offset, records_offset + records.size()));
    }
  }
  std::size_t pos = 0;
  while (pos < records.size()) {
    const uint64_t inner_offset = records_offset + pos;
    if (records.size() - pos < 9) {
      return Fail(inner_offset, "truncated record header inside the Chunk at offset " +
                                    std::to_string(record_offset));
    }
    const uint8_t op = static_cast<uint8_t>(records[pos]);
    uint64_t len = 0;
    for (int i = 0; i < 8; ++i) {
      len |= static_cast<uint64_t>(static_cast<uint8_t>(records[pos + 1 + static_cast<std::size_t>(i)]))
             << (8 * i);
    }
    if (len > records.size() - pos - 9) {
      return Fail(inner_offset, std::string("truncated ") + OpName(op) + " record at offset " +
                                    std::to_string(inner_offset) + " inside the Chunk at offset " +
                                    std::to_string(record_offset));
    }
    const std::string inner = records.substr(pos + 9, static_cast<std::size_t>(len));
    if (!HandleRecord(op, inner, inner_offset, true)) return false;
    pos += 9 + static_cast<std::size_t>(len);
  }
  return true;
}

bool Reader::CheckAttachmentCrc(const std::string& content, uint64_t record_offset) {
  Fields f(content, record_offset + 9);
  f.Int(8);          // log_time
  f.Int(8);          // create_time
  f.String();        // name
  f.String();        // media_type
  f.Skip(f.Int(8));  // data
  const std::size_t crc_pos = f.pos();
  const auto stored = static_cast<uint32_t>(f.Int(4));
  if (!f.ok()) return Fail(f.failed_at(), Malformed(kOpAttachment, record_offset, f.failed_at()));
  if (stored == 0) return true;
  const uint32_t computed = Crc32(0, content.data(), crc_pos);
  if (computed == stored) return true;
  return Fail(record_offset, "Attachment CRC mismatch at offset " + std::to_string(record_offset) +
                                 ": stored " + Crc(stored) + ", computed " + Crc(computed) +
                                 " over bytes " +
                                 Range(record_offset + 9, record_offset + 9 + crc_pos));
}

bool Reader::CheckSummaryCrc(uint64_t summary_start, uint32_t stored, uint64_t record_offset) {
  if (stored == 0) return true;
  // From the summary section's first record (right after DataEnd when the Footer names
  // none) up to and including the Footer's summary_offset_start field.
  const uint64_t begin = summary_start != 0    ? summary_start
                         : data_end_stop_ != 0 ? data_end_stop_
                                               : record_offset;
  const uint64_t end = record_offset + 1 + 8 + 8 + 8;
  if (begin > record_offset) {
    return Fail(record_offset, "Footer at offset " + std::to_string(record_offset) +
                                   ": summary_start " + std::to_string(begin) +
                                   " lies past the Footer (summary CRC " + Crc(stored) +
                                   " cannot be checked)");
  }
  uint32_t computed = 0;
  if (!CrcOfRange(begin, end, &computed)) {
    return Fail(begin, "read error in the summary section at offset " + std::to_string(begin));
  }
  if (computed == stored) return true;
  return Fail(begin, "summary CRC mismatch: stored " + Crc(stored) + ", computed " + Crc(computed) +
                         " over bytes " + Range(begin, end) + " (summary section and Footer)");
}

bool Reader::CrcOfRange(uint64_t begin, uint64_t end, uint32_t* crc) {
  in_->clear();
  in_->seekg(static_cast<std::streamoff>(begin));
  char buf[1 << 16];
  uint32_t c = 0;
  uint64_t left = end - begin;
  bool ok = static_cast<bool>(*in_);
  while (ok && left > 0) {
    const auto n = static_cast<std::streamsize>(std::min<uint64_t>(left, sizeof(buf)));
    in_->read(buf, n);
    ok = in_->gcount() == n;
    if (ok) c = Crc32(c, buf, static_cast<std::size_t>(n));
    left -= static_cast<uint64_t>(n);
  }
  in_->clear();
  in_->seekg(static_cast<std::streamoff>(offset_));  // where the sequential read continues
  *crc = c;
  return ok && static_cast<bool>(*in_);
}

FileSummary Summarize(Reader& reader) {
  FileSummary s;
  Message m;
  Reader::Status status;
  while ((status = reader.Next(&m)) == Reader::Status::kMessage) {
    ++s.counts[m.channel_id];
    if (s.first_log_ns.count(m.channel_id) == 0) s.first_log_ns[m.channel_id] = m.log_time_ns;
    s.last_log_ns[m.channel_id] = std::max(s.last_log_ns[m.channel_id], m.log_time_ns);
    s.start_ns = s.messages == 0 ? m.log_time_ns : std::min(s.start_ns, m.log_time_ns);
    s.end_ns = std::max(s.end_ns, m.log_time_ns);
    ++s.messages;
  }
  s.schemas = reader.schemas();
  s.channels = reader.channels();
  s.file_size = reader.file_size();
  s.complete = reader.complete();
  s.error = status == Reader::Status::kError;
  s.data_section_corrupt = reader.data_section_corrupt();
  s.error_detail = reader.error();
  s.warnings = reader.warnings();
  return s;
}

}  // namespace harrier::record::mcap
