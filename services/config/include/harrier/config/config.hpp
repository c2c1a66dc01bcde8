#pragma once
// Configuration files in protobuf text format, validated once at start-up.
//
// Refused, with "file:line:column: field: rule":
//   - a missing or unreadable file,
//   - syntax errors, unknown fields, values of the wrong type (the parser's own checks),
//   - values outside the [(harrier.range)] declared next to the field in its .proto,
//   - fields marked [(harrier.required) = true] that are absent,
//   - repeated fields whose length differs from [(harrier.count)].
// The rules live in the schema, so a reader of the .proto sees them.
#include <google/protobuf/message.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace harrier::config {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where each field of a parsed file was written, for rules that span several fields (and
/// so cannot live in the schema) to report "file:line:column" like the schema's own.
class SourceMap {
 public:
  SourceMap();
  ~SourceMap();
  SourceMap(SourceMap&&) noexcept;
  SourceMap& operator=(SourceMap&&) noexcept;

  /// "file:line:column" of the field name of a path such as "process[2].host"; the file
  /// alone when the field was not written ("" for an empty map).
  std::string Where(const std::string& field_path) const;

 private:
  friend void ParseConfig(const std::string&, const std::string&, google::protobuf::Message*,
                          SourceMap*);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The largest configuration file read [bytes]: the deployed ones are a few kB.
inline constexpr std::uintmax_t kMaxConfigBytes = 1 << 20;

/// Parses `path` into `message` and checks the schema's rules; throws ConfigError (also for a
/// path that is not a regular file, or one over kMaxConfigBytes). With `where`, also keeps
/// the location of every field.
void LoadConfig(const std::string& path, google::protobuf::Message* message,
                SourceMap* where = nullptr);

/// Same, from text (the `origin` names it in messages).
void ParseConfig(const std::string& text, const std::string& origin,
                 google::protobuf::Message* message, SourceMap* where = nullptr);

/// Merges an override onto `message`: every field `from` sets replaces the one in
/// `message`, a repeated field as a whole (so `initial_state: [...]` is the new list); a
/// singular nested message merges field by field (so `sim { seed: 2 }` changes only the
/// seed). Fields `from` leaves unset keep their values.
void MergeOverride(const google::protobuf::Message& from, google::protobuf::Message* message);

/// Parses `text` (protobuf text format, of `message`'s type; only what it changes) and
/// merges it onto `message` with MergeOverride. The schema's rules hold for what it sets;
/// throws ConfigError naming `origin`.
void ApplyOverride(const std::string& text, const std::string& origin,
                   google::protobuf::Message* message);

/// LoadConfig, then each override in order (a process's --set; a launch file's `set`),
/// named "--set #N" in errors.
void LoadConfig(const std::string& path, const std::vector<std::string>& overrides,
                google::protobuf::Message* message, SourceMap* where = nullptr);

template <typename ProtoT>
ProtoT LoadConfigOrThrow(const std::string& path, const std::vector<std::string>& overrides = {}) {
  ProtoT config;
  LoadConfig(path, overrides, &config);
  return config;
}

}  // namespace harrier::config
