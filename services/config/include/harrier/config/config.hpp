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

#include <stdexcept>
#include <string>

namespace harrier::config {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parses `path` into `message` and checks the schema's rules; throws ConfigError.
void LoadConfig(const std::string& path, google::protobuf::Message* message);

/// Same, from text (the `origin` names it in messages).
void ParseConfig(const std::string& text, const std::string& origin,
                 google::protobuf::Message* message);

template <typename ProtoT>
ProtoT LoadConfigOrThrow(const std::string& path) {
  ProtoT config;
  LoadConfig(path, &config);
  return config;
}

}  // namespace harrier::config
