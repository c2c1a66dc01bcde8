#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bring_up.hpp"
#include "children.hpp"
#include "harrier/config/config.hpp"
#include "host_supervisor.hpp"
#include "launch_children.hpp"

namespace harrier::launch {
namespace {

using Clock = Restarts::Clock;
using std::chrono::duration_cast;

// Two hosts: b runs the discovery server, a recorder (stop_last) and a planner that is
// restarted on failure; a runs the plant.
const char kDeployment[] =
    "host { name: 'a' address: '10.0.0.1' }\n"
    "host { name: 'b' address: '10.0.0.2' ssh: 'ops@b' }\n"
    "domain: 7\n"
    "discovery { mode: DISCOVERY_SERVER server { host: 'b' port: 11811 realtime_priority: 60\n"
    "            restart { kind: ON_FAILURE backoff_s: 0.5 } } }\n"
    "process { name: 'io_bridge' host: 'a' executable: 'io_bridge' }\n"
    "process { name: 'recorder' host: 'b' executable: 'harrier_record' stop_last: true }\n"
    "process { name: 'planner_a' host: 'b' executable: 'planner'\n"
    "          restart { kind: ON_FAILURE backoff_s: 2 max_backoff_s: 5 max_restarts: 3\n"
    "                    restart_set: 'ownership_strength: 5' } }\n"
    "mission { target_x_m: 1.5 }\n"
    "duration_s: 40\n"
    "insecure: true\n";

std::string TempDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/harrier_supervisor_test_" + name;
  std::filesystem::create_directories(dir);
  return dir;
}

deploy::Deployment Load(const std::string& text) {
  const std::string path = TempDir("d") + "/d.pbtxt";
  // The profiles the generated ones are made from: the shipped file.
  std::ofstream(path) << text << "qos_profiles: '" << HARRIER_DEPLOY_DIR << "/dds_profiles.xml'\n";
  return deploy::LoadDeployment(path);
}

Clock::time_point At(double s) {
  return Clock::time_point{} + duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

std::vector<std::string> Names(const std::vector<Child>& children,
                               const std::vector<std::size_t>& indices) {
  std::vector<std::string> out;
  for (const std::size_t i : indices) out.push_back(children[i].name);
  return out;
}

// --- restarts around the schedule ------------------------------------------------------

TEST(RestartsTest, AFailureSchedulesTheRestartItsBackoffAfterTheFailure) {
  RestartPolicySpec spec{true, 2.0, 5.0, 3};
  Restarts r(spec);
  EXPECT_FALSE(r.Due(At(100.0)));  // never failed: nothing to restart
  ASSERT_TRUE(r.OnFailure("exited with code 1", At(10.0)).delay_s);
  EXPECT_FALSE(r.Due(At(11.99)));
  EXPECT_TRUE(r.Due(At(12.0)));
  r.OnRestarted();
  EXPECT_FALSE(r.Due(At(12.0)));  // started again: not due twice
  // The second failure, 4 s after the restart: twice the back-off from its own time
  ASSERT_TRUE(r.OnFailure("killed by signal 9", At(16.0)).delay_s);
  EXPECT_FALSE(r.Due(At(19.99)));
  EXPECT_TRUE(r.Due(At(20.0)));
  r.OnRestarted();
  // The third: capped at max_backoff_s
  ASSERT_TRUE(r.OnFailure("killed by signal 9", At(30.0)).delay_s);
  EXPECT_EQ(*r.restart_at(), At(35.0));
  EXPECT_EQ(r.failures(), (std::vector<std::string>{"exited with code 1", "killed by signal 9",
                                                    "killed by signal 9"}));
  EXPECT_EQ(r.schedule().restarts(), 2);
}

TEST(RestartsTest, AFailedRestartIsTheNextFailureAndGivenUpNothingIsDue) {
  Restarts r(RestartPolicySpec{true, 1.0, 30.0, 1});
  ASSERT_TRUE(r.OnFailure("exited with code 1", At(0.0)).delay_s);
  // The restart fails before it is started (fork failed): counted as the next failure,
  // the back-off doubled from its time, no restart used
  const RestartSchedule::Decision d = r.OnFailure("exited with code 0", At(1.0));
  ASSERT_TRUE(d.delay_s);
  EXPECT_EQ(*r.restart_at(), At(3.0));
  EXPECT_EQ(r.schedule().restarts(), 0);
  r.OnRestarted();
  const RestartSchedule::Decision last = r.OnFailure("exited with code 1", At(5.0));
  EXPECT_FALSE(last.delay_s);
  EXPECT_EQ(last.why_not, "1 restarts used");
  EXPECT_FALSE(r.restart_at());
  EXPECT_FALSE(r.Due(At(1e6)));
}

TEST(RestartsTest, AChildEndsCleanlyOnlyWithCodeZeroAndNotGivenUp) {
  Restarts fine;
  EXPECT_TRUE(EndedCleanly(fine, 0));       // exited with 0
  EXPECT_FALSE(EndedCleanly(fine, 1 << 8));  // exited with 1
  EXPECT_FALSE(EndedCleanly(fine, SIGKILL));  // killed
  Restarts gave_up;  // policy never: the first failure is the last
  gave_up.OnFailure("exited with code 1", At(0.0));
  EXPECT_FALSE(EndedCleanly(gave_up, 0));
}

TEST(RestartsTest, APolicyTakesTheDescriptionsDefaults) {
  config::RestartPolicy p;
  EXPECT_FALSE(SpecOf(p).on_failure);
  p.set_kind(config::RestartPolicy::ON_FAILURE);
  const RestartPolicySpec d = SpecOf(p);
  EXPECT_TRUE(d.on_failure);
  EXPECT_DOUBLE_EQ(d.backoff_s, 1.0);
  EXPECT_DOUBLE_EQ(d.max_backoff_s, 30.0);
  EXPECT_EQ(d.max_restarts, 5u);
  p.set_backoff_s(0.25);
  p.set_max_restarts(9);
  EXPECT_DOUBLE_EQ(SpecOf(p).backoff_s, 0.25);
  EXPECT_EQ(SpecOf(p).max_restarts, 9u);
}

// --- a host's plan and stop order ------------------------------------------------------

TEST(PlanHostTest, DiscoveryServersStartFirstThenTheProcessesInOrder) {
  const deploy::Deployment d = Load(kDeployment);
  const std::vector<HostChild> plan = PlanHost(d, "b", "/opt/bin", "/run/p.xml");
  ASSERT_EQ(plan.size(), 3u);
  EXPECT_EQ(plan[0].child.name, "discovery_server_0");
  EXPECT_EQ(plan[0].process, nullptr);
  EXPECT_EQ(plan[0].realtime_priority, 60);
  EXPECT_EQ(plan[0].command, plan[0].restart_command);
  EXPECT_TRUE(plan[0].restart.on_failure);
  EXPECT_DOUBLE_EQ(plan[0].restart.backoff_s, 0.5);
  EXPECT_EQ(plan[1].child.name, "recorder");
  EXPECT_EQ(plan[2].child.name, "planner_a");
  EXPECT_EQ(plan[2].realtime_priority, 0);  // a process's is in its command line
  EXPECT_EQ(plan[2].command[0], "/opt/bin/planner");
  EXPECT_FALSE(plan[1].restart.on_failure);
  EXPECT_EQ(plan[2].restart.max_restarts, 3u);
  // Only a restart comes back with the restart_set
  const auto has = [](const std::vector<std::string>& argv, const std::string& word) {
    return std::find(argv.begin(), argv.end(), word) != argv.end();
  };
  EXPECT_FALSE(has(plan[2].command, "ownership_strength: 5"));
  EXPECT_TRUE(has(plan[2].restart_command, "ownership_strength: 5"));
  for (const HostChild& h : plan) EXPECT_TRUE(h.child.exited) << h.child.name;  // not started
  // Host a: no server, its one process
  ASSERT_EQ(PlanHost(d, "a", "/opt/bin", "/run/p.xml").size(), 1u);
}

TEST(PlanHostTest, ProcessesStopInReverseThenTheRecorderThenDiscovery) {
  const deploy::Deployment d = Load(kDeployment);
  std::vector<Child> children;
  for (const HostChild& h : PlanHost(d, "b", "/opt/bin", "/run/p.xml")) children.push_back(h.child);
  Child tracker;
  tracker.name = "tracker";
  children.push_back(tracker);
  const auto groups = StopGroups(children);
  ASSERT_EQ(groups.size(), 3u);
  EXPECT_EQ(Names(children, groups[0]), (std::vector<std::string>{"tracker", "planner_a"}));
  EXPECT_EQ(Names(children, groups[1]), (std::vector<std::string>{"recorder"}));
  EXPECT_EQ(Names(children, groups[2]), (std::vector<std::string>{"discovery_server_0"}));
}

// --- a single-host launch: start_first, stop_last, flight_critical ----------------------

TEST(LaunchChildrenTest, StartFirstProcessesStartFirstAndStopLastOnesStopLast) {
  config::Launch launch;
  for (const char* name : {"io_bridge", "estimator", "recorder", "tracker", "console", "probe"}) {
    launch.add_process()->set_name(name);
  }
  launch.mutable_process(2)->set_start_first(true);  // the recorder
  launch.mutable_process(2)->set_stop_last(true);
  launch.mutable_process(5)->set_start_first(true);
  launch.mutable_process(4)->set_flight_critical(false);  // the operator's console
  OrderForStart(&launch);
  std::vector<std::string> order;
  for (const config::Process& p : launch.process()) order.push_back(p.name());
  EXPECT_EQ(order, (std::vector<std::string>{"recorder", "probe", "io_bridge", "estimator",
                                             "tracker", "console"}));
  std::vector<Child> children;
  for (const config::Process& p : launch.process()) children.push_back(ChildOf(p, {p.name()}));
  EXPECT_FALSE(children[5].flight_critical);
  EXPECT_TRUE(children[2].flight_critical);
  EXPECT_EQ(children[0].argv, std::vector<std::string>{"recorder"});
  const auto groups = StopGroups(children);
  EXPECT_EQ(Names(children, groups[0]),
            (std::vector<std::string>{"console", "tracker", "estimator", "io_bridge", "probe"}));
  EXPECT_EQ(Names(children, groups[1]), (std::vector<std::string>{"recorder"}));
  EXPECT_TRUE(groups[2].empty());
}

// --- the bring-up from the console ------------------------------------------------------

TEST(BringUpTest, HostsWithADiscoveryServerComeFirstOverSsh) {
  const deploy::Deployment d = Load(kDeployment);
  const std::string run = TempDir("ssh");
  const BringUp b = PlanBringUp(d, "ssh", run);
  EXPECT_EQ(b.host_names, (std::vector<std::string>{"b", "a"}));
  ASSERT_EQ(b.commands.size(), 2u);
  const std::vector<std::string>& first = b.commands[0];
  EXPECT_EQ(std::vector<std::string>(first.begin(), first.begin() + 5),
            (std::vector<std::string>{"ssh", "-tt", "-o", "BatchMode=yes", "ops@b"}));
  EXPECT_EQ(b.commands[1][4], "10.0.0.1");  // no ssh target: the address
  const auto after = [](const std::vector<std::string>& argv, const std::string& flag) {
    const auto it = std::find(argv.begin(), argv.end(), flag);
    return it != argv.end() && it + 1 != argv.end() ? *(it + 1) : std::string("(none)");
  };
  EXPECT_EQ(after(first, "--host"), "b");
  EXPECT_EQ(after(first, "--run-dir"), run + "/b");
  EXPECT_EQ(after(first, "--summary-json"), run + "/b/host_summary.json");
  EXPECT_EQ(after(first, "--security"), "(none)");
  EXPECT_EQ(after(first, "--deployment"), std::filesystem::absolute(d.path).string());
  EXPECT_DOUBLE_EQ(b.launch.mission().target_x_m(), 1.5);
  EXPECT_DOUBLE_EQ(b.launch.duration_s(), 40.0);
  EXPECT_DOUBLE_EQ(b.launch.startup_timeout_s(), 60.0);  // the bring-up's default
  EXPECT_EQ(b.launch.process_size(), 0);
  EXPECT_EQ(b.profiles_file, run + "/console/harrier_profiles.xml");
  EXPECT_TRUE(std::filesystem::exists(b.profiles_file));
}

TEST(BringUpTest, ANamespaceRigRunsEachHostLauncherInItsNamespace) {
  const deploy::Deployment d = Load(kDeployment);
  const BringUp b = PlanBringUp(d, "netns:rig", TempDir("netns"));
  EXPECT_EQ(std::vector<std::string>(b.commands[1].begin(), b.commands[1].begin() + 4),
            (std::vector<std::string>{"ip", "netns", "exec", "rig-a"}));
  EXPECT_EQ(NetnsPrefix("ssh"), "");
  EXPECT_EQ(NetnsPrefix("netns:lab"), "lab");
  for (const char* bad : {"netns:", "telnet", ""}) {
    EXPECT_THROW(NetnsPrefix(bad), config::ConfigError) << bad;
    EXPECT_THROW(PlanBringUp(d, bad, TempDir("bad")), config::ConfigError) << bad;
  }
}

TEST(BringUpTest, FaultsFindTheirTargetByNameNeverTheHostLauncher) {
  const std::vector<std::string> planner = {"/opt/bin/planner", "--config", "p.pbtxt", "--name",
                                            "planner_a"};
  EXPECT_TRUE(IsProcessCommand(planner, "planner_a"));
  EXPECT_FALSE(IsProcessCommand(planner, "planner"));
  EXPECT_FALSE(IsProcessCommand(planner, "planner_b"));
  const std::vector<std::string> server = {"fast-discovery-server", "-i", "3", "-l", "10.0.0.2"};
  EXPECT_TRUE(IsProcessCommand(server, "discovery_server_3"));
  EXPECT_FALSE(IsProcessCommand(server, "discovery_server_0"));
  const std::vector<std::string> launcher = {"/opt/bin/harrier_launch", "--deployment", "d.pbtxt",
                                             "--host", "b", "--name", "planner_a"};
  EXPECT_TRUE(IsLauncherCommand(launcher));
  EXPECT_FALSE(IsProcessCommand(launcher, "planner_a"));
  EXPECT_FALSE(IsProcessCommand({}, "planner_a"));
  const deploy::Deployment d = Load(kDeployment);
  EXPECT_EQ(HostOf(d, "planner_a"), "b");
  EXPECT_EQ(HostOf(d, "io_bridge"), "a");
  EXPECT_EQ(HostOf(d, "discovery_server_0"), "b");
  EXPECT_EQ(HostOf(d, "nobody"), "");
}

}  // namespace
}  // namespace harrier::launch
