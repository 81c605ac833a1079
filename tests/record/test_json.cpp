// JSON of session metadata and run folders: strict parsing, valid UTF-8, and numbers that do not
// depend on the C locale (the studio runs under the user's locale, e.g. de_DE with a decimal
// comma).

#include <gtest/gtest.h>

#include <clocale>
#include <cmath>
#include <limits>
#include <locale>
#include <string>

#include "cubedagger/record/json.hpp"
#include "cubedagger/record/session_config.hpp"

namespace cubedagger::record {
namespace {

bool rejects(const std::string& text) {
  try {
    json_parse(text, "t");
    return false;
  } catch (const std::runtime_error& e) {
    return std::string(e.what()).find("t: invalid JSON at offset") == 0;
  }
}

TEST(Json, RejectsWhatRfc8259Rejects) {
  EXPECT_TRUE(rejects("0x10"));
  EXPECT_TRUE(rejects("-inf"));
  EXPECT_TRUE(rejects("[01]"));
  EXPECT_TRUE(rejects("NaN"));
  EXPECT_TRUE(rejects("\"a\tb\""));  // a raw tab inside a string
  EXPECT_TRUE(rejects("\"\x01\""));
  EXPECT_TRUE(rejects(R"("\u12")"));
  EXPECT_TRUE(rejects(R"("\uZZZZ")"));
  EXPECT_TRUE(rejects(R"("\ud800")"));      // a lone high surrogate
  EXPECT_TRUE(rejects(R"("\udc00x")"));     // a lone low surrogate
  EXPECT_TRUE(rejects(R"({"a": [1, 2,)"));  // truncated
  EXPECT_TRUE(rejects(R"({"a": 1} trailing)"));
  EXPECT_TRUE(rejects("[1,]"));
  EXPECT_TRUE(rejects(""));
  EXPECT_FALSE(rejects(R"({"a": [1, -2.5e3, true, null, "x"]})"));
}

TEST(Json, SurrogatePairsBecomeValidUtf8) {
  const Json j = json_parse(R"("\ud83d\ude00 \u00e9")");
  EXPECT_EQ(j.get<std::string>(), "\xF0\x9F\x98\x80 \xC3\xA9");
}

TEST(Json, InvalidUtf8IsReplacedWhenWritten) {
  const std::string text = json_dump(Json{{"path", std::string("a\xFF"
                                                               "b")}});
  EXPECT_EQ(text,
            "{\"path\":\"a\xEF\xBF\xBD"
            "b\"}");
  EXPECT_NO_THROW(json_parse(text));
}

TEST(Json, NumbersReadBackBitForBitAndNonFiniteOnesAsStrings) {
  for (double v : {0.1, 1.0 / 3.0, 1e-300, -123456789.123456789, 0.0}) {
    const Json back = json_parse(json_dump(json_value(v)));
    EXPECT_EQ(json_number(back), v);
  }
  EXPECT_EQ(json_dump(json_value(HUGE_VAL)), "\"inf\"");
  EXPECT_TRUE(std::isinf(json_number(json_parse("\"-inf\""))));
  EXPECT_TRUE(std::isnan(json_number(json_parse("\"nan\""))));
  EXPECT_EQ(json_int(json_parse("3.0"), "n"), 3);  // older files wrote integers as doubles
  EXPECT_THROW(json_int(json_parse("3.5"), "n"), std::runtime_error);
  EXPECT_THROW(json_int(json_parse("18446744073709551615"), "n"), std::runtime_error);
}

TEST(Json, TypeErrorsNameTheMember) {
  try {
    json_number(json_parse("\"big\""), "method.sigma_bar");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "method.sigma_bar: expected a JSON number, found string");
  }
  EXPECT_TRUE(json_member(json_parse("[1]"), "a").is_null());
  EXPECT_TRUE(json_member(json_parse("{}"), "a").is_null());
}

// The locale is installed by scripts/install-deps.sh (locales, de_DE.UTF-8 generated): if it
// is missing the test fails rather than skipping, so that a decimal comma cannot slip through.
class GermanLocale : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* got = std::setlocale(LC_ALL, "de_DE.UTF-8");
    ASSERT_NE(got, nullptr) << "the locale de_DE.UTF-8 is not installed; run "
                               "scripts/install-deps.sh (it generates it with the locales package)";
    std::locale::global(std::locale("de_DE.UTF-8"));
    ASSERT_STREQ(std::localeconv()->decimal_point, ",");
  }
  void TearDown() override {
    std::locale::global(std::locale::classic());
    std::setlocale(LC_ALL, "C");
  }
};

TEST_F(GermanLocale, WritesAndReadsDecimalPoints) {
  EngineConfig c;
  c.optimizer.lr = 0.001;
  c.control_period_s = 0.05;
  const std::string text = json_dump(engine_config_json(c));
  EXPECT_NE(text.find("\"lr\":0.001"), std::string::npos) << text;
  EXPECT_EQ(text.find("0,0"), std::string::npos) << text;
  const EngineConfig d = engine_config_from_json(json_parse(text));
  EXPECT_EQ(d.optimizer.lr, 0.001);
  EXPECT_EQ(d.control_period_s, 0.05);
  EXPECT_EQ(json_number(json_parse("[2.5]")[0]), 2.5);
}

TEST(EngineConfigJson, KeepsTheInputNormalisation) {
  EngineConfig c;
  c.normalization = InputNormalization::kNone;
  c.normalization_std_floor = 0.02;
  const EngineConfig d = engine_config_from_json(json_parse(json_dump(engine_config_json(c))));
  EXPECT_EQ(d.normalization, InputNormalization::kNone);
  EXPECT_EQ(d.normalization_std_floor, 0.02);
  // A session written before the choice was recorded was fitted at every epoch.
  Json old = engine_config_json(c);
  old.erase("normalization");
  old.erase("normalization_std_floor");
  EXPECT_EQ(engine_config_from_json(old).normalization, InputNormalization::kEveryEpoch);
  Json bad = engine_config_json(c);
  bad["normalization"] = "sometimes";
  try {
    engine_config_from_json(bad);
    ADD_FAILURE() << "an unknown normalisation was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("normalization: unknown name 'sometimes'"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("every-epoch"), std::string::npos) << e.what();
  }
}

TEST(EngineConfigJson, KeepsTheLossAndThePassesPerEpisode) {
  EngineConfig c;
  c.nll_beta = 1;
  c.epochs_per_episode = 10;
  const EngineConfig d = engine_config_from_json(json_parse(json_dump(engine_config_json(c))));
  EXPECT_EQ(d.nll_beta, 1.0);
  EXPECT_EQ(d.epochs_per_episode, 10);
  // A session written before they were recorded: the paper's Gaussian NLL and one pass.
  Json old = engine_config_json(c);
  old.erase("nll_beta");
  old.erase("epochs_per_episode");
  EXPECT_EQ(engine_config_from_json(old).nll_beta, 0.0);
  EXPECT_EQ(engine_config_from_json(old).epochs_per_episode, 1);
}

}  // namespace
}  // namespace cubedagger::record
