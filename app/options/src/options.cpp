#include "cubedagger/options/options.hpp"

#include <cctype>
#include <charconv>
#include <iostream>
#include <sstream>
#include <system_error>

namespace cubedagger::options {

ArgParser::ArgParser(std::string program, std::string summary)
    : program_(std::move(program)), summary_(std::move(summary)) {}

ArgParser& ArgParser::option(const std::string& name, const std::string& value_name,
                             const std::string& help, const std::string& default_value,
                             bool required) {
  specs_.push_back({name, value_name, help, default_value, false, required});
  return *this;
}

ArgParser& ArgParser::flag(const std::string& name, const std::string& help) {
  specs_.push_back({name, "", help, "", true, false});
  return *this;
}

ArgParser& ArgParser::positional(const std::string& name, const std::string& help, bool required) {
  positionals_.push_back({name, help, required});
  return *this;
}

ArgParser& ArgParser::epilog(const std::string& text) {
  epilog_ = text;
  return *this;
}

const ArgParser::Spec* ArgParser::find(const std::string& name) const {
  for (const auto& s : specs_) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

bool ArgParser::parse(const std::vector<std::string>& args) {
  std::size_t next_positional = 0;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << usage();
      return false;
    }
    if (arg.size() > 2 && arg.compare(0, 2, "--") == 0) {
      std::string name = arg.substr(2);
      std::string value;
      bool inline_value = false;
      if (auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        inline_value = true;
      }
      const Spec* spec = find(name);
      if (!spec) throw UsageError("unknown option '--" + name + "'");
      if (spec->is_flag) {
        if (inline_value) throw UsageError("option '--" + name + "' takes no value");
        flags_[name] = true;
        continue;
      }
      if (!inline_value) {
        if (i + 1 >= args.size()) {
          throw UsageError("option '--" + name + "' needs a value (" + spec->value_name + ")");
        }
        value = args[++i];
      }
      values_[name] = value;
      continue;
    }
    if (arg.size() > 1 && arg[0] == '-' && !(std::isdigit(static_cast<unsigned char>(arg[1])))) {
      throw UsageError("unknown option '" + arg + "' (options are spelled --name)");
    }
    if (next_positional >= positionals_.size()) {
      throw UsageError("unexpected argument '" + arg + "'");
    }
    values_[positionals_[next_positional++].name] = arg;
  }
  for (const auto& p : positionals_) {
    if (p.required && !values_.count(p.name)) {
      throw UsageError("missing argument " + p.name);
    }
  }
  for (const auto& s : specs_) {
    if (s.required && !values_.count(s.name)) {
      throw UsageError("missing option --" + s.name + " " + s.value_name);
    }
  }
  return true;
}

std::string ArgParser::usage() const {
  std::ostringstream o;
  o << "Usage: " << program_;
  for (const auto& p : positionals_)
    o << (p.required ? " " : " [") << p.name << (p.required ? "" : "]");
  o << " [options]\n\n" << summary_ << "\n";
  if (!positionals_.empty()) {
    o << "\nArguments:\n";
    for (const auto& p : positionals_) o << "  " << p.name << "\n      " << p.help << "\n";
  }
  o << "\nOptions:\n";
  for (const auto& s : specs_) {
    o << "  --" << s.name;
    if (!s.is_flag) o << " " << s.value_name;
    o << "\n      " << s.help;
    if (s.required) o << " (required)";
    if (!s.default_value.empty()) o << " [default: " << s.default_value << "]";
    o << "\n";
  }
  o << "  --help\n      Print this help and exit.\n";
  if (!epilog_.empty()) o << "\n" << epilog_ << "\n";
  return o.str();
}

bool ArgParser::has(const std::string& name) const {
  if (values_.count(name)) return true;
  const Spec* s = find(name);
  return s && !s->default_value.empty();
}

bool ArgParser::given(const std::string& name) const {
  return values_.count(name) > 0 || flags_.count(name) > 0;
}

bool ArgParser::flag_set(const std::string& name) const { return flags_.count(name) > 0; }

std::string ArgParser::get(const std::string& name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  if (const Spec* s = find(name)) return s->default_value;
  for (const auto& p : positionals_) {
    if (p.name == name) return "";
  }
  throw std::logic_error("ArgParser: undeclared option " + name);
}

namespace {
// The number's text without the leading '+' that strtod and strtoll accept (from_chars takes a
// sign only as '-'); nullptr when what follows cannot start a number.
const char* unsigned_start(const std::string& text) {
  const char* b = text.data();
  if (*b == '+') ++b;
  return (*b == '+' || *b == '-') && b != text.data() ? nullptr : b;
}
}  // namespace

// std::from_chars reads the C locale's numbers whatever the process's locale is (strtod stops
// at the '.' of "0.5" under a locale with a decimal comma).
bool parse_int(const std::string& text, long long& out) {
  if (text.empty()) return false;
  const char* b = unsigned_start(text);
  if (!b) return false;
  const char* e = text.data() + text.size();
  const auto [p, ec] = std::from_chars(b, e, out, 10);
  return ec == std::errc() && p == e;
}

bool parse_double(const std::string& text, double& out) {
  if (text.empty()) return false;
  const char* b = unsigned_start(text);
  if (!b) return false;
  const char* e = text.data() + text.size();
  const auto [p, ec] = std::from_chars(b, e, out, std::chars_format::general);
  return ec == std::errc() && p == e;
}

long long ArgParser::get_int(const std::string& name, long long min_value,
                             long long max_value) const {
  const std::string text = get(name);
  long long v = 0;
  if (!parse_int(text, v)) {
    throw UsageError("--" + name + " expects an integer, got '" + text + "'");
  }
  if (v < min_value || v > max_value) {
    throw UsageError("--" + name + " must be between " + std::to_string(min_value) + " and " +
                     std::to_string(max_value) + ", got " + text);
  }
  return v;
}

double ArgParser::get_double(const std::string& name, double min_value, double max_value) const {
  const std::string text = get(name);
  double v = 0;
  if (!parse_double(text, v)) {
    throw UsageError("--" + name + " expects a number, got '" + text + "'");
  }
  if (!(v >= min_value && v <= max_value)) {
    std::ostringstream o;
    o << "--" << name << " must be between " << min_value << " and " << max_value << ", got "
      << text;
    throw UsageError(o.str());
  }
  return v;
}

std::vector<std::string> ArgParser::get_list(const std::string& name) const {
  std::vector<std::string> out;
  const std::string text = get(name);
  std::size_t start = 0;
  while (start <= text.size()) {
    auto comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    std::string item = text.substr(start, comma - start);
    if (item.empty()) throw UsageError("--" + name + " has an empty entry in '" + text + "'");
    out.push_back(item);
    start = comma + 1;
  }
  return out;
}

std::string ArgParser::get_choice(const std::string& name,
                                  const std::vector<std::string>& choices) const {
  const std::string value = get(name);
  for (const auto& c : choices)
    if (value == c) return value;
  std::string list;
  for (std::size_t i = 0; i < choices.size(); ++i)
    list += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
  throw UsageError("--" + name + " must be " + list + ", not '" + value + "'");
}

int guarded(const std::string& program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    std::cerr << program << ": error: " << e.what() << "\n"
              << "Try '" << program << " --help'.\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << program << ": error: " << e.what() << "\n";
    return 1;
  }
}

int run_main(ArgParser& p, int argc, char** argv, const std::function<int()>& body) {
  const std::vector<std::string> args(argv + (argc > 0 ? 1 : 0), argv + argc);
  return guarded(p.program(), [&] { return p.parse(args) ? body() : 0; });
}

}  // namespace cubedagger::options
