// Configuration in Protobuf text format, validated once at start.
//
// Every rule that concerns one field is stated in the schema with the options of
// common/config/options.proto; rules that relate several fields are given as a check function.
// All problems of a file are collected and thrown together as one ConfigError, each naming the
// file, line, column, field path and reason, so that a node never starts on a half-read file.
#pragma once

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace google::protobuf {
class Message;
}

namespace asparagus {

// A configuration that cannot be used; what() lists every problem, one per line, as
// "file:line:column: field.path: reason".
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The problems found in one configuration. Cross-field checks report through it, naming the
// message and field at fault so that the report carries its line.
class ConfigProblems {
 public:
  ConfigProblems(std::string source, const google::protobuf::Message& root);
  ~ConfigProblems();
  ConfigProblems(const ConfigProblems&) = delete;
  ConfigProblems& operator=(const ConfigProblems&) = delete;

  // `at` is the root or a sub-message of it; `field` a field name of `at`, or empty for `at`.
  void Add(const google::protobuf::Message& at, std::string_view field, std::string_view reason);
  bool empty() const { return lines_.empty(); }
  // All problems, one per line.
  std::string Report() const;

 private:
  friend struct ConfigParser;
  struct Locations;
  std::string source_;
  std::unique_ptr<Locations> locations_;
  std::vector<std::string> lines_;
};

// Parses `text` into `out` and checks it; `source` names it in messages (a file path).
// Throws ConfigError with every problem found.
void ParseConfig(std::string_view text, const std::string& source, google::protobuf::Message* out,
                 const std::function<void(ConfigProblems&)>& check = {});

// Reads and parses a file; an unreadable file is a ConfigError too.
void LoadConfig(const std::string& path, google::protobuf::Message* out,
                const std::function<void(ConfigProblems&)>& check = {});

template <class T>
T LoadConfig(const std::string& path,
             const std::function<void(const T&, ConfigProblems&)>& check = {}) {
  T config;
  LoadConfig(path, &config, [&](ConfigProblems& problems) {
    if (check) check(config, problems);
  });
  return config;
}

template <class T>
T ParseConfig(std::string_view text, const std::string& source,
              const std::function<void(const T&, ConfigProblems&)>& check = {}) {
  T config;
  ParseConfig(text, source, &config, [&](ConfigProblems& problems) {
    if (check) check(config, problems);
  });
  return config;
}

// The schema's rules checked on options built in code rather than read from a file: each unset
// scalar field takes its default (the schema's, else 0), in the sub-messages present too, and the
// whole is checked as a file would be. `fields`: only these top-level fields (and what is below
// them) are checked, for a library that reads a few fields of a node's config; empty: every field.
// Empty when usable, otherwise every problem, one "what: field.path: reason" line each.
std::string ConfigRuleProblems(const google::protobuf::Message& options, const std::string& what,
                               const std::vector<std::string>& fields = {});
// Throws std::invalid_argument with ConfigRuleProblems when there are any.
void CheckConfigRules(const google::protobuf::Message& options, const std::string& what,
                      const std::vector<std::string>& fields = {});

// A path written in the config file `config_path`: absolute as given, otherwise relative to the
// folder of the config file.
std::string ResolveConfigPath(const std::string& config_path, const std::string& path);

// Exit code of a process that stops on a bad configuration.
inline constexpr int kConfigErrorExitCode = 2;

}  // namespace asparagus
