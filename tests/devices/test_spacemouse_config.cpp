// SpaceMouse configuration: text form, validation messages, load-or-defaults, axis shaping.

#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "cubedagger/devices/spacemouse.hpp"

using namespace cubedagger::devices;

namespace {

std::string temp_path(const std::string& name) {
  return "/tmp/cubedagger_test_" + std::to_string(::getpid()) + "_" + name;
}

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

// The message of the exception parse() throws for `text`, or "" if it does not throw.
std::string parse_error(const std::string& text) {
  try {
    SpaceMouseConfig::parse(text, "test.ini");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(SpaceMouseConfig, RoundTripsThroughTextAndFile) {
  SpaceMouseConfig c;
  c.axis_map = {2, 0, 1, 5, 3, 4};
  c.sign = {-1, 1, 1, -1, 1, 1};
  c.scale = {0.5, 1, 2.25, 1, 1, 3};
  c.full_scale = 512;
  c.dead_zone = 0.125;
  c.deadman_button = 1;
  c.speed = {0.25, 0.5, 1, 2, 0.125, 10};
  const SpaceMouseConfig d = SpaceMouseConfig::parse(c.to_text());
  EXPECT_EQ(d.speed, c.speed);
  EXPECT_THROW(SpaceMouseConfig::parse("speed = 1 1 1 1 1 0"), std::invalid_argument);
  EXPECT_THROW(SpaceMouseConfig::parse("speed = 1 1 1 1 1 11"), std::invalid_argument);
  EXPECT_THROW(SpaceMouseConfig::parse("speed = 1 1"), std::invalid_argument);
  EXPECT_EQ(d.axis_map, c.axis_map);
  EXPECT_EQ(d.sign, c.sign);
  EXPECT_EQ(d.scale, c.scale);
  EXPECT_EQ(d.full_scale, c.full_scale);
  EXPECT_EQ(d.dead_zone, c.dead_zone);
  EXPECT_EQ(d.deadman_button, 1);

  const std::string path = temp_path("roundtrip.ini");
  c.save(path);
  const SpaceMouseConfig e = SpaceMouseConfig::load(path);
  EXPECT_EQ(e.axis_map, c.axis_map);
  EXPECT_EQ(e.deadman_button, 1);
  std::remove(path.c_str());

  SpaceMouseConfig off;
  EXPECT_NE(off.to_text().find("deadman_button = off"), std::string::npos);
  EXPECT_EQ(SpaceMouseConfig::parse(off.to_text()).deadman_button, -1);
}

TEST(SpaceMouseConfig, CommentsSectionsAndPartialFilesAreAccepted) {
  const auto c = SpaceMouseConfig::parse(
      "# comment\n[spacemouse]\n  dead_zone = 0.1   ; trailing comment\n\nsign = -1,1,1,1,1,-1\n");
  EXPECT_DOUBLE_EQ(c.dead_zone, 0.1);
  EXPECT_DOUBLE_EQ(c.sign[0], -1.0);
  EXPECT_DOUBLE_EQ(c.sign[5], -1.0);
  EXPECT_DOUBLE_EQ(c.full_scale, 350.0);  // not given: default
}

TEST(SpaceMouseConfig, MalformedInputNamesTheLineAndTheFix) {
  std::string m = parse_error("dead_zone = 0.1\nvelocity = 3\n");
  EXPECT_NE(m.find("test.ini, line 2"), std::string::npos) << m;
  EXPECT_NE(m.find("unknown key 'velocity'"), std::string::npos) << m;
  EXPECT_NE(m.find("known keys"), std::string::npos) << m;

  m = parse_error("dead_zone 0.1\n");
  EXPECT_NE(m.find("expected 'key = value'"), std::string::npos) << m;

  m = parse_error("scale = 1 1 1\n");
  EXPECT_NE(m.find("needs 6 numbers"), std::string::npos) << m;

  m = parse_error("scale = 1 1 x 1 1 1\n");
  EXPECT_NE(m.find("'x' is not a number"), std::string::npos) << m;

  m = parse_error("axis_map = 0 1 2 3 4 4\n");
  EXPECT_NE(m.find("device axis 4 twice"), std::string::npos) << m;

  m = parse_error("axis_map = 0 1 2 3 4 9\n");
  EXPECT_NE(m.find("numbered 0 to 5"), std::string::npos) << m;

  m = parse_error("sign = 1 1 1 1 1 0.5\n");
  EXPECT_NE(m.find("use 1 or -1"), std::string::npos) << m;

  m = parse_error("dead_zone = 1.5\n");
  EXPECT_NE(m.find("dead_zone is 1.5"), std::string::npos) << m;

  m = parse_error("full_scale = -3\n");
  EXPECT_NE(m.find("full_scale"), std::string::npos) << m;

  m = parse_error("deadman_button = left\n");
  EXPECT_NE(m.find("button number or off"), std::string::npos) << m;

  m = parse_error("deadman_button = 40\n");
  EXPECT_NE(m.find("0..31"), std::string::npos) << m;

  m = parse_error("[robot]\n");
  EXPECT_NE(m.find("unknown section"), std::string::npos) << m;

  // The decimal point is '.', whatever the locale.
  m = parse_error("dead_zone = 0,1\n");
  EXPECT_NE(m.find("needs one number"), std::string::npos) << m;
}

TEST(SpaceMouseConfig, MalformedFileGivesDefaultsAMessageAndIsNotOverwritten) {
  const std::string path = temp_path("bad.ini");
  const std::string bad = "dead_zone = 0.2\nscale = 1 1\n";
  {
    std::ofstream f(path);
    f << bad;
  }
  std::string error;
  const SpaceMouseConfig c = load_spacemouse_config_or_defaults(path, &error);
  EXPECT_DOUBLE_EQ(c.dead_zone, SpaceMouseConfig{}.dead_zone);
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find("line 2"), std::string::npos) << error;
  EXPECT_NE(error.find("default"), std::string::npos) << error;
  EXPECT_EQ(read_file(path), bad);
  std::remove(path.c_str());

  // A missing file is not an error: first run.
  const SpaceMouseConfig d = load_spacemouse_config_or_defaults(temp_path("missing.ini"), &error);
  EXPECT_TRUE(error.empty()) << error;
  EXPECT_EQ(d.axis_map, SpaceMouseConfig{}.axis_map);

  EXPECT_THROW(SpaceMouseConfig::load(temp_path("missing.ini")), std::runtime_error);
}

TEST(SpaceMouseConfig, DefaultPathFollowsXdgAndSaveCreatesTheDirectory) {
  const std::string dir = temp_path("xdg");
  ::setenv("XDG_CONFIG_HOME", dir.c_str(), 1);
  const std::string p = default_spacemouse_config_path();
  EXPECT_EQ(p, dir + "/cubedagger-studio/spacemouse.ini");
  SpaceMouseConfig c;
  c.deadman_button = 2;
  c.save(p);
  EXPECT_EQ(SpaceMouseConfig::load(p).deadman_button, 2);
  std::remove(p.c_str());
  ::rmdir((dir + "/cubedagger-studio").c_str());
  ::rmdir(dir.c_str());
  ::unsetenv("XDG_CONFIG_HOME");
  EXPECT_NE(default_spacemouse_config_path().find(".config/cubedagger-studio/spacemouse.ini"),
            std::string::npos);
}

TEST(SpaceMouseConfig, ShapingAppliesMapSignDeadZoneScaleAndClamp) {
  SpaceMouseConfig c;
  c.full_scale = 100;
  c.dead_zone = 0.2;
  c.axis_map = {5, 4, 3, 2, 1, 0};
  c.sign = {1, -1, 1, 1, 1, 1};
  c.scale = {1, 1, 1, 1, 10, 1};
  // raw: x=10 (inside the dead zone), y=60, z=-100, rx=20 (edge), ry=100, rz=-60
  const auto a = shape_spacemouse_axes(c, {10, 60, -100, 20, 100, -60});
  EXPECT_DOUBLE_EQ(a[0], -0.5);  // rz=-60 -> (0.6-0.2)/0.8
  EXPECT_DOUBLE_EQ(a[1], -1.0);  // ry=100 -> 1, sign -1
  EXPECT_DOUBLE_EQ(a[2], 0.0);   // rx=20 on the dead-zone edge
  EXPECT_DOUBLE_EQ(a[3], -1.0);  // z
  EXPECT_DOUBLE_EQ(a[4], 1.0);   // y=60 -> 0.5 * 10, clamped
  EXPECT_DOUBLE_EQ(a[5], 0.0);   // x=10 inside the dead zone
}

TEST(SpaceMouseConfig, InvalidConfigurationIsRefusedByTheDevice) {
  SpaceMouseConfig c;
  c.dead_zone = -0.1;
  EXPECT_THROW(SpaceMouse mouse(c), std::invalid_argument);
  SpaceMouse mouse;
  EXPECT_THROW(mouse.set_config(c), std::invalid_argument);
  EXPECT_DOUBLE_EQ(mouse.config().dead_zone, SpaceMouseConfig{}.dead_zone);
}

}  // namespace

namespace {

TEST(DeviceStatus, HealthNames) {
  EXPECT_STREQ(to_string(Health::kOk), "ok");
  EXPECT_STREQ(to_string(Health::kConnecting), "connecting");
  EXPECT_STREQ(to_string(Health::kDisconnected), "disconnected");
  EXPECT_STREQ(to_string(Health::kFailed), "failed");
  EXPECT_TRUE((DeviceStatus{Health::kOk, ""}.ok()));
  EXPECT_FALSE(DeviceStatus{}.ok());
}

}  // namespace
