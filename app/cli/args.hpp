#pragma once
// The sub-commands' view of the project's one option parser (cubedagger/options/options.hpp): usage
// lines and messages start with "cubedagger <command>".

#include <functional>
#include <iostream>
#include <string>
#include <utility>

#include "cubedagger/options/options.hpp"
#include "cubedagger/study/interrupt.hpp"

namespace cubedagger::study {

using options::parse_double;
using options::parse_int;
using options::UsageError;

class ArgParser : public options::ArgParser {
 public:
  /// `command` is the sub-command, e.g. "run".
  ArgParser(const std::string& command, std::string summary)
      : options::ArgParser("cubedagger " + command, std::move(summary)) {}
};

/// Run a sub-command body, turning exceptions into messages and exit codes: UsageError -> 2 with
/// a hint to --help, Interrupted (Ctrl-C) -> 130, any other std::exception -> 1. `command` is
/// e.g. "run".
inline int guarded(const std::string& command, const std::function<int()>& body) {
  return options::guarded("cubedagger " + command, [&] {
    try {
      return body();
    } catch (const study::Interrupted& e) {
      std::cerr << "cubedagger " << command << ": interrupted: " << e.what() << "\n";
      return study::kInterruptedExitCode;
    }
  });
}

}  // namespace cubedagger::study
