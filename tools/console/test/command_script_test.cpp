#include "command_script.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include <stdexcept>
#include <string>

namespace harrier::console {
namespace {

Command Parsed(const std::string& line) {
  std::string error;
  const std::optional<Command> c = ParseCommand(line, &error);
  EXPECT_TRUE(c.has_value()) << line << ": " << error;
  return c.value_or(Command{});
}

std::string Refusal(const std::string& line) {
  std::string error;
  EXPECT_FALSE(ParseCommand(line, &error).has_value()) << line;
  return error;
}

TEST(CommandScriptTest, ChangesMakeVersionsAndTargetsDoNot) {
  ConsoleState s;
  EXPECT_FALSE(Apply(Parsed("target -3 0.5"), &s));
  EXPECT_TRUE(s.target_set);
  EXPECT_EQ(s.target_x_m, -3.0);
  EXPECT_EQ(s.customization.version, 0u);
  EXPECT_TRUE(Apply(Parsed("set fxb_bounds 0 4   # a damaged flap"), &s));
  EXPECT_TRUE(Apply(Parsed("circle -3 0 0.3"), &s));
  EXPECT_TRUE(Apply(Parsed("set mass_kg 2.53"), &s));
  // Then each version holds every override in force so far
  EXPECT_EQ(s.customization.version, 3u);
  ASSERT_TRUE(s.customization.fxb_bounds.has_value());
  EXPECT_EQ(s.customization.fxb_bounds->max_n, 4.0);
  ASSERT_EQ(s.customization.circles.size(), 1u);
  EXPECT_EQ(*s.customization.mass_kg, 2.53);
  // And clearing drops them
  EXPECT_TRUE(Apply(Parsed("clear regions"), &s));
  EXPECT_TRUE(s.customization.circles.empty());
  EXPECT_TRUE(s.customization.fxb_bounds.has_value());
  EXPECT_TRUE(Apply(Parsed("clear all"), &s));
  EXPECT_FALSE(s.customization.fxb_bounds.has_value());
  EXPECT_FALSE(s.customization.mass_kg.has_value());
  EXPECT_EQ(s.customization.version, 5u);
}

TEST(CommandScriptTest, BadLinesNameWhatIsWrong) {
  EXPECT_EQ(Refusal("set mas 2"), "unknown field 'mas'");
  EXPECT_EQ(Refusal("set fxb_bounds 4"), "set fxb_bounds: 1 values, expected 2");
  EXPECT_EQ(Refusal("circle 1 x 2"), "'x' is not a number");
  EXPECT_NE(Refusal("fly home").find("unknown command 'fly'"), std::string::npos);
  EXPECT_EQ(Refusal("clear regions now"), "clear regions: unexpected 'now'");
  EXPECT_EQ(Refusal("   # only a comment"), "");
}

TEST(CommandScriptTest, NumbersAreDecimalAndWholeOrSpelledOut) {
  EXPECT_EQ(Refusal("target 0x10 0"), "'0x10' is not a number");  // not 16 m
  EXPECT_EQ(Refusal("target 1.5m 0"), "'1.5m' is not a number");
  EXPECT_EQ(Refusal("set mass_kg 2,2"), "'2,2' is not a number");
  EXPECT_EQ(Refusal("set mass_kg 1e999"), "'1e999' is not a number");
  EXPECT_EQ(Parsed("target -1.5 .25").values, std::vector<double>({-1.5, 0.25}));
  EXPECT_EQ(Parsed("set horizon_s 2e0").values, std::vector<double>({2.0}));
  EXPECT_TRUE(std::isnan(Parsed("set q_diag nan 15 4 1 3 0.3").values[0]));  // for the planners to refuse
  EXPECT_THROW(ParseProfile("0x2 target 0 0\n", "p"), std::invalid_argument);
}

TEST(CommandScriptTest, AProfileIsTimedAndOrdered) {
  const std::vector<Command> p = ParseProfile("# damage then a region\n"
                                              "2.0 set fxb_bounds 0 4\n"
                                              "\n"
                                              "3.5 box -2 -1 -0.5 0.5\n",
                                              "p.txt");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].at_s, 2.0);
  EXPECT_EQ(p[1].kind, Command::Kind::kBox);
  const auto refused = [](const std::string& text, const std::string& want) {
    try {
      ParseProfile(text, "p.txt");
      ADD_FAILURE() << text;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), want);
    }
  };
  refused("2 set mass_kg 2\n1 set mass_kg 3\n", "p.txt:2: time 1 s is before the previous line's");
  refused("soon set mass_kg 2\n", "p.txt:1: 'soon' is not a time [s] >= 0");
  refused("1 set mass_kg\n", "p.txt:1: set mass_kg: 0 values, expected 1");
  refused("4\n", "p.txt:1: a time without a command");
}

}  // namespace
}  // namespace harrier::console

namespace harrier::console {
namespace {

TEST(CommandScriptTest, ForwardFlightSticksAreAMissionAndTargetReturnsToHover) {
  ConsoleState s;
  std::string error;
  const std::optional<Command> c = ParseCommand("forward 4.5 -0.2", &error);
  ASSERT_TRUE(c) << error;
  EXPECT_EQ(c->kind, Command::Kind::kForward);
  EXPECT_FALSE(Apply(*c, &s));  // no customization version
  EXPECT_EQ(s.customization.version, 0u);
  EXPECT_TRUE(s.forward_flight);
  EXPECT_EQ(s.forward_velocity_mps, 4.5);
  EXPECT_EQ(s.forward_z_m, -0.2);
  EXPECT_FALSE(Apply(*ParseCommand("target 3 0", &error), &s));
  EXPECT_FALSE(s.forward_flight);
  EXPECT_FALSE(ParseCommand("forward 4", &error));
  EXPECT_NE(error.find("forward: 1 values, expected 2"), std::string::npos) << error;
}

}  // namespace
}  // namespace harrier::console
