#include <cstring>
#include <stdexcept>

#include "harrier/record/mcap.hpp"

namespace harrier::record::mcap {
namespace {

// Little-endian field encoders (the MCAP wire format).
void PutU8(std::string* out, uint8_t v) { out->push_back(static_cast<char>(v)); }
void PutU16(std::string* out, uint16_t v) {
  for (int i = 0; i < 2; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void PutU32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void PutU64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void PutString(std::string* out, const std::string& s) {
  PutU32(out, static_cast<uint32_t>(s.size()));
  out->append(s);
}

std::string SchemaContent(const Schema& s) {
  std::string c;
  PutU16(&c, s.id);
  PutString(&c, s.name);
  PutString(&c, s.encoding);
  PutString(&c, s.data);  // bytes: u32 length prefix, same as a string
  return c;
}

std::string ChannelContent(const Channel& ch) {
  std::string c;
  PutU16(&c, ch.id);
  PutU16(&c, ch.schema_id);
  PutString(&c, ch.topic);
  PutString(&c, ch.message_encoding);
  std::string map;
  for (const auto& [k, v] : ch.metadata) {
    PutString(&map, k);
    PutString(&map, v);
  }
  PutString(&c, map);  // Map<string, string>: u32 byte length, then the entries
  return c;
}

constexpr std::size_t kFileBuffer = 1 << 20;

}  // namespace

Writer::~Writer() {
  if (file_ != nullptr) Close();
}

void Writer::Open(const std::string& path, const std::string& profile) {
  if (file_ != nullptr) throw std::runtime_error("mcap::Writer::Open(): already open");
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) {
    throw std::runtime_error("mcap::Writer::Open(): cannot create '" + path +
                             "': " + std::strerror(errno));
  }
  std::setvbuf(file_, nullptr, _IOFBF, kFileBuffer);
  offset_ = 0;
  failed_ = false;
  crc_ = 0;
  WriteRaw(kMagic, kMagicSize);
  std::string header;
  PutString(&header, profile);
  PutString(&header, "harrier_mcap");
  WriteRecord(kOpHeader, header);
  if (failed_) throw std::runtime_error("mcap::Writer::Open(): cannot write to '" + path + "'");
}

void Writer::WriteRaw(const void* data, std::size_t size) {
  if (failed_ || file_ == nullptr) return;
  if (std::fwrite(data, 1, size, file_) != size) {
    failed_ = true;
    return;
  }
  crc_ = Crc32(crc_, data, size);
  offset_ += size;
}

void Writer::WriteRecord(uint8_t opcode, const std::string& content) {
  std::string prefix;
  PutU8(&prefix, opcode);
  PutU64(&prefix, content.size());
  WriteRaw(prefix.data(), prefix.size());
  WriteRaw(content.data(), content.size());
}

bool Writer::AddSchema(const Schema& schema) {
  if (file_ == nullptr || failed_ || schema.id == 0 || schemas_.count(schema.id) != 0) return false;
  schemas_[schema.id] = schema;
  WriteRecord(kOpSchema, SchemaContent(schema));
  return !failed_;
}

bool Writer::AddChannel(const Channel& channel) {
  if (file_ == nullptr || failed_ || channels_.count(channel.id) != 0) return false;
  if (channel.schema_id != 0 && schemas_.count(channel.schema_id) == 0) return false;
  channels_[channel.id] = channel;
  channel_counts_[channel.id] = 0;
  WriteRecord(kOpChannel, ChannelContent(channel));
  return !failed_;
}

bool Writer::WriteMessage(const Message& m) {
  return WriteMessage(m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns,
                      reinterpret_cast<const uint8_t*>(m.data.data()), m.data.size());
}

bool Writer::WriteMessage(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                          uint64_t publish_time_ns, const uint8_t* data, std::size_t size) {
  if (file_ == nullptr || failed_) return false;
  const auto it = channel_counts_.find(channel_id);
  if (it == channel_counts_.end()) return false;
  std::string prefix;
  prefix.reserve(1 + 8 + 22);
  PutU8(&prefix, kOpMessage);
  PutU64(&prefix, 2 + 4 + 8 + 8 + size);
  PutU16(&prefix, channel_id);
  PutU32(&prefix, sequence);
  PutU64(&prefix, log_time_ns);
  PutU64(&prefix, publish_time_ns);
  WriteRaw(prefix.data(), prefix.size());
  WriteRaw(data, size);
  if (failed_) return false;
  ++it->second;
  if (message_count_ == 0 || log_time_ns < start_time_) start_time_ = log_time_ns;
  if (message_count_ == 0 || log_time_ns > end_time_) end_time_ = log_time_ns;
  ++message_count_;
  return true;
}

bool Writer::Flush() {
  if (file_ == nullptr || failed_) return false;
  if (std::fflush(file_) != 0) failed_ = true;
  return !failed_;
}

bool Writer::Close() {
  if (file_ == nullptr) return false;
  std::string data_end;
  PutU32(&data_end, crc_);  // every byte written so far: magic, Header, the data records
  WriteRecord(kOpDataEnd, data_end);
  crc_ = 0;  // from here on the summary CRC, which starts at summary_start

  // Summary section: one group per record kind, each indexed by a Summary Offset.
  struct Group {
    uint8_t opcode;
    uint64_t start;
    uint64_t length;
  };
  std::vector<Group> groups;
  const uint64_t summary_start = offset_;
  if (!schemas_.empty()) {
    const uint64_t start = offset_;
    for (const auto& [id, s] : schemas_) WriteRecord(kOpSchema, SchemaContent(s));
    groups.push_back({kOpSchema, start, offset_ - start});
  }
  if (!channels_.empty()) {
    const uint64_t start = offset_;
    for (const auto& [id, ch] : channels_) WriteRecord(kOpChannel, ChannelContent(ch));
    groups.push_back({kOpChannel, start, offset_ - start});
  }
  {
    const uint64_t start = offset_;
    std::string st;
    PutU64(&st, message_count_);
    PutU16(&st, static_cast<uint16_t>(schemas_.size()));
    PutU32(&st, static_cast<uint32_t>(channels_.size()));
    PutU32(&st, 0);  // attachments
    PutU32(&st, 0);  // metadata
    PutU32(&st, 0);  // chunks
    PutU64(&st, start_time_);
    PutU64(&st, end_time_);
    std::string counts;
    for (const auto& [id, n] : channel_counts_) {
      PutU16(&counts, id);
      PutU64(&counts, n);
    }
    PutString(&st, counts);
    WriteRecord(kOpStatistics, st);
    groups.push_back({kOpStatistics, start, offset_ - start});
  }
  const uint64_t summary_offset_start = offset_;
  for (const Group& g : groups) {
    std::string so;
    PutU8(&so, g.opcode);
    PutU64(&so, g.start);
    PutU64(&so, g.length);
    WriteRecord(kOpSummaryOffset, so);
  }
  // The summary CRC covers the Footer too, up to and including summary_offset_start.
  std::string footer;
  PutU8(&footer, kOpFooter);
  PutU64(&footer, 8 + 8 + 4);
  PutU64(&footer, summary_start);
  PutU64(&footer, summary_offset_start);
  WriteRaw(footer.data(), footer.size());
  std::string summary_crc;
  PutU32(&summary_crc, crc_);
  WriteRaw(summary_crc.data(), summary_crc.size());
  WriteRaw(kMagic, kMagicSize);
  const bool flushed = std::fflush(file_) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  return !failed_ && flushed && closed;
}

}  // namespace harrier::record::mcap
