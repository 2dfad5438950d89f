#pragma once
// A tiny git-style argument layer for the gestalt CLI: each subcommand declares its options,
// gets --help for free, and bad arguments become one clear line and exit code 2.
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace gestalt::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Option {
  std::string name;     // without leading --
  std::string metavar;  // empty for a flag
  std::string help;
  std::string default_value;
};

class Args {
public:
  Args(std::string command, std::string summary) : command_(std::move(command)), summary_(std::move(summary)) {}
  Args& positional(const std::string& name, const std::string& help, bool required = true) {
    positionals_.push_back({name, help, required});
    return *this;
  }
  Args& option(const std::string& name, const std::string& metavar, const std::string& help, const std::string& def = "") {
    options_.push_back({name, metavar, help, def});
    return *this;
  }
  Args& flag(const std::string& name, const std::string& help) {
    options_.push_back({name, "", help, ""});
    return *this;
  }

  /// Parses argv; returns false when --help was printed.
  bool parse(int argc, char** argv) {
    std::size_t pos_index = 0;
    for (int i = 0; i < argc; ++i) {
      std::string a = argv[i];
      if (a == "--help" || a == "-h") {
        print_help();
        return false;
      }
      if (a.rfind("--", 0) == 0) {
        std::string name = a.substr(2), value;
        const auto eq = name.find('=');
        bool has_value = false;
        if (eq != std::string::npos) {
          value = name.substr(eq + 1);
          name = name.substr(0, eq);
          has_value = true;
        }
        const Option* o = find(name);
        if (!o) throw UsageError("unknown option --" + name + " (see gestalt " + command_ + " --help)");
        if (o->metavar.empty()) {
          if (has_value) throw UsageError("option --" + name + " takes no value");
          values_[name] = "1";
        } else {
          if (!has_value) {
            if (i + 1 >= argc) throw UsageError("option --" + name + " needs a value " + o->metavar);
            value = argv[++i];
          }
          values_[name] = value;
        }
      } else {
        if (pos_index >= positionals_.size()) throw UsageError("unexpected argument '" + a + "' (see gestalt " + command_ + " --help)");
        values_[positionals_[pos_index++].name] = a;
      }
    }
    for (std::size_t k = pos_index; k < positionals_.size(); ++k)
      if (positionals_[k].required) throw UsageError("missing argument " + positionals_[k].name + " (see gestalt " + command_ + " --help)");
    return true;
  }

  bool has(const std::string& name) const { return values_.count(name) > 0; }
  std::string get(const std::string& name) const {
    auto it = values_.find(name);
    if (it != values_.end()) return it->second;
    if (const Option* o = find(name)) return o->default_value;
    return {};
  }
  long get_int(const std::string& name) const {
    const std::string s = get(name);
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0') throw UsageError("option --" + name + " expects an integer, got '" + s + "'");
    return v;
  }
  double get_double(const std::string& name) const {
    const std::string s = get(name);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') throw UsageError("option --" + name + " expects a number, got '" + s + "'");
    return v;
  }

  void print_help() const {
    std::string usage = "usage: gestalt " + command_;
    for (const auto& p : positionals_) usage += p.required ? " " + p.name : " [" + p.name + "]";
    if (!options_.empty()) usage += " [options]";
    std::printf("%s\n\n%s\n", usage.c_str(), summary_.c_str());
    if (!positionals_.empty()) {
      std::printf("\narguments:\n");
      for (const auto& p : positionals_) std::printf("  %-22s %s\n", p.name.c_str(), p.help.c_str());
    }
    std::printf("\noptions:\n");
    for (const auto& o : options_) {
      std::string lhs = "--" + o.name + (o.metavar.empty() ? "" : " " + o.metavar);
      std::string h = o.help + (o.default_value.empty() ? "" : " (default " + o.default_value + ")");
      std::printf("  %-22s %s\n", lhs.c_str(), h.c_str());
    }
    std::printf("  %-22s %s\n", "--help", "show this help");
  }

private:
  struct Positional {
    std::string name, help;
    bool required;
  };
  const Option* find(const std::string& name) const {
    for (const auto& o : options_)
      if (o.name == name) return &o;
    return nullptr;
  }
  std::string command_, summary_;
  std::vector<Positional> positionals_;
  std::vector<Option> options_;
  std::map<std::string, std::string> values_;
};

}  // namespace gestalt::cli
