// harrier_deploy: checks a deployment description and turns it into what each host needs.
//
//   harrier_deploy check FILE                       refuse a bad description, else summarise it
//   harrier_deploy hosts FILE                       NAME=ADDRESS per host (deploy/rig.sh up takes them)
//   harrier_deploy profile FILE [--out XML]         the Fast DDS profiles every participant loads
//   harrier_deploy units FILE --host NAME --out DIR systemd units of one host (+ its profile)
//
// Exit: 0 ok, 2 bad description or arguments, 1 a file could not be written.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "deployment.hpp"
#include "harrier/config/config.hpp"

namespace harrier::deploy {
namespace {

constexpr int kExitBadConfig = 2;

void PrintSummary(const Deployment& d) {
  static const char* kModes[] = {"?", "MULTICAST", "INITIAL_PEERS", "DISCOVERY_SERVER"};
  std::printf("%s: %d hosts, %d processes, domain %u, discovery %s\n", d.path.c_str(),
              d.spec.host_size(), d.spec.process_size(), d.spec.domain(),
              kModes[d.spec.discovery().mode()]);
  for (const config::Host& h : d.spec.host()) {
    std::string line;
    for (const ServerPlacement& s : d.ServersOn(h.name())) {
      line += " discovery-server-" + std::to_string(s.id) + "(:" + std::to_string(s.port) + ")";
    }
    for (const config::DeployedProcess* p : d.ProcessesOn(h.name())) line += " " + p->name();
    std::printf("  %-12s %-15s%s%s\n", h.name().c_str(), h.address().c_str(), line.c_str(),
                h.name() == d.ConsoleHost() ? "  [console]" : "");
  }
}

bool WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) {
    std::fprintf(stderr, "harrier_deploy: cannot write '%s'\n", path.c_str());
    return false;
  }
  return true;
}

std::string OwnBinDir() {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
}

}  // namespace
}  // namespace harrier::deploy

int main(int argc, char** argv) {
  using namespace harrier::deploy;
  CLI::App app{"Check a Harrier deployment description and generate its hosts' files"};
  app.require_subcommand(1);
  std::string file;
  std::string out;
  std::string host;
  std::string bin_dir = OwnBinDir();
  std::string profiles_path;

  CLI::App* check = app.add_subcommand("check", "refuse a bad description, else summarise it");
  check->add_option("file", file, "deployment description")->required();
  CLI::App* hosts = app.add_subcommand("hosts", "print NAME=ADDRESS per host");
  hosts->add_option("file", file, "deployment description")->required();
  CLI::App* profile = app.add_subcommand("profile", "write the Fast DDS profiles");
  profile->add_option("file", file, "deployment description")->required();
  profile->add_option("--out", out, "output file (default: standard output)");
  CLI::App* units = app.add_subcommand("units", "write one host's systemd units and profile");
  units->add_option("file", file, "deployment description")->required();
  units->add_option("--host", host, "the host whose units to write")->required();
  units->add_option("--out", out, "output directory")->required();
  units->add_option("--bin-dir", bin_dir, "where the Harrier binaries are on that host")
      ->capture_default_str();
  units->add_option("--profiles-path", profiles_path,
                    "where the profile will be on that host (default: OUT/harrier_profiles.xml)");
  CLI11_PARSE(app, argc, argv);

  try {
    const Deployment d = LoadDeployment(file);
    if (*check) {
      PrintSummary(d);
      return 0;
    }
    if (*hosts) {
      for (const harrier::config::Host& h : d.spec.host()) {
        std::printf("%s=%s\n", h.name().c_str(), h.address().c_str());
      }
      return 0;
    }
    const std::string xml = ProfilesXml(d);
    if (*profile) {
      if (out.empty()) {
        std::cout << xml;
        return 0;
      }
      return WriteFile(out, xml) ? 0 : 1;
    }
    if (d.FindHost(host) == nullptr) {
      std::fprintf(stderr, "harrier_deploy: %s has no host named '%s'\n", file.c_str(),
                   host.c_str());
      return kExitBadConfig;
    }
    std::filesystem::create_directories(out);
    const std::string local_profiles = out + "/harrier_profiles.xml";
    if (profiles_path.empty()) profiles_path = std::filesystem::absolute(local_profiles).string();
    if (!WriteFile(local_profiles, xml)) return 1;
    for (const Unit& u : SystemdUnits(d, host, bin_dir, profiles_path)) {
      if (!WriteFile(out + "/" + u.file_name, u.text)) return 1;
      std::printf("%s/%s\n", out.c_str(), u.file_name.c_str());
    }
    return 0;
  } catch (const harrier::config::ConfigError& e) {
    std::fprintf(stderr, "%s", e.what());
    return kExitBadConfig;
  }
}
