#include "deployment.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "harrier/config/config.hpp"

namespace harrier::deploy {
namespace {

// Four lines of hosts, then the rest; line numbers below count from this text.
const char kBase[] =
    "host { name: 'a' address: '10.0.0.1' }\n"                                   // 1
    "host { name: 'b' address: '10.0.0.2' }\n"                                   // 2
    "domain: 7\n"                                                                // 3
    "discovery { mode: DISCOVERY_SERVER server { host: 'b' port: 11811 } }\n"    // 4
    "process { name: 'io_bridge' host: 'a' executable: 'io_bridge' }\n"          // 5
    "process { name: 'planner_a' host: 'b' executable: 'planner' config: 'p.pbtxt'\n"  // 6
    "          restart { kind: ON_FAILURE restart_set: 'x: 1' } set: 'y: 2' }\n";  // 7

// The base as a plain deployment says it wants plain DDS (line 8).
const std::string kPlain = std::string(kBase) + "insecure: true\n";

std::string WriteTemp(const std::string& text) {
  const std::string path = ::testing::TempDir() + "/harrier_deployment_test.pbtxt";
  std::ofstream(path) << text;
  return path;
}

// The ConfigError text for `text` ("" if it loads); the temporary path reads "d.pbtxt".
std::string ErrorOf(const std::string& text) {
  const std::string path = WriteTemp(text);
  try {
    LoadDeployment(path);
  } catch (const config::ConfigError& e) {
    return std::regex_replace(e.what(), std::regex(path), "d.pbtxt");
  }
  return "";
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(DeploymentTest, AcceptsTheBaseAndTheShippedRigDescriptions) {
  EXPECT_EQ(ErrorOf(kPlain), "");
  for (const char* file : {"/rig.deployment.pbtxt", "/rig_servers.deployment.pbtxt"}) {
    const Deployment d = LoadDeployment(std::string(HARRIER_DEPLOY_DIR) + file);
    EXPECT_EQ(d.spec.host_size(), 6) << file;
    EXPECT_EQ(d.ConsoleHost(), "ops") << file;
  }
}

TEST(DeploymentTest, RefusesEachBadKindWithItsLocation) {
  const std::string base = kPlain;
  const struct {
    std::string text, expected;
  } kCases[] = {
      {Replace(base, "host: 'a' executable", "host: 'c' executable"),
       "d.pbtxt:5:29: field 'process[0].host': no host named 'c'"},
      {Replace(base, "name: 'planner_a'", "name: 'io_bridge'"),
       "d.pbtxt:6:11: field 'process[1].name': process name 'io_bridge' is used twice"},
      {Replace(base, "name: 'b'", "name: 'a'"),
       "d.pbtxt:2:8: field 'host[1].name': host name 'a' is used twice"},
      {Replace(base, "port: 11811 } }", "port: 11811 } server { host: 'b' port: 11811 } }"),
       "d.pbtxt:4:88: field 'discovery.server[1].port': server[0] already listens on b:11811"},
      {Replace(base, " server { host: 'b' port: 11811 }", ""),
       "d.pbtxt:4:13: field 'discovery.mode': DISCOVERY_SERVER needs at least one server"},
      {Replace(base, "mode: DISCOVERY_SERVER", "mode: INITIAL_PEERS"),
       "d.pbtxt:4:33: field 'discovery.server[0]': servers are only used in DISCOVERY_SERVER mode"},
      {Replace(base, "host: 'a' executable", "executable"),
       "d.pbtxt:5:1: field 'process[0].host': is required but missing"},
      {Replace(base, "'10.0.0.2'", "'10.0.0.300'"),
       "d.pbtxt:2:18: field 'host[1].address': '10.0.0.300' is not an IPv4 address (a.b.c.d)"},
      {Replace(base, "'10.0.0.2'", "'b.example'"),
       "d.pbtxt:2:18: field 'host[1].address': 'b.example' is not an IPv4 address (a.b.c.d)"},
      {Replace(base, "kind: ON_FAILURE ", ""),
       "d.pbtxt:7:21: field 'process[1].restart.restart_set': needs kind: ON_FAILURE"},
      {Replace(base, " executable: 'io_bridge'", ""),
       "d.pbtxt:5:1: field 'process[0].executable': is required (no process of the base stack "
       "has this name)"},
      {std::string(kBase) + "security_dir: 'sec'\n",
       "d.pbtxt:8:1: field 'security_dir': secure deployments use discovery { mode: INITIAL_PEERS }"},
      // Secure by default: plain DDS only when the description says so, and not both
      {kBase, "field 'security_dir': missing: a deployment is secure"},
      {base + "security_dir: 'sec'\n", "d.pbtxt:8:1: field 'insecure': true with a security_dir"},
  };
  for (const auto& c : kCases) {
    const std::string e = ErrorOf(c.text);
    EXPECT_NE(e.find(c.expected), std::string::npos) << "expected: " << c.expected << "\ngot: " << e;
  }
}

TEST(DeploymentTest, ReportsEveryViolationNotOnlyTheFirst) {
  std::string text = Replace(kPlain, "host: 'a' executable", "host: 'c' executable");
  text = Replace(text, "'10.0.0.2'", "'x'");
  const std::string e = ErrorOf(text);
  EXPECT_NE(e.find("'process[0].host'"), std::string::npos) << e;
  EXPECT_NE(e.find("'host[1].address'"), std::string::npos) << e;
}

TEST(DeploymentTest, PlacesServersAndProcessesOnTheirHosts) {
  const Deployment d = LoadDeployment(WriteTemp(kPlain));
  ASSERT_EQ(d.servers.size(), 1u);
  EXPECT_EQ(d.servers[0].address, "10.0.0.2");
  EXPECT_EQ(d.ServersOn("a").size(), 0u);
  ASSERT_EQ(d.ProcessesOn("b").size(), 1u);
  EXPECT_EQ(d.ProcessesOn("b")[0]->name(), "planner_a");
  EXPECT_EQ(ServerCommand(d.servers[0], "/run/p.xml"),
            (std::vector<std::string>{"fast-discovery-server", "-i", "0", "-l", "10.0.0.2", "-p",
                                      "11811", "-x", "harrier_server@/run/p.xml"}));
}

TEST(DeploymentTest, ProcessCommandAddsTheRestartSetOnlyWhenRestarted) {
  const Deployment d = LoadDeployment(WriteTemp(kPlain));
  const auto& p = *d.ProcessesOn("b")[0];
  const auto first = ProcessCommand(d, p, "/bin", "/x.xml", false);
  const auto again = ProcessCommand(d, p, "/bin", "/x.xml", true);
  EXPECT_EQ(first[0], "/bin/planner");
  EXPECT_EQ(first[2], d.dir + "/p.pbtxt");
  const auto sets = [](const std::vector<std::string>& argv) {
    std::vector<std::string> out;
    for (std::size_t i = 0; i + 1 < argv.size(); ++i) {
      if (argv[i] == "--set") out.push_back(argv[i + 1]);
    }
    return out;
  };
  EXPECT_EQ(sets(first), std::vector<std::string>({"y: 2"}));
  EXPECT_EQ(sets(again), std::vector<std::string>({"y: 2", "x: 1"}));
  EXPECT_NE(std::find(first.begin(), first.end(), "7"), first.end());  // the domain
}

// A deployment of a stack: each process takes the stack's executable, config, set and
// priority, its own fields after them; a process of the stack placed nowhere is refused.
TEST(DeploymentTest, PlacesTheBaseStack) {
  const std::string dir =
      std::filesystem::path(::testing::TempDir() + "/harrier_deployment_stack").lexically_normal().string();
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/stack.launch.pbtxt")
      << "process { name: 'io_bridge' executable: 'io_bridge' config: 'io.pbtxt' realtime_priority: 30 }\n"
         "process { name: 'planner_b' executable: 'planner' config: 'p.pbtxt' set: 'ownership_strength: 10' }\n";
  const std::string placed =
      "host { name: 'a' address: '10.0.0.1' }\ndomain: 7\ndiscovery { mode: INITIAL_PEERS }\n"
      "insecure: true\nbase: 'stack.launch.pbtxt'\n"
      "process { name: 'io_bridge' host: 'a' realtime_priority: 31 }\n";
  std::ofstream(dir + "/d.deployment.pbtxt")
      << placed << "process { name: 'planner_b' host: 'a' set: 'horizon_s: 2' args: ['--v'] }\n";
  const Deployment d = LoadDeployment(dir + "/d.deployment.pbtxt");
  ASSERT_EQ(d.spec.process_size(), 2);
  const config::DeployedProcess& io = d.spec.process(0);
  EXPECT_EQ(io.executable(), "io_bridge");
  EXPECT_EQ(io.config(), dir + "/io.pbtxt");
  EXPECT_EQ(io.realtime_priority(), 31u);  // its own
  const config::DeployedProcess& planner = d.spec.process(1);
  EXPECT_EQ(planner.executable(), "planner");
  ASSERT_EQ(planner.set_size(), 2);
  EXPECT_EQ(planner.set(0), "ownership_strength: 10");
  EXPECT_EQ(planner.set(1), "horizon_s: 2");
  EXPECT_EQ(planner.args_size(), 1);
  const config::Launch stack = StackOf(d);
  EXPECT_EQ(stack.process(1).config(), dir + "/p.pbtxt");
  EXPECT_EQ(stack.process(1).set_size(), 2);

  std::ofstream(dir + "/d.deployment.pbtxt") << placed;
  try {
    LoadDeployment(dir + "/d.deployment.pbtxt");
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("d.deployment.pbtxt:5:1: field 'base': process "
                                         "'planner_b' of the stack is placed on no host"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(DeploymentTest, SecurityDirReachesEveryProcessResolved) {
  const std::string text = Replace(kBase, " server { host: 'b' port: 11811 }", "");
  const Deployment plain = LoadDeployment(
      WriteTemp(Replace(text, "DISCOVERY_SERVER", "INITIAL_PEERS") + "insecure: true\n"));
  const auto plain_argv = ProcessCommand(plain, *plain.ProcessesOn("a")[0], "/bin", "/x.xml", false);
  EXPECT_EQ(std::find(plain_argv.begin(), plain_argv.end(), "--security"), plain_argv.end());
  const Deployment d = LoadDeployment(
      WriteTemp(Replace(text, "DISCOVERY_SERVER", "INITIAL_PEERS") + "security_dir: 'sec'\n"));
  EXPECT_EQ(d.security_dir, d.dir + "/sec");
  for (const char* host : {"a", "b"}) {
    const auto argv = ProcessCommand(d, *d.ProcessesOn(host)[0], "/bin", "/x.xml", true);
    const auto at = std::find(argv.begin(), argv.end(), "--security");
    ASSERT_NE(at, argv.end()) << host;
    EXPECT_EQ(*(at + 1), d.dir + "/sec");
  }
}

TEST(DeploymentTest, ProfilesCarryTheDiscoveryOfEachMode) {
  Deployment servers = LoadDeployment(std::string(HARRIER_DEPLOY_DIR) + "/rig_servers.deployment.pbtxt");
  const std::string xml = ProfilesXml(servers);
  // The QoS profiles are kept; processes are clients of both servers, the observer a super
  // client; the UDP transport reaches 8 participants per peer.
  EXPECT_NE(xml.find("profile_name=\"trajectory_writer\""), std::string::npos);
  EXPECT_NE(xml.find("<discoveryProtocol>CLIENT</discoveryProtocol>"), std::string::npos);
  EXPECT_NE(xml.find("<discoveryProtocol>SUPER_CLIENT</discoveryProtocol>"), std::string::npos);
  EXPECT_NE(xml.find("prefix=\"44.53.00.5f.45.50.52.4f.53.49.4d.41\""), std::string::npos);
  EXPECT_NE(xml.find("prefix=\"44.53.01.5f.45.50.52.4f.53.49.4d.41\""), std::string::npos);
  EXPECT_NE(xml.find("<port>11812</port>"), std::string::npos);
  EXPECT_EQ(xml.find("initialPeersList"), std::string::npos);
  // The servers' profile: the deployment's transports (UDPv4 only, non-blocking), a SERVER
  const std::size_t server = xml.find("profile_name=\"harrier_server\"");
  ASSERT_NE(server, std::string::npos) << xml;
  const std::string server_part = xml.substr(server, xml.find("</participant>", server) - server);
  EXPECT_NE(server_part.find("<discoveryProtocol>SERVER</discoveryProtocol>"), std::string::npos);
  EXPECT_NE(server_part.find("<useBuiltinTransports>false</useBuiltinTransports>"), std::string::npos);
  EXPECT_EQ(server_part.find("is_default_profile"), std::string::npos);
  EXPECT_NE(xml.find("<non_blocking_send>true</non_blocking_send>"), std::string::npos);

  Deployment peers = LoadDeployment(std::string(HARRIER_DEPLOY_DIR) + "/rig.deployment.pbtxt");
  const std::string peer_xml = ProfilesXml(peers);
  EXPECT_EQ(peer_xml.find("discoveryProtocol"), std::string::npos);
  EXPECT_EQ(peer_xml.find("harrier_server"), std::string::npos);
  EXPECT_NE(peer_xml.find("<maxInitialPeersRange>8</maxInitialPeersRange>"), std::string::npos);
  for (int i = 1; i <= 6; ++i) {
    EXPECT_NE(peer_xml.find("<address>10.77.0." + std::to_string(i) + "</address>"),
              std::string::npos);
  }
}

TEST(DeploymentTest, UnitsOrderServersFirstAndCarryRestartAndScheduling) {
  const Deployment d = LoadDeployment(std::string(HARRIER_DEPLOY_DIR) + "/rig_servers.deployment.pbtxt");
  const auto ops = SystemdUnits(d, "ops", "/opt/harrier/bin", "/etc/harrier/p.xml");
  ASSERT_EQ(ops.size(), 4u);  // two servers, the recorder, the target
  EXPECT_EQ(ops[0].file_name, "harrier-discovery-server-0.service");
  const auto estimator = SystemdUnits(d, "estimator", "/opt/harrier/bin", "/etc/harrier/p.xml");
  ASSERT_EQ(estimator.size(), 2u);
  const std::string& unit = estimator[0].text;
  EXPECT_NE(unit.find("Restart=on-failure\nRestartSec=500ms"), std::string::npos) << unit;
  EXPECT_NE(unit.find("StartLimitBurst=6"), std::string::npos) << unit;
  EXPECT_NE(unit.find("CPUSchedulingPolicy=fifo\nCPUSchedulingPriority=25"), std::string::npos);
  EXPECT_NE(unit.find("Environment=\"FASTRTPS_DEFAULT_PROFILES_FILE=/etc/harrier/p.xml\""),
            std::string::npos);
  EXPECT_NE(unit.find("ExecStart=\"/opt/harrier/bin/estimator\" \"--config\""), std::string::npos);
  // Servers live on ops; other hosts reach them over the network, with no local ordering.
  EXPECT_EQ(unit.find("After=harrier-discovery-server"), std::string::npos);
  EXPECT_NE(ops[2].text.find("After=harrier-discovery-server-0.service "
                             "harrier-discovery-server-1.service"),
            std::string::npos)
      << ops[2].text;
}

TEST(DeploymentTest, ExpectedEndpointsFollowTheExecutables) {
  const Deployment d = LoadDeployment(WriteTemp(kPlain));
  const auto endpoints = ExpectedEndpoints(d);
  // io_bridge: 2 writers + 1 reader; planner: 2 + 2.
  EXPECT_EQ(endpoints.size(), 7u);
  EXPECT_EQ(endpoints[0].process, "io_bridge");
  EXPECT_TRUE(endpoints[0].writer);
}

}  // namespace
}  // namespace harrier::deploy
