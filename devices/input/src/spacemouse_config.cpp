// SpaceMouseConfig: text form, validation and axis shaping.

#include <sys/stat.h>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "cubedagger/devices/spacemouse.hpp"

namespace cubedagger::devices {
namespace {

constexpr const char* kAxisNames[6] = {"x", "y", "z", "rx", "ry", "rz"};
constexpr const char* kKnownKeys =
    "axis_map, sign, scale, speed, full_scale, dead_zone, deadman_button";

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_words(const std::string& s) {
  std::vector<std::string> out;
  std::string word;
  for (char c : s) {
    if (c == ' ' || c == '\t' || c == ',') {
      if (!word.empty()) out.push_back(word);
      word.clear();
    } else {
      word += c;
    }
  }
  if (!word.empty()) out.push_back(word);
  return out;
}

// Locale-independent number parsing (Qt applications set LC_NUMERIC from the environment).
bool parse_double(const std::string& s, double& out) {
  const char* b = s.data();
  const char* e = b + s.size();
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e && std::isfinite(out);
}

bool parse_int(const std::string& s, int& out) {
  const char* b = s.data();
  const char* e = b + s.size();
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e;
}

std::string format_double(double v) {
  char buf[64];
  auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  if (ec != std::errc()) return "0";
  return std::string(buf, p);
}

[[noreturn]] void fail(const std::string& origin, int line, const std::string& what) {
  throw std::invalid_argument("SpaceMouse configuration " + origin + ", line " +
                              std::to_string(line) + ": " + what);
}

}  // namespace

void SpaceMouseConfig::validate() const {
  std::array<bool, 6> seen{};
  for (int i = 0; i < 6; ++i) {
    const int a = axis_map[i];
    if (a < 0 || a > 5)
      throw std::invalid_argument("axis_map entry for " + std::string(kAxisNames[i]) + " is " +
                                  std::to_string(a) + ": device axes are numbered 0 to 5");
    if (seen[a])
      throw std::invalid_argument("axis_map uses device axis " + std::to_string(a) +
                                  " twice: it must list each of 0 1 2 3 4 5 exactly once");
    seen[a] = true;
    if (sign[i] != 1.0 && sign[i] != -1.0)
      throw std::invalid_argument("sign for " + std::string(kAxisNames[i]) + " is " +
                                  format_double(sign[i]) + ": use 1 or -1");
    if (!std::isfinite(scale[i]) || scale[i] <= 0.0 || scale[i] > 100.0)
      throw std::invalid_argument("scale for " + std::string(kAxisNames[i]) + " is " +
                                  format_double(scale[i]) +
                                  ": use a positive gain up to 100 (flip the axis with sign)");
  }
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(speed[i]) || speed[i] <= 0.0 || speed[i] > 10.0)
      throw std::invalid_argument("speed for " + std::string(kAxisNames[i]) + " is " +
                                  format_double(speed[i]) +
                                  ": use a positive rate up to 10 range units per second");
  }
  if (!std::isfinite(full_scale) || full_scale <= 0.0)
    throw std::invalid_argument("full_scale is " + format_double(full_scale) +
                                ": use the raw count that should read as 1.0 (e.g. 350)");
  if (!std::isfinite(dead_zone) || dead_zone < 0.0 || dead_zone >= 1.0)
    throw std::invalid_argument("dead_zone is " + format_double(dead_zone) +
                                ": use a fraction of full scale in [0, 1), e.g. 0.05");
  if (deadman_button < -1 || deadman_button > 31)
    throw std::invalid_argument("deadman_button is " + std::to_string(deadman_button) +
                                ": use a button number 0..31, or off");
}

SpaceMouseConfig SpaceMouseConfig::parse(const std::string& text, const std::string& origin) {
  SpaceMouseConfig c;
  std::istringstream in(text);
  std::string raw_line;
  int line = 0;
  while (std::getline(in, raw_line)) {
    ++line;
    std::string l = raw_line;
    const auto hash = l.find_first_of("#;");
    if (hash != std::string::npos) l = l.substr(0, hash);
    l = trim(l);
    if (l.empty()) continue;
    if (l.front() == '[') {
      if (l != "[spacemouse]")
        fail(origin, line, "unknown section '" + l + "': the only section is [spacemouse]");
      continue;
    }
    const auto eq = l.find('=');
    if (eq == std::string::npos) fail(origin, line, "expected 'key = value', got '" + l + "'");
    const std::string key = trim(l.substr(0, eq));
    const std::string value = trim(l.substr(eq + 1));
    const auto words = split_words(value);
    auto six_numbers = [&](std::array<double, 6>& dst) {
      if (words.size() != 6)
        fail(origin, line,
             key + " needs 6 numbers (x y z rx ry rz), got " + std::to_string(words.size()));
      for (int i = 0; i < 6; ++i)
        if (!parse_double(words[i], dst[i]))
          fail(origin, line, key + ": '" + words[i] + "' is not a number");
    };
    auto one_number = [&](double& dst) {
      if (words.size() != 1 || !parse_double(words[0], dst))
        fail(origin, line, key + " needs one number, got '" + value + "'");
    };
    if (key == "axis_map") {
      if (words.size() != 6)
        fail(origin, line,
             "axis_map needs 6 device axis numbers, got " + std::to_string(words.size()));
      for (int i = 0; i < 6; ++i)
        if (!parse_int(words[i], c.axis_map[i]))
          fail(origin, line, "axis_map: '" + words[i] + "' is not an integer 0..5");
    } else if (key == "sign") {
      six_numbers(c.sign);
    } else if (key == "scale") {
      six_numbers(c.scale);
    } else if (key == "speed") {
      six_numbers(c.speed);
    } else if (key == "full_scale") {
      one_number(c.full_scale);
    } else if (key == "dead_zone") {
      one_number(c.dead_zone);
    } else if (key == "deadman_button") {
      if (value == "off" || value == "none") {
        c.deadman_button = -1;
      } else if (words.size() != 1 || !parse_int(words[0], c.deadman_button)) {
        fail(origin, line, "deadman_button needs a button number or off, got '" + value + "'");
      }
    } else {
      fail(origin, line, "unknown key '" + key + "' (known keys: " + kKnownKeys + ")");
    }
  }
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("SpaceMouse configuration " + origin + ": " + e.what());
  }
  return c;
}

SpaceMouseConfig SpaceMouseConfig::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read SpaceMouse configuration " + path);
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse(ss.str(), path);
}

std::string SpaceMouseConfig::to_text() const {
  std::ostringstream o;
  o << "# CubeDAgger Studio SpaceMouse configuration\n[spacemouse]\n";
  o << "# output axis x y z rx ry rz reads device axis:\naxis_map =";
  for (int a : axis_map) o << ' ' << a;
  o << "\nsign =";
  for (double v : sign) o << ' ' << format_double(v);
  o << "\nscale =";
  for (double v : scale) o << ' ' << format_double(v);
  o << "\n# rate control (pose-target robots): target speed at full deflection, in normalised\n"
       "# units per second (the range [-1, 1] is 2 units)\nspeed =";
  for (double v : speed) o << ' ' << format_double(v);
  o << "\n# raw counts that read as 1.0\nfull_scale = " << format_double(full_scale);
  o << "\n# fraction of full scale that reads as zero\ndead_zone = " << format_double(dead_zone);
  o << "\n# button to hold for motion, or off\ndeadman_button = ";
  if (deadman_button < 0)
    o << "off";
  else
    o << deadman_button;
  o << "\n";
  return o.str();
}

void SpaceMouseConfig::save(const std::string& path) const {
  validate();
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (ec)
    throw std::runtime_error("cannot create the directory " + parent.string() +
                             " for the SpaceMouse configuration: " + ec.message());
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot write SpaceMouse configuration " + tmp);
    f << to_text();
    f.flush();
    if (!f) throw std::runtime_error("cannot write SpaceMouse configuration " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot replace SpaceMouse configuration " + path);
  }
}

std::string default_spacemouse_config_path() {
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  if (xdg && *xdg) return std::string(xdg) + "/cubedagger-studio/spacemouse.ini";
  const char* home = std::getenv("HOME");
  if (home && *home) return std::string(home) + "/.config/cubedagger-studio/spacemouse.ini";
  return "";
}

SpaceMouseConfig load_spacemouse_config_or_defaults(const std::string& path, std::string* error) {
  if (error) error->clear();
  struct stat st {};
  if (path.empty() || ::stat(path.c_str(), &st) != 0) return {};
  try {
    return SpaceMouseConfig::load(path);
  } catch (const std::exception& e) {
    if (error)
      *error = std::string(e.what()) + ". Using the default SpaceMouse settings; the file was " +
               "left unchanged: fix or delete it.";
    return {};
  }
}

std::array<double, 6> shape_spacemouse_axes(const SpaceMouseConfig& config,
                                            const std::array<int, 6>& raw) {
  std::array<double, 6> out{};
  const double dz = config.dead_zone;
  for (int i = 0; i < 6; ++i) {
    const double v = raw[config.axis_map[i]] / config.full_scale;
    const double a = std::abs(v);
    double shaped = a <= dz ? 0.0 : (a - dz) / (1.0 - dz);
    if (v < 0) shaped = -shaped;
    out[i] = std::clamp(shaped * config.sign[i] * config.scale[i], -1.0, 1.0);
  }
  return out;
}

}  // namespace cubedagger::devices
