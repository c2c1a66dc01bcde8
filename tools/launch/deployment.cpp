#include "deployment.hpp"

#include <arpa/inet.h>
#include <tinyxml2.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>

#include "harrier/config/config.hpp"
#include "harrier/services/topics.hpp"
#include "launch_description.hpp"

namespace harrier::deploy {
namespace {

using config::ConfigError;

constexpr uint32_t kDefaultServerPort = 11811;
constexpr uint32_t kDefaultParticipantsPerHost = 8;

// Cross-field rules, each violation a "where: field 'path': rule" line.
class Checker {
 public:
  Checker(const config::Deployment& spec, const config::SourceMap& where)
      : spec_(spec), where_(where) {}

  std::string Run() {
    CheckHosts();
    CheckProcesses();
    CheckDiscovery();
    if (spec_.has_console_host()) CheckHostRef("console_host", spec_.console_host());
    CheckFaults();
    // fast-discovery-server runs without DDS Security, and secure clients do not
    // authenticate with it.
    if (spec_.has_security_dir() &&
        spec_.discovery().mode() == config::Discovery::DISCOVERY_SERVER) {
      Add("security_dir", "secure deployments use discovery { mode: INITIAL_PEERS } (the "
                          "discovery servers run without DDS Security)");
    }
    // Secure by default: plain DDS is something a description must say it wants.
    if (!spec_.has_security_dir() && !spec_.insecure()) {
      Add("security_dir", "missing: a deployment is secure (deploy/security_setup.sh makes the "
                          "directory) unless it says insecure: true, and then anyone who can "
                          "reach its hosts can command the vehicle");
    }
    if (spec_.has_security_dir() && spec_.insecure()) {
      Add("insecure", "true with a security_dir: say one or the other");
    }
    return errors_;
  }

 private:
  // `located`: where to point when the field itself was not written (a missing one).
  void Add(const std::string& path, const std::string& rule, const std::string& located = "") {
    errors_ += where_.Where(located.empty() ? path : located) + ": field '" + path + "': " + rule + "\n";
  }

  void CheckHostRef(const std::string& path, const std::string& host) {
    if (hosts_.count(host) == 0) Add(path, "no host named '" + host + "'");
  }

  void CheckHosts() {
    static const std::regex kName("[a-z0-9_]+");
    for (int i = 0; i < spec_.host_size(); ++i) {
      const config::Host& h = spec_.host(i);
      const std::string at = "host[" + std::to_string(i) + "]";
      if (!std::regex_match(h.name(), kName)) {
        Add(at + ".name", "'" + h.name() + "' must be [a-z0-9_]+");
      }
      if (!hosts_.insert(h.name()).second) {
        Add(at + ".name", "host name '" + h.name() + "' is used twice");
      }
      in_addr parsed{};
      if (inet_pton(AF_INET, h.address().c_str(), &parsed) != 1) {
        Add(at + ".address", "'" + h.address() + "' is not an IPv4 address (a.b.c.d)");
      }
    }
    if (spec_.host_size() == 0) Add("host", "at least one host is required");
  }

  void CheckProcesses() {
    std::set<std::string> names;
    for (int i = 0; i < spec_.process_size(); ++i) {
      const config::DeployedProcess& p = spec_.process(i);
      const std::string at = "process[" + std::to_string(i) + "]";
      if (!names.insert(p.name()).second) {
        Add(at + ".name", "process name '" + p.name() + "' is used twice");
      }
      CheckHostRef(at + ".host", p.host());
      if (p.executable().empty()) {
        Add(at + ".executable", "is required (no process of the base stack has this name)", at);
      }
      const auto& r = p.restart();
      if (r.restart_set_size() > 0 && r.kind() != config::RestartPolicy::ON_FAILURE) {
        Add(at + ".restart.restart_set", "needs kind: ON_FAILURE");
      }
      if (r.has_max_backoff_s() && r.max_backoff_s() < r.backoff_s()) {
        Add(at + ".restart.max_backoff_s", "must be >= backoff_s");
      }
    }
    if (spec_.process_size() == 0) Add("process", "at least one process is required");
  }

  void CheckDiscovery() {
    const config::Discovery& d = spec_.discovery();
    const bool server_mode = d.mode() == config::Discovery::DISCOVERY_SERVER;
    if (server_mode && d.server_size() == 0) {
      Add("discovery.mode", "DISCOVERY_SERVER needs at least one server");
    }
    if (server_mode && d.server_size() > 2) {
      Add("discovery.server[2]", "at most two servers (a primary and a redundant one)");
    }
    if (!server_mode && d.server_size() > 0) {
      Add("discovery.server[0]", "servers are only used in DISCOVERY_SERVER mode");
    }
    std::map<std::pair<std::string, uint32_t>, int> endpoints;
    std::set<uint32_t> ids;
    for (int i = 0; i < d.server_size(); ++i) {
      const config::DiscoveryServer& s = d.server(i);
      const std::string at = "discovery.server[" + std::to_string(i) + "]";
      CheckHostRef(at + ".host", s.host());
      const uint32_t port = s.has_port() ? s.port() : kDefaultServerPort;
      const auto key = std::make_pair(s.host(), port);
      if (endpoints.count(key) != 0) {
        Add(at + (s.has_port() ? ".port" : ".host"),
            "server[" + std::to_string(endpoints[key]) + "] already listens on " + s.host() + ":" +
                std::to_string(port));
      }
      endpoints.emplace(key, i);
      const uint32_t id = s.has_id() ? s.id() : static_cast<uint32_t>(i);
      if (!ids.insert(id).second) Add(at + ".id", "server id " + std::to_string(id) + " is used twice");
    }
  }

  void CheckFaults() {
    std::set<std::string> processes, servers;
    for (const auto& p : spec_.process()) processes.insert(p.name());
    for (int i = 0; i < spec_.discovery().server_size(); ++i) {
      const auto& s = spec_.discovery().server(i);
      servers.insert("discovery_server_" + std::to_string(s.has_id() ? s.id() : i));
    }
    using K = config::DeploymentFault;
    for (int i = 0; i < spec_.fault_size(); ++i) {
      const K& f = spec_.fault(i);
      const std::string at = "fault[" + std::to_string(i) + "]";
      const bool host_kind = f.kind() == K::LINK_DOWN || f.kind() == K::LINK_UP || f.kind() == K::HOST_CRASH;
      if (host_kind) {
        if (!f.has_host()) Add(at + ".kind", K::Kind_Name(f.kind()) + " needs a host");
        else CheckHostRef(at + ".host", f.host());
        continue;
      }
      if (!f.has_process()) {
        Add(at + ".kind", K::Kind_Name(f.kind()) + " needs a process");
      } else if (processes.count(f.process()) == 0 &&
                 (f.kind() == K::DATA_LOSS || servers.count(f.process()) == 0)) {
        Add(at + ".process", "no process named '" + f.process() + "'");
      }
      if (f.kind() == K::DATA_LOSS && !f.has_percent()) Add(at + ".kind", "DATA_LOSS needs a percent");
    }
  }

  const config::Deployment& spec_;
  const config::SourceMap& where_;
  std::set<std::string> hosts_;
  std::string errors_;
};

std::string Hex2(uint32_t v) {
  static const char kDigits[] = "0123456789abcdef";
  return std::string{kDigits[(v >> 4) & 0xf], kDigits[v & 0xf]};
}

// Fast DDS's well-known server GUID prefix with the id in its third byte (the one
// fast-discovery-server -i ID takes).
std::string ServerPrefix(uint32_t id) {
  return "44.53." + Hex2(id) + ".5f.45.50.52.4f.53.49.4d.41";
}

tinyxml2::XMLElement* Child(tinyxml2::XMLElement* parent, const char* name) {
  tinyxml2::XMLElement* e = parent->FirstChildElement(name);
  return e != nullptr ? e : parent->InsertNewChildElement(name);
}

void SetText(tinyxml2::XMLElement* parent, const char* name, const std::string& text) {
  Child(parent, name)->SetText(text.c_str());
}

void AddUdpLocator(tinyxml2::XMLElement* list, const std::string& address, int port) {
  tinyxml2::XMLElement* udp = list->InsertNewChildElement("locator")->InsertNewChildElement("udpv4");
  udp->InsertNewChildElement("address")->SetText(address.c_str());
  if (port > 0) udp->InsertNewChildElement("port")->SetText(port);
}

// The discovery part of one participant profile.
void SetDiscovery(const Deployment& d, ParticipantRole role, tinyxml2::XMLElement* participant) {
  tinyxml2::XMLElement* builtin = Child(Child(participant, "rtps"), "builtin");
  const config::Discovery& discovery = d.spec.discovery();
  if (discovery.mode() == config::Discovery::INITIAL_PEERS) {
    tinyxml2::XMLElement* peers = Child(builtin, "initialPeersList");
    for (const config::Host& h : d.spec.host()) AddUdpLocator(peers, h.address(), 0);
  } else if (discovery.mode() == config::Discovery::DISCOVERY_SERVER) {
    tinyxml2::XMLElement* config = Child(builtin, "discovery_config");
    SetText(config, "discoveryProtocol", role == ParticipantRole::kObserver ? "SUPER_CLIENT" : "CLIENT");
    tinyxml2::XMLElement* list = Child(config, "discoveryServersList");
    for (const ServerPlacement& s : d.servers) {
      tinyxml2::XMLElement* server = list->InsertNewChildElement("RemoteServer");
      server->SetAttribute("prefix", ServerPrefix(s.id).c_str());
      AddUdpLocator(server->InsertNewChildElement("metatrafficUnicastLocatorList"), s.address,
                    static_cast<int>(s.port));
    }
  }
}

}  // namespace

const config::Host* Deployment::FindHost(const std::string& name) const {
  for (const config::Host& h : spec.host()) {
    if (h.name() == name) return &h;
  }
  return nullptr;
}

std::string Deployment::ConsoleHost() const {
  if (spec.has_console_host()) return spec.console_host();
  for (const config::DeployedProcess& p : spec.process()) {
    if (std::filesystem::path(p.executable()).filename() == "harrier_record") return p.host();
  }
  return spec.host(0).name();
}

std::vector<const config::DeployedProcess*> Deployment::ProcessesOn(const std::string& host) const {
  std::vector<const config::DeployedProcess*> out;
  for (const config::DeployedProcess& p : spec.process()) {
    if (p.host() == host) out.push_back(&p);
  }
  return out;
}

std::vector<ServerPlacement> Deployment::ServersOn(const std::string& host) const {
  std::vector<ServerPlacement> out;
  std::copy_if(servers.begin(), servers.end(), std::back_inserter(out),
               [&](const ServerPlacement& s) { return s.host == host; });
  return out;
}

std::string Deployment::Resolve(const std::string& relative_path) const {
  if (relative_path.empty() || relative_path[0] == '/') return relative_path;
  return dir + "/" + relative_path;
}

namespace {

// Each process named like one of `stack`'s takes that one's fields before its own (which
// replace them; args and set appended); every process of the stack must be placed.
void PlaceStack(const config::Launch& stack, const std::string& where, config::Deployment* spec) {
  std::string errors;
  for (config::DeployedProcess& p : *spec->mutable_process()) {
    const config::Process* from = launch::FindProcess(stack, p.name());
    if (from == nullptr) continue;
    config::DeployedProcess placed;
    placed.set_executable(from->executable());
    if (from->has_config()) placed.set_config(from->config());
    *placed.mutable_args() = from->args();
    *placed.mutable_set() = from->set();
    const uint32_t priority =
        from->realtime_priority() > 0 ? from->realtime_priority() : stack.realtime_priority();
    if (priority > 0) placed.set_realtime_priority(priority);
    placed.MergeFrom(p);
    p = placed;
  }
  for (const config::Process& from : stack.process()) {
    const auto& placed = spec->process();
    if (std::none_of(placed.begin(), placed.end(),
                     [&](const config::DeployedProcess& p) { return p.name() == from.name(); })) {
      errors += where + ": field 'base': process '" + from.name() +
                "' of the stack is placed on no host\n";
    }
  }
  if (!errors.empty()) throw ConfigError("invalid configuration:\n" + errors);
}

}  // namespace

void CheckConfigs(const Deployment& d) {
  config::Launch stack = StackOf(d);
  for (const config::DeployedProcess& p : d.spec.process()) {
    if (p.restart().restart_set_size() == 0) continue;
    config::Fault* restart = stack.add_fault();
    restart->set_process(p.name());
    *restart->mutable_restart_set() = p.restart().restart_set();
  }
  launch::CheckConfigs(stack);
}

config::Launch StackOf(const Deployment& d) {
  config::Launch stack;
  for (const config::DeployedProcess& p : d.spec.process()) {
    config::Process* q = stack.add_process();
    q->set_name(p.name());
    q->set_executable(p.executable());
    if (p.has_config()) q->set_config(d.Resolve(p.config()));
    *q->mutable_set() = p.set();
    *q->mutable_args() = p.args();
  }
  return stack;
}

Deployment LoadDeployment(const std::string& path) {
  Deployment d;
  config::SourceMap where;
  config::LoadConfig(path, &d.spec, &where);
  d.path = path;
  d.dir = d.spec.has_config_dir()
              ? std::filesystem::absolute(std::filesystem::path(path).parent_path() / d.spec.config_dir())
                    .lexically_normal()
                    .string()
              : std::filesystem::absolute(path).parent_path().string();
  if (d.spec.has_base()) PlaceStack(launch::LoadLaunch(d.Resolve(d.spec.base())), where.Where("base"), &d.spec);
  const std::string errors = Checker(d.spec, where).Run();
  if (!errors.empty()) throw ConfigError("invalid configuration:\n" + errors);
  for (int i = 0; i < d.spec.discovery().server_size(); ++i) {
    const config::DiscoveryServer& s = d.spec.discovery().server(i);
    ServerPlacement placed;
    placed.host = s.host();
    placed.address = d.FindHost(s.host())->address();
    placed.port = s.has_port() ? s.port() : kDefaultServerPort;
    placed.id = s.has_id() ? s.id() : static_cast<uint32_t>(i);
    placed.index = i;
    d.servers.push_back(placed);
  }
  if (d.spec.has_security_dir()) d.security_dir = d.Resolve(d.spec.security_dir());
  return d;
}

double RestartBackoffS(const config::RestartPolicy& p) {
  return p.has_backoff_s() ? p.backoff_s() : 1.0;
}
double RestartMaxBackoffS(const config::RestartPolicy& p) {
  return p.has_max_backoff_s() ? p.max_backoff_s() : 30.0;
}
uint32_t RestartMaxRestarts(const config::RestartPolicy& p) {
  return p.has_max_restarts() ? p.max_restarts() : 5;
}

const char* ProfileName(ParticipantRole role) {
  switch (role) {
    case ParticipantRole::kObserver:
      return "harrier_observer";
    case ParticipantRole::kServer:
      return "harrier_server";
    case ParticipantRole::kProcess:
      break;
  }
  return "harrier_participant";
}

std::string ProfilesXml(const Deployment& d) {
  const std::string qos_file =
      d.Resolve(d.spec.has_qos_profiles() ? d.spec.qos_profiles() : "dds_profiles.xml");
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(qos_file.c_str()) != tinyxml2::XML_SUCCESS) {
    throw ConfigError("invalid configuration:\n" + d.path + ": qos_profiles '" + qos_file +
                      "': " + doc.ErrorStr() + "\n");
  }
  tinyxml2::XMLElement* profiles =
      doc.RootElement() != nullptr ? doc.RootElement()->FirstChildElement("profiles") : nullptr;
  tinyxml2::XMLElement* participant = nullptr;
  for (auto* p = profiles != nullptr ? profiles->FirstChildElement("participant") : nullptr;
       p != nullptr; p = p->NextSiblingElement("participant")) {
    if (p->Attribute("profile_name", ProfileName(ParticipantRole::kProcess))) participant = p;
  }
  if (participant == nullptr) {
    throw ConfigError("invalid configuration:\n" + d.path + ": qos_profiles '" + qos_file +
                      "': no <participant profile_name=\"harrier_participant\">\n");
  }
  // Initial peers are announced to the first participants_per_host participant ports of
  // each address; the transport's own default (4) is too few for a host with a recorder.
  const uint32_t per_host = d.spec.discovery().has_participants_per_host()
                                ? d.spec.discovery().participants_per_host()
                                : kDefaultParticipantsPerHost;
  for (auto* t = profiles->FirstChildElement("transport_descriptors"); t != nullptr;
       t = t->NextSiblingElement("transport_descriptors")) {
    for (auto* td = t->FirstChildElement("transport_descriptor"); td != nullptr;
         td = td->NextSiblingElement("transport_descriptor")) {
      SetText(td, "maxInitialPeersRange", std::to_string(per_host));
    }
  }
  auto* observer = participant->DeepClone(&doc)->ToElement();
  observer->SetAttribute("profile_name", ProfileName(ParticipantRole::kObserver));
  observer->DeleteAttribute("is_default_profile");
  profiles->InsertAfterChild(participant, observer);
  if (d.spec.discovery().mode() == config::Discovery::DISCOVERY_SERVER) {
    // The server's prefix and listening locator come from its command line (-i, -l, -p).
    auto* server = participant->DeepClone(&doc)->ToElement();
    server->SetAttribute("profile_name", ProfileName(ParticipantRole::kServer));
    server->DeleteAttribute("is_default_profile");
    SetText(Child(Child(Child(server, "rtps"), "builtin"), "discovery_config"),
            "discoveryProtocol", "SERVER");
    profiles->InsertAfterChild(observer, server);
  }
  SetDiscovery(d, ParticipantRole::kProcess, participant);
  SetDiscovery(d, ParticipantRole::kObserver, observer);
  tinyxml2::XMLComment* origin = doc.NewComment(
      (" Generated from " + d.path + ": " + qos_file + " with the deployment's discovery. ").c_str());
  if (doc.FirstChild() != nullptr && doc.FirstChild()->ToDeclaration() != nullptr) {
    doc.InsertAfterChild(doc.FirstChild(), origin);  // nothing may precede the declaration
  } else {
    doc.InsertFirstChild(origin);
  }
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  return printer.CStr();
}

void WriteProfiles(const Deployment& d, const std::string& path) {
  const std::string xml = ProfilesXml(d);
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  // Written aside and renamed: a process starting meanwhile never reads half a file.
  const std::string tmp = path + ".tmp";
  std::ofstream out(tmp);
  out << xml;
  out.close();
  if (!out || std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw std::runtime_error("cannot write the DDS profiles '" + path + "'");
  }
}

std::vector<std::string> ServerCommand(const ServerPlacement& server,
                                       const std::string& profiles_file) {
  return {"fast-discovery-server", "-i", std::to_string(server.id), "-l", server.address, "-p",
          std::to_string(server.port), "-x",
          std::string(ProfileName(ParticipantRole::kServer)) + "@" + profiles_file};
}

std::vector<std::string> ProcessCommand(const Deployment& d, const config::DeployedProcess& p,
                                        const std::string& bin_dir,
                                        const std::string& profiles_file, bool restarted) {
  std::vector<std::string> argv = {
      p.executable().find('/') == std::string::npos ? bin_dir + "/" + p.executable()
                                                   : d.Resolve(p.executable())};
  if (!p.config().empty()) argv.insert(argv.end(), {"--config", d.Resolve(p.config())});
  for (const std::string& change : p.set()) argv.insert(argv.end(), {"--set", change});
  if (restarted) {
    for (const std::string& change : p.restart().restart_set()) {
      argv.insert(argv.end(), {"--set", change});
    }
  }
  argv.insert(argv.end(), {"--domain", std::to_string(d.spec.domain()), "--dds-profiles",
                           profiles_file, "--name", p.name()});
  if (p.realtime_priority() > 0) {
    argv.insert(argv.end(), {"--realtime-priority", std::to_string(p.realtime_priority())});
  }
  if (!d.security_dir.empty()) argv.insert(argv.end(), {"--security", d.security_dir});
  for (const config::DeploymentFault& f : d.spec.fault()) {
    if (f.kind() == config::DeploymentFault::DATA_LOSS && f.process() == p.name()) {
      argv.insert(argv.end(), {"--inject-data-loss", std::to_string(f.percent())});
    }
  }
  argv.insert(argv.end(), p.args().begin(), p.args().end());
  return argv;
}

namespace {

// systemd's quoting of one ExecStart word: double quotes, with \ and " escaped, and $ and
// % doubled so that neither is expanded.
std::string UnitQuote(const std::string& word) {
  std::string out = "\"";
  for (const char c : word) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '%' || c == '$') out += c;
    out += c;
  }
  return out + "\"";
}

std::string ExecLine(const std::vector<std::string>& argv) {
  std::string line;
  for (const std::string& word : argv) line += (line.empty() ? "" : " ") + UnitQuote(word);
  return line;
}

// systemd 252 has no growing back-off (RestartSteps came in 254): the first delay for
// every restart. The limit never resets (interval infinity), as in the launcher.
std::string RestartLines(const config::RestartPolicy& r) {
  if (r.kind() != config::RestartPolicy::ON_FAILURE) return "Restart=no\n";
  return "Restart=on-failure\nRestartSec=" +
         std::to_string(static_cast<int>(RestartBackoffS(r) * 1000)) + "ms\n";
}

std::string SchedulingLines(uint32_t realtime_priority) {
  if (realtime_priority == 0) return "";
  return "CPUSchedulingPolicy=fifo\nCPUSchedulingPriority=" + std::to_string(realtime_priority) +
         "\nCPUSchedulingResetOnFork=true\n";
}

std::string StartLimitLines(const config::RestartPolicy& r) {
  if (r.kind() != config::RestartPolicy::ON_FAILURE) return "";
  return "StartLimitIntervalSec=infinity\nStartLimitBurst=" +
         std::to_string(RestartMaxRestarts(r) + 1) + "\n";
}

}  // namespace

std::vector<Unit> SystemdUnits(const Deployment& d, const std::string& host,
                               const std::string& bin_dir, const std::string& profiles_file) {
  std::vector<Unit> units;
  const std::string target = "harrier-" + host + ".target";
  std::string after_servers;
  for (const ServerPlacement& s : d.ServersOn(host)) {
    const std::string name = "harrier-discovery-server-" + std::to_string(s.id) + ".service";
    after_servers += (after_servers.empty() ? "" : " ") + name;
    std::vector<std::string> argv = ServerCommand(s, profiles_file);
    argv[0] = "/usr/bin/fast-discovery-server";
    const config::DiscoveryServer& spec = d.spec.discovery().server(s.index);
    units.push_back({name, "[Unit]\nDescription=Harrier Fast DDS discovery server " +
                               std::to_string(s.id) + " (" + s.address + ":" +
                               std::to_string(s.port) + ")\nPartOf=" + target +
                               "\n\n[Service]\nExecStart=" + ExecLine(argv) +
                               "\n" + RestartLines(spec.restart()) +
                               SchedulingLines(spec.realtime_priority()) +
                               "\n[Install]\nWantedBy=" + target + "\n"});
  }
  for (const config::DeployedProcess* p : d.ProcessesOn(host)) {
    std::string text = "[Unit]\nDescription=Harrier " + p->name() + " (" + p->executable() +
                       ")\nPartOf=" + target + "\n";
    if (!after_servers.empty()) text += "After=" + after_servers + "\nWants=" + after_servers + "\n";
    const auto& r = p->restart();
    text += StartLimitLines(r);
    text += "\n[Service]\nEnvironment=" + UnitQuote("FASTRTPS_DEFAULT_PROFILES_FILE=" + profiles_file) +
            "\nExecStart=" + ExecLine(ProcessCommand(d, *p, bin_dir, profiles_file, false)) + "\n";
    // SIGINT is every Harrier process's clean stop; relative output paths (a recorder's)
    // land in /var/lib/harrier.
    text += "KillSignal=SIGINT\nTimeoutStopSec=5\nStateDirectory=harrier\n"
            "WorkingDirectory=%S/harrier\n" + RestartLines(r);
    text += SchedulingLines(p->realtime_priority());
    text += "\n[Install]\nWantedBy=" + target + "\n";
    units.push_back({"harrier-" + p->name() + ".service", text});
  }
  units.push_back({target, "[Unit]\nDescription=Harrier processes of host " + host +
                               "\nWants=network-online.target\nAfter=network-online.target\n\n"
                               "[Install]\nWantedBy=multi-user.target\n"});
  return units;
}

std::vector<ExpectedEndpoint> ExpectedEndpoints(const Deployment& d) {
  namespace t = services::topics;
  struct Endpoints {
    std::vector<const char*> writes, reads;
  };
  static const std::map<std::string, Endpoints> kByExecutable = {
      {"io_bridge", {{t::kMeasurement, t::kTruth}, {t::kCommand}}},
      {"estimator", {{t::kState}, {t::kCommand, t::kMeasurement}}},
      {"planner", {{t::kTrajectory, t::kPlannerStatus}, {t::kMission, t::kState}}},
      {"tracker", {{t::kCommand}, {t::kTrajectory, t::kMission, t::kState}}},
  };
  std::vector<ExpectedEndpoint> out;
  for (const config::DeployedProcess& p : d.spec.process()) {
    const auto it = kByExecutable.find(std::filesystem::path(p.executable()).filename());
    if (it == kByExecutable.end()) continue;
    for (const char* topic : it->second.writes) out.push_back({p.name(), topic, true});
    for (const char* topic : it->second.reads) out.push_back({p.name(), topic, false});
  }
  return out;
}

}  // namespace harrier::deploy
