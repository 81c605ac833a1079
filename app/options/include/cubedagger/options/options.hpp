#pragma once
// The one command-line parser of the project's programs (the `cubedagger` sub-commands and the
// device tools): `--name value`, `--name=value`, flags and positional arguments, with generated
// --help text (which help2man turns into the manual pages) and errors that name the bad argument.

#include <cstdint>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace cubedagger::options {

/// A mistake in the command line (exit code 2). The message names the argument and the fix.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ArgParser {
 public:
  /// `program` is what the usage line starts with, e.g. "cubedagger run" or
  /// "cubedagger-sim-score".
  ArgParser(std::string program, std::string summary);

  /// An option taking a value. An empty default means "not set" unless `required`.
  ArgParser& option(const std::string& name, const std::string& value_name, const std::string& help,
                    const std::string& default_value = "", bool required = false);
  /// A boolean flag (no value).
  ArgParser& flag(const std::string& name, const std::string& help);
  /// A positional argument, in order of declaration.
  ArgParser& positional(const std::string& name, const std::string& help, bool required = true);
  /// Free text printed after the option list in --help.
  ArgParser& epilog(const std::string& text);

  /// Parse; returns false when --help was asked for (the usage is then printed to stdout).
  /// Throws UsageError on unknown options, missing values or missing required arguments.
  bool parse(const std::vector<std::string>& args);

  std::string usage() const;
  const std::string& program() const { return program_; }

  /// True when the option was given on the command line or has a non-empty default.
  bool has(const std::string& name) const;
  /// True when the option was given explicitly on the command line.
  bool given(const std::string& name) const;
  bool flag_set(const std::string& name) const;
  std::string get(const std::string& name) const;
  /// Typed getters; throw UsageError naming the option when the value is not a number in range.
  long long get_int(const std::string& name, long long min_value, long long max_value) const;
  double get_double(const std::string& name, double min_value, double max_value) const;
  /// One of `choices` (matched exactly); UsageError naming the option and the choices otherwise.
  std::string get_choice(const std::string& name, const std::vector<std::string>& choices) const;
  /// Comma-separated list ("a,b,c"); empty entries are refused.
  std::vector<std::string> get_list(const std::string& name) const;

 private:
  struct Spec {
    std::string name, value_name, help, default_value;
    bool is_flag = false;
    bool required = false;
  };
  struct Positional {
    std::string name, help;
    bool required = true;
  };
  const Spec* find(const std::string& name) const;

  std::string program_, summary_, epilog_;
  std::vector<Spec> specs_;
  std::vector<Positional> positionals_;
  std::map<std::string, std::string> values_;
  std::map<std::string, bool> flags_;
};

/// Run a program's body, turning exceptions into messages and exit codes: UsageError -> 2 with a
/// hint to --help, any other std::exception -> 1. `program` is e.g. "cubedagger run".
int guarded(const std::string& program, const std::function<int()>& body);

/// A program's main(): parses `argv[1..argc)` with `p`, then runs `body`, both inside guarded().
/// Returns 0 after --help (printed to standard output), 2 on a usage error, else body's result.
int run_main(ArgParser& p, int argc, char** argv, const std::function<int()>& body);

/// Parse a whole string as a number; false when it is not one (no partial parses).
bool parse_int(const std::string& text, long long& out);
bool parse_double(const std::string& text, double& out);

}  // namespace cubedagger::options
