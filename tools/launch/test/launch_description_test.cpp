#include "launch_description.hpp"

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "harrier/config/config.hpp"
#include "planner_config.pb.h"

namespace harrier::launch {
namespace {

namespace fs = std::filesystem;

// LoadLaunch's ConfigError text for `path`, or "" when it loads.
std::string LoadError(const std::string& path) {
  try {
    LoadLaunch(path);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

config::Launch Parse(const std::string& text) {
  config::Launch launch;
  config::ParseConfig(text, "test.pbtxt", &launch);
  return launch;
}

class LaunchFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / ("harrier_launch_" + std::to_string(getpid()));
    fs::create_directories(dir_ / "scenarios" / "s");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& relative, const std::string& text) {
    const fs::path path = dir_ / relative;
    std::ofstream(path) << text;
    return path.string();
  }
  fs::path dir_;
};

TEST(OverlayTest, MergesProcessesByNameAddsRemovesAndMergesTheRest) {
  const config::Launch base = Parse(
      "process { name: 'io' executable: 'io_bridge' config: '/d/io.pbtxt' realtime_priority: 30 }"
      "process { name: 'pa' executable: 'planner' config: '/d/p.pbtxt' set: 'ownership_strength: 20'"
      "          args: ['--x'] }"
      "process { name: 'pb' executable: 'planner' config: '/d/p.pbtxt' }"
      "duration_s: 25 mission { target_x_m: 1 target_z_m: 2 }"
      "fault { at_s: 1 process: 'pa' action: 'KILL' }");
  const config::Launch overlay = Parse(
      "base: 'x' remove_process: 'pb'"
      "process { name: 'pa' set: 'horizon_s: 2' args: ['--y'] realtime_priority: 2 }"
      "process { name: 'console' executable: 'harrier_console' }"
      "duration_s: 12 mission { target_z_m: -1 }"
      "fault { at_s: 3 process: 'pa' action: 'FAIL' }");
  const config::Launch out = Overlay(base, overlay, "overlay.pbtxt");
  EXPECT_FALSE(out.has_base());
  EXPECT_EQ(out.remove_process_size(), 0);
  ASSERT_EQ(out.process_size(), 3);
  EXPECT_EQ(out.process(0).name(), "io");
  EXPECT_EQ(out.process(0).realtime_priority(), 30u);
  const config::Process& pa = out.process(1);
  EXPECT_EQ(pa.executable(), "planner");
  EXPECT_EQ(pa.config(), "/d/p.pbtxt");
  EXPECT_EQ(pa.realtime_priority(), 2u);
  ASSERT_EQ(pa.set_size(), 2);
  EXPECT_EQ(pa.set(0), "ownership_strength: 20");
  EXPECT_EQ(pa.set(1), "horizon_s: 2");
  ASSERT_EQ(pa.args_size(), 2);
  EXPECT_EQ(out.process(2).name(), "console");
  EXPECT_EQ(out.duration_s(), 12);
  EXPECT_EQ(out.mission().target_x_m(), 1);
  EXPECT_EQ(out.mission().target_z_m(), -1);
  EXPECT_EQ(out.fault_size(), 2);
}

TEST(OverlayTest, RefusesRemovingAProcessTheBaseHasNot) {
  const config::Launch base = Parse("process { name: 'io' executable: 'io_bridge' }");
  try {
    Overlay(base, Parse("remove_process: 'planner_c'"), "o.pbtxt");
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("o.pbtxt: remove_process: the base has no process named "
                                         "'planner_c'"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(LaunchFiles, ResolvesPathsAgainstTheFileThatNamesThem) {
  Write("stack.launch.pbtxt",
        "process { name: 'pa' executable: 'planner' config: 'p.pbtxt' }"
        "process { name: 'x' executable: 'tools/run' }");
  const std::string overlay = Write(
      "scenarios/s/launch.pbtxt",
      "base: '../../stack.launch.pbtxt'"
      "process { name: 'console' executable: 'harrier_console' config: 'console.profile' }");
  const config::Launch out = LoadLaunch(overlay);
  ASSERT_EQ(out.process_size(), 3);
  EXPECT_EQ(out.process(0).config(), (dir_ / "p.pbtxt").string());
  EXPECT_EQ(out.process(1).executable(), (dir_ / "tools/run").string());
  EXPECT_EQ(out.process(2).executable(), "harrier_console");  // a bare name: from bin/
  EXPECT_EQ(out.process(2).config(), (dir_ / "scenarios/s/console.profile").string());
}

TEST_F(LaunchFiles, RefusesALoopAMissingBaseAndANameUsedTwice) {
  const std::string a = Write("a.pbtxt", "base: 'b.pbtxt' process { name: 'x' executable: 'e' }");
  Write("b.pbtxt", "base: 'a.pbtxt'");
  EXPECT_NE(LoadError(a).find("the chain of bases loops"), std::string::npos) << LoadError(a);
  const std::string c = Write("c.pbtxt", "base: 'none.pbtxt'");
  EXPECT_NE(LoadError(c).find("none.pbtxt: cannot open"), std::string::npos) << LoadError(c);
  const std::string d = Write("d.pbtxt", "process { name: 'x' executable: 'e' } "
                                         "process { name: 'x' executable: 'f' }");
  EXPECT_NE(LoadError(d).find("process name 'x' is used twice"), std::string::npos);
  const std::string self = Write("self.pbtxt", "base: 'self.pbtxt'");
  EXPECT_NE(LoadError(self).find("loops"), std::string::npos);
  const std::string e = Write("e.pbtxt", "process { name: 'x' }");
  EXPECT_NE(LoadError(e).find("process 'x': field 'executable' is required"), std::string::npos);
}

TEST_F(LaunchFiles, EffectiveConfigIsTheFileWithItsSetsInOrder) {
  const std::string p = Write("p.pbtxt", "horizon_s: 3 ownership_strength: 20 r_diag: [1, 2]");
  config::Process process;
  process.set_executable("/opt/bin/planner");
  process.set_config(p);
  process.add_set("horizon_s: 2");
  const auto message = EffectiveConfig(process, {"r_diag: [5, 6]"});
  ASSERT_NE(message, nullptr);
  const auto& planner = dynamic_cast<const config::Planner&>(*message);
  EXPECT_EQ(planner.horizon_s(), 2);
  EXPECT_EQ(planner.ownership_strength(), 20u);
  ASSERT_EQ(planner.r_diag_size(), 2);
  EXPECT_EQ(planner.r_diag(0), 5);
  process.set_executable("harrier_console");
  EXPECT_EQ(EffectiveConfig(process), nullptr);
}

TEST_F(LaunchFiles, RefusesAnEmptyOrDirectoryBaseANameTwiceInOneFileAndANonCriticalControlLoop) {
  Write("p.pbtxt", "horizon_s: 3");
  const std::string base = Write("base.pbtxt",
                                 "process { name: \"planner_a\" executable: \"planner\" config: \"p.pbtxt\" }\n"
                                 "process { name: \"tracker\" executable: \"tracker\" }\n");
  EXPECT_NE(LoadError(Write("empty_base.pbtxt", "base: \"\"")).find("field 'base': empty"), std::string::npos);
  EXPECT_NE(LoadError(Write("dir_base.pbtxt", "base: \"scenarios\"")).find("is a directory"), std::string::npos);
  const std::string twice = Write("twice.pbtxt", "base: \"base.pbtxt\"\n"
                                                 "process { name: \"planner_a\" set: \"horizon_s: 2\" }\n"
                                                 "process { name: \"planner_a\" set: \"horizon_s: 4\" }\n");
  EXPECT_NE(LoadError(twice).find("process name 'planner_a' is used twice"), std::string::npos);
  const std::string careless = Write("careless.pbtxt", "base: \"base.pbtxt\"\n"
                                                       "process { name: \"tracker\" flight_critical: false }\n");
  EXPECT_NE(LoadError(careless).find("flight_critical: false on the control loop's tracker"), std::string::npos);
  const std::string own = Write("own.pbtxt", "base: \"base.pbtxt\"\n"
                                             "process { name: \"tracker\" args: [\"--domain=171\"] }\n");
  EXPECT_NE(LoadError(own).find("args pass '--domain=171', which the launcher sets itself"), std::string::npos);
  const std::string no_config = Write("no_config.pbtxt", "base: \"base.pbtxt\"\n"
                                                         "process { name: \"tracker\" config: \"\" }\n");
  EXPECT_NE(LoadError(no_config).find("field 'config': empty"), std::string::npos);
  EXPECT_EQ(LoadError(base), "");
}

// harrier_launch's --set changes the launch file named, before its base is read.
TEST_F(LaunchFiles, OverridesChangeTheTopFile) {
  Write("base.pbtxt", "duration_s: 30\nprocess { name: \"c\" executable: \"harrier_console\" }\n");
  const std::string top = Write("top.pbtxt", "base: \"base.pbtxt\"\n");
  EXPECT_EQ(LoadLaunch(top, {"duration_s: 5"}).duration_s(), 5);
  EXPECT_EQ(LoadLaunch(top).duration_s(), 30);
  EXPECT_THROW(LoadLaunch(top, {"nosuch: 1"}), config::ConfigError);
}

// What a script passes to start a process of the stack by hand: its file and sets, in order.
TEST_F(LaunchFiles, ConfigArgsAreTheConfigThenEachSet) {
  Write("p.pbtxt", "horizon_s: 3");
  const std::string stack = Write("stack.pbtxt",
                                  "process { name: \"a\" executable: \"planner\" config: \"p.pbtxt\" "
                                  "set: \"horizon_s: 2\" set: \"ownership_strength: 5\" args: \"--x\" }\n"
                                  "process { name: \"c\" executable: \"harrier_console\" }\n");
  const config::Launch launch = LoadLaunch(stack);
  EXPECT_EQ(ConfigArgs(*FindProcess(launch, "a")),
            (std::vector<std::string>{"--config", (dir_ / "p.pbtxt").string(), "--set", "horizon_s: 2",
                                      "--set", "ownership_strength: 5"}));
  EXPECT_TRUE(ConfigArgs(*FindProcess(launch, "c")).empty());
}

TEST_F(LaunchFiles, DriftIsWhatASetDoesNotDeclare) {
  const std::string deployed_file =
      Write("p.pbtxt", "horizon_s: 3 ownership_strength: 20 intermediate_points: 3");
  const config::Launch deployed = Parse(
      "process { name: 'pa' executable: 'planner' config: '" + deployed_file + "' }"
      "process { name: 'pb' executable: 'planner' config: '" + deployed_file +
      "' set: 'ownership_strength: 10' }");
  // The deployed stack itself, and a scenario that declares what it changes.
  EXPECT_TRUE(Drift(deployed, deployed).empty());
  config::Launch flown = deployed;
  flown.mutable_process(0)->add_set("horizon_s: 2");
  flown.add_process()->set_executable("harrier_console");
  EXPECT_TRUE(Drift(deployed, flown).empty());

  // A copy of the file that lost a field, and a standby that lost its strength.
  flown = deployed;
  flown.mutable_process(0)->set_config(Write("copy.pbtxt", "horizon_s: 3 ownership_strength: 20"));
  flown.mutable_process(1)->clear_set();
  const std::vector<std::string> drift = Drift(deployed, flown);
  ASSERT_EQ(drift.size(), 2u);
  EXPECT_NE(drift[0].find("process 'pa'"), std::string::npos) << drift[0];
  EXPECT_NE(drift[0].find("intermediate_points"), std::string::npos) << drift[0];
  EXPECT_NE(drift[1].find("process 'pb'"), std::string::npos) << drift[1];
  EXPECT_NE(drift[1].find("ownership_strength"), std::string::npos) << drift[1];

  // A planner the deployed stack does not have, and another executable under a name.
  flown = deployed;
  flown.mutable_process(0)->set_name("planner");
  flown.mutable_process(1)->set_executable("tracker");
  const std::vector<std::string> other = Drift(deployed, flown);
  ASSERT_EQ(other.size(), 2u);
  EXPECT_NE(other[0].find("no process of this name"), std::string::npos) << other[0];
  EXPECT_NE(other[1].find("runs 'tracker'"), std::string::npos) << other[1];
}

TEST_F(LaunchFiles, DriftSeesArgsThatSetAndCopiesOfTheBinary) {
  const std::string file = Write("p.pbtxt", "horizon_s: 3");
  const config::Launch deployed =
      Parse("process { name: 'pa' executable: 'planner' config: '" + file + "' }");
  config::Launch flown = deployed;
  flown.mutable_process(0)->add_args("--set");
  flown.mutable_process(0)->add_args("fxb_max_n: 30");
  ASSERT_EQ(Drift(deployed, flown).size(), 1u);
  EXPECT_NE(Drift(deployed, flown)[0].find("passes '--set' in args"), std::string::npos);
  // A copy of a binary under another name runs under a deployed name: drift.
  const std::string copy = Write("plcopy", "#!/bin/sh\n");
  flown = deployed;
  flown.mutable_process(0)->set_executable(copy);
  ASSERT_EQ(Drift(deployed, flown).size(), 1u);
  EXPECT_NE(Drift(deployed, flown)[0].find("runs '"), std::string::npos);
  // A wrapper of the same name given by its path (it may add any option): drift.
  fs::create_directories(dir_ / "wrap");
  const std::string wrapper = Write("wrap/planner", "#!/bin/sh\nexec planner \"$@\" --set 'clf_gamma: 0.5'\n");
  flown = deployed;
  flown.mutable_process(0)->set_executable(wrapper);
  ASSERT_EQ(Drift(deployed, flown).size(), 1u);
  EXPECT_NE(Drift(deployed, flown)[0].find("in place of the deployed 'planner'"), std::string::npos);
}

TEST_F(LaunchFiles, DriftSeesAControlLoopProcessRemoved) {
  const config::Launch deployed = Parse(
      "process { name: 'io_bridge' executable: 'io_bridge' }\n"
      "process { name: 'tracker' executable: 'tracker' }\n"
      "process { name: 'planner_a' executable: 'planner' }\n");
  config::Launch flown = deployed;
  flown.mutable_process()->RemoveLast();  // no planner: the tracker's hover LQR flies
  EXPECT_TRUE(Drift(deployed, flown).empty());
  flown.mutable_process()->RemoveLast();
  ASSERT_EQ(Drift(deployed, flown).size(), 1u);
  EXPECT_NE(Drift(deployed, flown)[0].find("process 'tracker': the deployed stack has it"), std::string::npos);
}

TEST_F(LaunchFiles, CheckConfigsRefusesABadSetOrRestartSetBeforeAnythingStarts) {
  const std::string file = Write("p.pbtxt", "horizon_s: 3");
  config::Launch launch = Parse("process { name: 'pa' executable: 'planner' config: '" + file +
                                "' set: 'horizon_s: 2' }"
                                "fault { at_s: 4 process: 'pa' action: 'RESTART' restart_set: 'ownership_strength: 5' }");
  EXPECT_NO_THROW(CheckConfigs(launch));
  launch.mutable_fault(0)->set_restart_set(0, "ownrship_strength: 5");
  try {
    CheckConfigs(launch);
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("process 'pa' restarted (fault at 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ownrship_strength"), std::string::npos) << e.what();
  }
  launch.mutable_fault(0)->set_restart_set(0, "ownership_strength: 5");
  launch.mutable_process(0)->add_set("horizon_s: -1");
  EXPECT_THROW(CheckConfigs(launch), config::ConfigError);
}

}  // namespace
}  // namespace harrier::launch
