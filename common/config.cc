#include "common/config.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/message.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "common/config/options.pb.h"

namespace asparagus {
namespace {

namespace pb = google::protobuf;

struct Location {
  std::string path;  // "camera[1].intrinsics"
  int line = -1;     // 0-based; -1 when the file does not state it
  int column = -1;
};

class CollectErrors : public pb::io::ErrorCollector {
 public:
  explicit CollectErrors(std::vector<std::string>* lines, const std::string& source)
      : lines_(lines), source_(source) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    lines_->push_back(source_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) +
                      ": " + message);
  }
  void AddWarning(int line, pb::io::ColumnNumber column, const std::string& message) override {
    AddError(line, column, "warning treated as error: " + message);
  }

 private:
  std::vector<std::string>* lines_;
  const std::string& source_;
};

std::string FormatNumber(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

struct ConfigProblems::Locations {
  std::map<const pb::Message*, Location> messages;
  // (message, field) -> location of that field's first occurrence.
  std::map<std::pair<const pb::Message*, const pb::FieldDescriptor*>, Location> fields;
};

ConfigProblems::ConfigProblems(std::string source, const pb::Message& root)
    : source_(std::move(source)), locations_(std::make_unique<Locations>()) {
  locations_->messages[&root] = Location{"", -1, -1};  // the file as a whole: no line
}

ConfigProblems::~ConfigProblems() = default;

void ConfigProblems::Add(const pb::Message& at, std::string_view field, std::string_view reason) {
  Location where;
  auto m = locations_->messages.find(&at);
  if (m != locations_->messages.end()) where = m->second;
  std::string path = where.path;
  if (!field.empty()) {
    const pb::FieldDescriptor* fd = at.GetDescriptor()->FindFieldByName(std::string(field));
    auto f = locations_->fields.find({&at, fd});
    if (f != locations_->fields.end()) where = f->second;
    path = path.empty() ? std::string(field) : path + "." + std::string(field);
  }
  std::string line = source_;
  if (where.line >= 0) {
    line += ":" + std::to_string(where.line + 1) + ":" + std::to_string(where.column + 1);
  }
  line += ": " + (path.empty() ? std::string("(file)") : path) + ": " + std::string(reason);
  lines_.push_back(std::move(line));
}

std::string ConfigProblems::Report() const {
  std::string out;
  for (const std::string& l : lines_) out += l + "\n";
  return out;
}

// Walks a parsed message with its parse-location tree: records where every sub-message and field
// stands, and checks the field options of options.proto.
struct ConfigParser {
  ConfigProblems& problems;
  // When not empty, the top-level fields walked (CheckConfigRules' `fields`); the others are skipped.
  const std::vector<std::string>* only = nullptr;

  void Walk(const pb::Message& msg, const pb::TextFormat::ParseInfoTree* tree,
            const std::string& path) {
    const pb::Descriptor* desc = msg.GetDescriptor();
    const pb::Reflection* refl = msg.GetReflection();
    for (int i = 0; i < desc->field_count(); ++i) {
      const pb::FieldDescriptor* fd = desc->field(i);
      if (path.empty() && only != nullptr && !only->empty() &&
          std::find(only->begin(), only->end(), fd->name()) == only->end()) {
        continue;
      }
      const pb::FieldOptions& opt = fd->options();
      const std::string name = path.empty() ? fd->name() : path + "." + fd->name();
      if (tree != nullptr) {
        pb::TextFormat::ParseLocation loc = tree->GetLocation(fd, fd->is_repeated() ? 0 : -1);
        if (loc.line >= 0) problems.locations_->fields[{&msg, fd}] = Location{name, loc.line, loc.column};
      }
      if (fd->is_repeated()) {
        const int n = refl->FieldSize(msg, fd);
        if (opt.HasExtension(config::min_count) &&
            n < static_cast<int>(opt.GetExtension(config::min_count))) {
          problems.Add(msg, fd->name(), "needs at least " +
                                            std::to_string(opt.GetExtension(config::min_count)) +
                                            " entries, has " + std::to_string(n));
        }
        if (opt.HasExtension(config::max_count) &&
            n > static_cast<int>(opt.GetExtension(config::max_count))) {
          problems.Add(msg, fd->name(), "takes at most " +
                                            std::to_string(opt.GetExtension(config::max_count)) +
                                            " entries, has " + std::to_string(n));
        }
        for (int k = 0; k < n; ++k) CheckValue(msg, fd, k, tree, name + "[" + std::to_string(k) + "]");
      } else if (refl->HasField(msg, fd)) {
        CheckValue(msg, fd, -1, tree, name);
      } else if (opt.GetExtension(config::required)) {
        problems.Add(msg, fd->name(), "required field is missing");
      }
    }
  }

  void CheckValue(const pb::Message& msg, const pb::FieldDescriptor* fd, int index,
                  const pb::TextFormat::ParseInfoTree* tree, const std::string& name) {
    const pb::Reflection* refl = msg.GetReflection();
    const pb::FieldOptions& opt = fd->options();
    auto fail = [&](const std::string& reason) {
      // Repeated elements are reported with their index, at their own line.
      if (index < 0) {
        problems.Add(msg, fd->name(), reason);
        return;
      }
      Location where{name, -1, -1};
      if (tree != nullptr) {
        pb::TextFormat::ParseLocation loc = tree->GetLocation(fd, index);
        where.line = loc.line;
        where.column = loc.column;
      }
      std::string line = problems.source_;
      if (where.line >= 0) {
        line += ":" + std::to_string(where.line + 1) + ":" + std::to_string(where.column + 1);
      }
      problems.lines_.push_back(line + ": " + name + ": " + reason);
    };

    if (fd->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      const pb::Message& sub = index < 0 ? refl->GetMessage(msg, fd) : refl->GetRepeatedMessage(msg, fd, index);
      const pb::TextFormat::ParseInfoTree* sub_tree =
          tree != nullptr ? tree->GetTreeForNested(fd, index < 0 ? -1 : index) : nullptr;
      Location loc{name, -1, -1};
      if (tree != nullptr) {
        pb::TextFormat::ParseLocation l = tree->GetLocation(fd, index < 0 ? -1 : index);
        loc.line = l.line;
        loc.column = l.column;
      }
      problems.locations_->messages[&sub] = loc;
      Walk(sub, sub_tree, name);
      return;
    }
    if (fd->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING) {
      const std::string v = index < 0 ? refl->GetString(msg, fd) : refl->GetRepeatedString(msg, fd, index);
      if (opt.GetExtension(config::non_empty) && v.empty()) fail("must not be empty");
      return;
    }
    if (fd->cpp_type() == pb::FieldDescriptor::CPPTYPE_ENUM) {
      const int v = index < 0 ? refl->GetEnumValue(msg, fd) : refl->GetRepeatedEnumValue(msg, fd, index);
      if (v == 0 && opt.GetExtension(config::required)) fail("must be set to a value other than " + fd->enum_type()->value(0)->name());
      return;
    }
    double v = 0;
    switch (fd->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_DOUBLE:
        v = index < 0 ? refl->GetDouble(msg, fd) : refl->GetRepeatedDouble(msg, fd, index);
        break;
      case pb::FieldDescriptor::CPPTYPE_FLOAT:
        v = index < 0 ? refl->GetFloat(msg, fd) : refl->GetRepeatedFloat(msg, fd, index);
        break;
      case pb::FieldDescriptor::CPPTYPE_INT32:
        v = index < 0 ? refl->GetInt32(msg, fd) : refl->GetRepeatedInt32(msg, fd, index);
        break;
      case pb::FieldDescriptor::CPPTYPE_INT64:
        v = static_cast<double>(index < 0 ? refl->GetInt64(msg, fd) : refl->GetRepeatedInt64(msg, fd, index));
        break;
      case pb::FieldDescriptor::CPPTYPE_UINT32:
        v = index < 0 ? refl->GetUInt32(msg, fd) : refl->GetRepeatedUInt32(msg, fd, index);
        break;
      case pb::FieldDescriptor::CPPTYPE_UINT64:
        v = static_cast<double>(index < 0 ? refl->GetUInt64(msg, fd) : refl->GetRepeatedUInt64(msg, fd, index));
        break;
      default:
        return;  // bool: nothing to check
    }
    if (!std::isfinite(v)) {
      fail("must be a finite number");
      return;
    }
    if (opt.HasExtension(config::min) && v < opt.GetExtension(config::min)) {
      fail("must be >= " + FormatNumber(opt.GetExtension(config::min)) + ", got " + FormatNumber(v));
    }
    if (opt.HasExtension(config::max) && v > opt.GetExtension(config::max)) {
      fail("must be <= " + FormatNumber(opt.GetExtension(config::max)) + ", got " + FormatNumber(v));
    }
    if (opt.HasExtension(config::gt) && !(v > opt.GetExtension(config::gt))) {
      fail("must be > " + FormatNumber(opt.GetExtension(config::gt)) + ", got " + FormatNumber(v));
    }
  }
};

void ParseConfig(std::string_view text, const std::string& source, pb::Message* out,
                 const std::function<void(ConfigProblems&)>& check) {
  std::vector<std::string> syntax;
  CollectErrors collector(&syntax, source);
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&collector);
  pb::TextFormat::ParseInfoTree tree;
  parser.WriteLocationsTo(&tree);
  // Partial: missing fields are reported by our own walk, with their paths, not by the parser.
  parser.AllowPartialMessage(true);
  out->Clear();
  if (!parser.ParseFromString(std::string(text), out)) {
    std::string report;
    for (const std::string& l : syntax) report += l + "\n";
    if (report.empty()) report = source + ": cannot be parsed as " + out->GetTypeName() + "\n";
    throw ConfigError(report);
  }
  ConfigProblems problems(source, *out);
  ConfigParser{problems}.Walk(*out, &tree, "");
  // Cross-field checks only see a message whose single fields are sound.
  if (problems.empty() && check) check(problems);
  if (!problems.empty()) throw ConfigError(problems.Report());
}

void LoadConfig(const std::string& path, pb::Message* out,
                const std::function<void(ConfigProblems&)>& check) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open the configuration file\n");
  std::stringstream buffer;
  buffer << in.rdbuf();
  ParseConfig(buffer.str(), path, out, check);
}

namespace {

// Every unset scalar field of `m` and of its present sub-messages at its default (strings and
// messages stay unset: a file must state them).
void FillDefaults(pb::Message* m) {
  const pb::Descriptor* d = m->GetDescriptor();
  const pb::Reflection* r = m->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (f->is_repeated()) {
        for (int k = 0; k < r->FieldSize(*m, f); ++k) FillDefaults(r->MutableRepeatedMessage(m, f, k));
      } else if (r->HasField(*m, f)) {
        FillDefaults(r->MutableMessage(m, f));
      }
      continue;
    }
    if (f->is_repeated() || r->HasField(*m, f)) continue;
    switch (f->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_DOUBLE: r->SetDouble(m, f, f->default_value_double()); break;
      case pb::FieldDescriptor::CPPTYPE_FLOAT: r->SetFloat(m, f, f->default_value_float()); break;
      case pb::FieldDescriptor::CPPTYPE_INT32: r->SetInt32(m, f, f->default_value_int32()); break;
      case pb::FieldDescriptor::CPPTYPE_INT64: r->SetInt64(m, f, f->default_value_int64()); break;
      case pb::FieldDescriptor::CPPTYPE_UINT32: r->SetUInt32(m, f, f->default_value_uint32()); break;
      case pb::FieldDescriptor::CPPTYPE_UINT64: r->SetUInt64(m, f, f->default_value_uint64()); break;
      case pb::FieldDescriptor::CPPTYPE_BOOL: r->SetBool(m, f, f->default_value_bool()); break;
      case pb::FieldDescriptor::CPPTYPE_ENUM: r->SetEnum(m, f, f->default_value_enum()); break;
      default: break;  // strings: a file must state them too
    }
  }
}

}  // namespace

std::string ConfigRuleProblems(const pb::Message& options, const std::string& what,
                               const std::vector<std::string>& fields) {
  std::unique_ptr<pb::Message> filled(options.New());
  filled->CopyFrom(options);
  FillDefaults(filled.get());
  ConfigProblems problems(what, *filled);
  ConfigParser parser{problems, &fields};
  parser.Walk(*filled, nullptr, "");
  return problems.Report();
}

void CheckConfigRules(const pb::Message& options, const std::string& what, const std::vector<std::string>& fields) {
  const std::string problems = ConfigRuleProblems(options, what, fields);
  if (!problems.empty()) throw std::invalid_argument(problems);
}

std::string ResolveConfigPath(const std::string& config_path, const std::string& path) {
  std::filesystem::path p(path);
  if (p.is_absolute()) return path;
  return (std::filesystem::path(config_path).parent_path() / p).lexically_normal().string();
}

}  // namespace asparagus
