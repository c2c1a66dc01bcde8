#include "harrier/config/config.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "test/test_config.pb.h"

namespace harrier::config {
namespace {

// Returns the ConfigError text for `text`, or "" if it parsed.
std::string ErrorOf(const std::string& text) {
  harrier::test::TestConfig config;
  try {
    ParseConfig(text, "cfg.pbtxt", &config);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigTest, AcceptsAValidFile) {
  EXPECT_EQ(ErrorOf("must: 1 rate_hz: 200 name: 'a' vec: [0, 0.5, -1] inner { gain: 3 }"), "");
}

TEST(ConfigTest, RefusesUnknownFieldWithLine) {
  const std::string e = ErrorOf("must: 1\nrate_hz: 200\nrat_hz: 3\n");
  EXPECT_NE(e.find("cfg.pbtxt:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("rat_hz"), std::string::npos) << e;
}

TEST(ConfigTest, RefusesWrongType) {
  const std::string e = ErrorOf("must: 1\nrate_hz: \"fast\"\n");
  EXPECT_NE(e.find("cfg.pbtxt:2:"), std::string::npos) << e;
}

TEST(ConfigTest, RefusesOutOfRangeNamingFieldValueAndRule) {
  const std::string e = ErrorOf("must: 1\n\nrate_hz: 5000\n");
  EXPECT_NE(e.find("cfg.pbtxt:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("'rate_hz' = 5000"), std::string::npos) << e;
  EXPECT_NE(e.find("<= 2000"), std::string::npos) << e;
}

TEST(ConfigTest, RefusesExclusiveBoundAndNestedField) {
  EXPECT_NE(ErrorOf("must: 1 rate_hz: 0").find("> 0"), std::string::npos);
  const std::string e = ErrorOf("must: 1\ninner {\n  gain: -2\n}\n");
  EXPECT_NE(e.find("cfg.pbtxt:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("'inner.gain' = -2"), std::string::npos) << e;
}

TEST(ConfigTest, RefusesNonFiniteValues) {
  EXPECT_NE(ErrorOf("must: 1 rate_hz: nan").find("rate_hz"), std::string::npos);
  EXPECT_NE(ErrorOf("must: 1 rate_hz: inf").find("rate_hz"), std::string::npos);
}

TEST(ConfigTest, RefusesSyntaxError) {
  const std::string e = ErrorOf("must: 1\ninner { gain: 1\n");
  EXPECT_NE(e.find("cfg.pbtxt:"), std::string::npos) << e;
  EXPECT_FALSE(e.empty());
}

TEST(ConfigTest, RefusesMissingRequiredAndWrongCountAndEmptyString) {
  EXPECT_NE(ErrorOf("rate_hz: 1").find("'must': is required"), std::string::npos);
  EXPECT_NE(ErrorOf("must: 1 vec: [0, 0]").find("has 2 values, must have 3"), std::string::npos);
  EXPECT_NE(ErrorOf("must: 1 vec: [0, 0, 2]").find("'vec[2]' = 2"), std::string::npos);
  EXPECT_NE(ErrorOf("must: 1 name: ''").find("must not be empty"), std::string::npos);
}

TEST(ConfigTest, MissingRequiredFieldOfARepeatedMessageNamesWhereThatMessageIs) {
  const std::string e = ErrorOf("must: 1\nitem { key: 'a' }\n  item { }\n");
  EXPECT_NE(e.find("cfg.pbtxt:3:3: field 'item[1].key': is required but missing"),
            std::string::npos)
      << e;
}

TEST(ConfigTest, SourceMapLocatesNestedAndRepeatedFields) {
  harrier::test::TestConfig config;
  SourceMap where;
  ParseConfig("must: 1\nitem { key: 'a' }\nitem {\n  key: 'b'\n  inner { gain: 2 }\n}\n",
              "cfg.pbtxt", &config, &where);
  EXPECT_EQ(where.Where("must"), "cfg.pbtxt:1:1");
  EXPECT_EQ(where.Where("item[0].key"), "cfg.pbtxt:2:8");
  EXPECT_EQ(where.Where("item[1]"), "cfg.pbtxt:3:1");
  EXPECT_EQ(where.Where("item[1].key"), "cfg.pbtxt:4:3");
  EXPECT_EQ(where.Where("item[1].inner.gain"), "cfg.pbtxt:5:11");
  // Not written, or not a field: the file alone.
  EXPECT_EQ(where.Where("rate_hz"), "cfg.pbtxt");
  EXPECT_EQ(where.Where("item[0].inner.gain"), "cfg.pbtxt");
  EXPECT_EQ(where.Where("no_such_field"), "cfg.pbtxt");
  EXPECT_EQ(SourceMap().Where("must"), "");
}

TEST(ConfigTest, RefusesMissingFile) {
  harrier::test::TestConfig config;
  try {
    LoadConfig("/nonexistent/harrier.pbtxt", &config);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/harrier.pbtxt: cannot open"),
              std::string::npos);
  }
}

// A directory or a device is not a configuration of defaults, and an endless file is not read.
TEST(ConfigTest, RefusesADirectoryADeviceAndAHugeFile) {
  const auto error_of = [](const std::string& path) -> std::string {
    harrier::test::TestConfig config;
    try {
      LoadConfig(path, &config);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of(::testing::TempDir()).find("is a directory"), std::string::npos);
  EXPECT_NE(error_of("/dev/null").find("is not a regular file"), std::string::npos);
  EXPECT_NE(error_of("/dev/zero").find("is not a regular file"), std::string::npos);
  const std::string huge = ::testing::TempDir() + "/harrier_config_huge.pbtxt";
  {
    std::ofstream out(huge);
    out << "must: 1\n" << std::string(kMaxConfigBytes, '#');
  }
  EXPECT_NE(error_of(huge).find("larger than"), std::string::npos);
  std::remove(huge.c_str());
}

TEST(ConfigTest, LoadsFromFile) {
  const std::string path = ::testing::TempDir() + "/harrier_config_test.pbtxt";
  std::ofstream(path) << "must: 2\nrate_hz: 100\n";
  const auto config = LoadConfigOrThrow<harrier::test::TestConfig>(path);
  EXPECT_EQ(config.rate_hz(), 100);
  std::remove(path.c_str());
}

harrier::test::TestConfig Parsed(const std::string& text) {
  harrier::test::TestConfig config;
  ParseConfig(text, "cfg.pbtxt", &config);
  return config;
}

TEST(ConfigOverrideTest, ReplacesScalarsAndWholeRepeatedFieldsAndMergesNestedMessages) {
  harrier::test::TestConfig config = Parsed(
      "must: 1 rate_hz: 200 name: 'a' vec: [0, 0.5, -1] inner { gain: 3 } "
      "item { key: 'x' } item { key: 'y' }");
  ApplyOverride("rate_hz: 50 vec: [1, 1, 1] item { key: 'z' }", "--set #1", &config);
  EXPECT_EQ(config.rate_hz(), 50);
  EXPECT_EQ(config.name(), "a");  // not named: kept
  ASSERT_EQ(config.vec_size(), 3);
  EXPECT_EQ(config.vec(0), 1);  // replaced, not appended
  ASSERT_EQ(config.item_size(), 1);
  EXPECT_EQ(config.item(0).key(), "z");
  EXPECT_EQ(config.inner().gain(), 3);
  ApplyOverride("inner { }", "--set #2", &config);
  EXPECT_EQ(config.inner().gain(), 3);  // an empty nested message changes nothing
}

TEST(ConfigOverrideTest, NestedMessageChangesOnlyTheFieldsItNames) {
  harrier::test::TestConfig config = Parsed("must: 1 item { key: 'k' inner { gain: 2 } }");
  ApplyOverride("inner { gain: 4 }", "--set #1", &config);
  EXPECT_EQ(config.inner().gain(), 4);
  EXPECT_EQ(config.must(), 1);
  EXPECT_EQ(config.item(0).inner().gain(), 2);
}

TEST(ConfigOverrideTest, RefusesWhatTheSchemaRefusesNamingTheOverride) {
  harrier::test::TestConfig config = Parsed("must: 1");
  const auto error_of = [&](const std::string& text) -> std::string {
    try {
      ApplyOverride(text, "--set #3", &config);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of("rate_hz: 5000").find("--set #3:1:1: field 'rate_hz' = 5000"),
            std::string::npos)
      << error_of("rate_hz: 5000");
  EXPECT_NE(error_of("rat_hz: 3").find("--set #3:1:"), std::string::npos);
  EXPECT_NE(error_of("vec: [0]").find("has 1 values, must have 3"), std::string::npos);
  EXPECT_NE(error_of("inner { gain: 11 }").find("'inner.gain' = 11"), std::string::npos);
  EXPECT_EQ(error_of("count: 4"), "");  // a required field need not be repeated
  EXPECT_EQ(config.count(), 4u);
  EXPECT_FALSE(config.has_rate_hz());  // a refused override changes nothing
}

TEST(ConfigOverrideTest, LoadConfigAppliesOverridesInOrder) {
  const std::string path = ::testing::TempDir() + "/harrier_config_override.pbtxt";
  std::ofstream(path) << "must: 2\nrate_hz: 100\n";
  const auto config =
      LoadConfigOrThrow<harrier::test::TestConfig>(path, {"rate_hz: 10", "rate_hz: 20 count: 1"});
  EXPECT_EQ(config.rate_hz(), 20);
  EXPECT_EQ(config.count(), 1u);
  EXPECT_EQ(config.must(), 2);
  try {
    LoadConfigOrThrow<harrier::test::TestConfig>(path, {"rate_hz: 10", "rate_hz: -1"});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--set #2"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace harrier::config
