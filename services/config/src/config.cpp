#include "harrier/config/config.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <vector>

#include "harrier_options.pb.h"

namespace harrier::config {
namespace {

namespace pb = google::protobuf;

class Collector : public pb::io::ErrorCollector {
 public:
  explicit Collector(std::string origin) : origin_(std::move(origin)) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    Add(line, column, "error", message);
  }
  void AddWarning(int line, pb::io::ColumnNumber column, const std::string& message) override {
    Add(line, column, "warning", message);
  }
  const std::string& text() const { return text_; }

 private:
  void Add(int line, int column, const char* kind, const std::string& message) {
    // The parser counts from 0.
    text_ += origin_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " +
             kind + ": " + message + "\n";
  }
  std::string origin_;
  std::string text_;
};

std::string Where(const std::string& origin, const pb::TextFormat::ParseInfoTree* tree,
                  const pb::FieldDescriptor* field, int index) {
  int line = -1;
  int column = -1;
  if (tree != nullptr) {
    const auto location = tree->GetLocation(field, index);
    line = location.line;
    column = location.column;
  }
  if (line < 0) return origin;
  return origin + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1);
}

double NumericValue(const pb::Message& m, const pb::FieldDescriptor* f, int index) {
  const pb::Reflection* r = m.GetReflection();
  const bool rep = f->is_repeated();
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return rep ? r->GetRepeatedDouble(m, f, index) : r->GetDouble(m, f);
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return rep ? r->GetRepeatedFloat(m, f, index) : r->GetFloat(m, f);
    case pb::FieldDescriptor::CPPTYPE_INT32:
      return rep ? r->GetRepeatedInt32(m, f, index) : r->GetInt32(m, f);
    case pb::FieldDescriptor::CPPTYPE_INT64:
      return static_cast<double>(rep ? r->GetRepeatedInt64(m, f, index) : r->GetInt64(m, f));
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      return rep ? r->GetRepeatedUInt32(m, f, index) : r->GetUInt32(m, f);
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return static_cast<double>(rep ? r->GetRepeatedUInt64(m, f, index) : r->GetUInt64(m, f));
    default:
      return 0.0;
  }
}

bool IsNumeric(const pb::FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
    case pb::FieldDescriptor::CPPTYPE_INT32:
    case pb::FieldDescriptor::CPPTYPE_INT64:
    case pb::FieldDescriptor::CPPTYPE_UINT32:
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return true;
    default:
      return false;
  }
}

std::string RangeRule(const options::Range& range) {
  std::ostringstream rule;
  rule << "must be";
  if (range.has_min()) rule << (range.min_exclusive() ? " > " : " >= ") << range.min();
  if (range.has_min() && range.has_max()) rule << " and";
  if (range.has_max()) rule << (range.max_exclusive() ? " < " : " <= ") << range.max();
  return rule.str();
}

bool InRange(const options::Range& range, double v) {
  if (!std::isfinite(v)) return false;
  if (range.has_min() && (range.min_exclusive() ? v <= range.min() : v < range.min())) return false;
  if (range.has_max() && (range.max_exclusive() ? v >= range.max() : v > range.max())) return false;
  return true;
}

// Walks the message against the rules of its schema; appends one line per violation.
// `here` locates the message itself, where a missing required field would have been.
// Without `required`, absent required fields pass (an override sets only what it changes).
void Check(const pb::Message& m, const pb::TextFormat::ParseInfoTree* tree,
           const std::string& origin, const std::string& here, const std::string& prefix,
           std::string* errors, bool required = true) {
  const pb::Descriptor* d = m.GetDescriptor();
  const pb::Reflection* r = m.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    const pb::FieldOptions& opts = f->options();
    const std::string name = prefix + f->name();
    const int size = f->is_repeated() ? r->FieldSize(m, f) : (r->HasField(m, f) ? 1 : 0);
    if (required && opts.GetExtension(options::required) && size == 0) {
      *errors += here + ": field '" + name + "': is required but missing\n";
      continue;
    }
    if (f->is_repeated() && opts.HasExtension(options::count) && size != 0 &&
        static_cast<uint32_t>(size) != opts.GetExtension(options::count)) {
      *errors += Where(origin, tree, f, 0) + ": field '" + name + "': has " +
                 std::to_string(size) + " values, must have " +
                 std::to_string(opts.GetExtension(options::count)) + "\n";
    }
    for (int k = 0; k < size; ++k) {
      const int index = f->is_repeated() ? k : -1;
      if (IsNumeric(f) && opts.HasExtension(options::range)) {
        const double v = NumericValue(m, f, k);
        const options::Range& range = opts.GetExtension(options::range);
        if (!InRange(range, v)) {
          std::ostringstream value;
          value << v;
          *errors += Where(origin, tree, f, index) + ": field '" + name +
                     (f->is_repeated() ? "[" + std::to_string(k) + "]" : "") +
                     "' = " + value.str() + ": " + RangeRule(range) + "\n";
        }
      }
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING &&
          opts.GetExtension(options::non_empty)) {
        const std::string s = f->is_repeated() ? r->GetRepeatedString(m, f, k) : r->GetString(m, f);
        if (s.empty()) {
          *errors += Where(origin, tree, f, index) + ": field '" + name + "': must not be empty\n";
        }
      }
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        const pb::Message& sub =
            f->is_repeated() ? r->GetRepeatedMessage(m, f, k) : r->GetMessage(m, f);
        const pb::TextFormat::ParseInfoTree* subtree =
            tree != nullptr ? tree->GetTreeForNested(f, index) : nullptr;
        Check(sub, subtree, origin, Where(origin, tree, f, index),
              name + (f->is_repeated() ? "[" + std::to_string(k) + "]" : "") + ".", errors,
              required);
      }
    }
  }
}

}  // namespace

struct SourceMap::Impl {
  std::string origin;
  const pb::Descriptor* descriptor = nullptr;
  pb::TextFormat::ParseInfoTree tree;
};

SourceMap::SourceMap() = default;
SourceMap::~SourceMap() = default;
SourceMap::SourceMap(SourceMap&&) noexcept = default;
SourceMap& SourceMap::operator=(SourceMap&&) noexcept = default;

std::string SourceMap::Where(const std::string& field_path) const {
  if (impl_ == nullptr) return "";
  const pb::TextFormat::ParseInfoTree* tree = &impl_->tree;
  const pb::Descriptor* d = impl_->descriptor;
  std::stringstream parts(field_path);
  std::string part;
  std::getline(parts, part, '.');
  while (true) {
    // "name" or "name[k]"
    int index = -1;
    const auto bracket = part.find('[');
    if (bracket != std::string::npos) index = std::atoi(part.c_str() + bracket + 1);
    const pb::FieldDescriptor* f = d->FindFieldByName(part.substr(0, bracket));
    if (f == nullptr) return impl_->origin;
    if (f->is_repeated() && index < 0) index = 0;
    if (!std::getline(parts, part, '.')) return config::Where(impl_->origin, tree, f, index);
    if (f->message_type() == nullptr) return impl_->origin;
    tree = tree->GetTreeForNested(f, index);
    d = f->message_type();
    if (tree == nullptr) return impl_->origin;
  }
}

void ParseConfig(const std::string& text, const std::string& origin, pb::Message* message,
                 SourceMap* where) {
  Collector collector(origin);
  auto impl = std::make_unique<SourceMap::Impl>();
  impl->origin = origin;
  impl->descriptor = message->GetDescriptor();
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&collector);
  parser.WriteLocationsTo(&impl->tree);
  // Unknown fields are errors (the parser's default: AllowUnknownField stays false).
  if (!parser.ParseFromString(text, message)) {
    throw ConfigError("invalid configuration:\n" + collector.text());
  }
  std::string errors;
  Check(*message, &impl->tree, origin, origin, "", &errors);
  if (!errors.empty()) throw ConfigError("invalid configuration:\n" + errors);
  if (where != nullptr) where->impl_ = std::move(impl);
}

void MergeOverride(const pb::Message& from, pb::Message* to) {
  // MergeFrom sets scalars and appends repeated fields: clear those first so that they are
  // replaced, and take singular messages out of it to merge them field by field.
  std::unique_ptr<pb::Message> rest(from.New());
  rest->CopyFrom(from);
  std::vector<const pb::FieldDescriptor*> fields;
  from.GetReflection()->ListFields(from, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    if (f->is_repeated()) {
      to->GetReflection()->ClearField(to, f);
    } else if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      MergeOverride(from.GetReflection()->GetMessage(from, f),
                    to->GetReflection()->MutableMessage(to, f));
      rest->GetReflection()->ClearField(rest.get(), f);
    }
  }
  to->MergeFrom(*rest);
}

void ApplyOverride(const std::string& text, const std::string& origin, pb::Message* message) {
  Collector collector(origin);
  pb::TextFormat::ParseInfoTree tree;
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&collector);
  parser.WriteLocationsTo(&tree);
  std::unique_ptr<pb::Message> change(message->New());
  if (!parser.ParseFromString(text, change.get())) {
    throw ConfigError("invalid configuration override:\n" + collector.text());
  }
  std::string errors;
  Check(*change, &tree, origin, origin, "", &errors, /*required=*/false);
  if (!errors.empty()) throw ConfigError("invalid configuration override:\n" + errors);
  MergeOverride(*change, message);
}

void LoadConfig(const std::string& path, const std::vector<std::string>& overrides,
                pb::Message* message, SourceMap* where) {
  LoadConfig(path, message, where);
  for (std::size_t i = 0; i < overrides.size(); ++i) {
    ApplyOverride(overrides[i], "--set #" + std::to_string(i + 1), message);
  }
}

void LoadConfig(const std::string& path, pb::Message* message, SourceMap* where) {
  const auto refuse = [&](const std::string& why) {
    return ConfigError("invalid configuration:\n" + path + ": " + why + " (" +
                       message->GetDescriptor()->full_name() + " expected)\n");
  };
  // A directory or a device would be read as nothing (every default) or without end.
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw refuse("cannot open the file for reading");
  if (std::filesystem::is_directory(status)) throw refuse("is a directory, not a configuration file");
  if (!std::filesystem::is_regular_file(status)) throw refuse("is not a regular file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > kMaxConfigBytes) {
    throw refuse("larger than " + std::to_string(kMaxConfigBytes) + " bytes: not a configuration file");
  }
  std::ifstream in(path);
  if (!in) throw refuse("cannot open the file for reading");
  std::stringstream buffer;
  buffer << in.rdbuf();
  ParseConfig(buffer.str(), path, message, where);
}

}  // namespace harrier::config
