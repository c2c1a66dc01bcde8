// harrier_deploy: checks a deployment description and turns it into what each host needs.
//
//   harrier_deploy check FILE                       refuse a bad description, else summarise it
//   harrier_deploy hosts FILE                       NAME=ADDRESS per host (deploy/rig.sh up takes them)
//   harrier_deploy profile FILE [--out XML]         the Fast DDS profiles every participant loads
//   harrier_deploy units FILE --host NAME --out DIR systemd units of one host (+ its profile)
//   harrier_deploy drift [--stack FILE] FILE...       what launch files and deployments fly
//                                                   beyond what they declare in a `set`
//   harrier_deploy config-args [--stack FILE] NAME  the --config and --set arguments the stack
//                                                   runs process NAME with, one per line (for
//                                                   scripts that start one process by hand)
//
// Exit: 0 ok, 2 bad description or arguments, 1 a file could not be written or drifts.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "deployment.hpp"
#include "harrier/config/config.hpp"
#include "launch_description.hpp"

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

// Each file's processes against the deployed stack: launch files (with their bases) and,
// by the name *deployment.pbtxt, deployment descriptions. 0 when none drifts, else 1.
int PrintDrift(const std::string& stack_path, const std::vector<std::string>& files) {
  const harrier::config::Launch stack = harrier::launch::LoadLaunch(stack_path);
  int drifting = 0;
  for (const std::string& file : files) {
    const bool deployment = file.size() >= 16 && file.rfind("deployment.pbtxt") == file.size() - 16;
    const harrier::config::Launch flown =
        deployment ? StackOf(LoadDeployment(file)) : harrier::launch::LoadLaunch(file);
    const std::vector<std::string> drift = harrier::launch::Drift(stack, flown);
    for (const std::string& line : drift) std::printf("%s: %s\n", file.c_str(), line.c_str());
    if (drift.empty()) std::printf("%s: flies the deployed stack\n", file.c_str());
    drifting += drift.empty() ? 0 : 1;
  }
  return drifting == 0 ? 0 : 1;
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
  CLI::App* drift = app.add_subcommand(
      "drift", "check that launch files and deployments fly the deployed stack's configurations, "
               "changed only where their `set` says");
  std::string stack = std::string(HARRIER_DEPLOY_DIR) + "/stack.launch.pbtxt";
  std::vector<std::string> files;
  drift->add_option("--stack", stack, "the deployed stack")->capture_default_str();
  drift->add_option("files", files, "launch files and deployment descriptions")->required();
  CLI::App* config_args = app.add_subcommand(
      "config-args", "print the --config and --set arguments the stack runs a process with, one per line");
  std::string process_name;
  config_args->add_option("--stack", stack, "the deployed stack (or any launch file)")->capture_default_str();
  config_args->add_option("process", process_name, "the process's name in the stack")->required();
  CLI11_PARSE(app, argc, argv);

  try {
    if (*drift) return PrintDrift(stack, files);
    if (*config_args) {
      const harrier::config::Launch launch = harrier::launch::LoadLaunch(stack);
      const harrier::config::Process* p = harrier::launch::FindProcess(launch, process_name);
      if (p == nullptr) {
        std::fprintf(stderr, "harrier_deploy: %s has no process named '%s'\n", stack.c_str(),
                     process_name.c_str());
        return kExitBadConfig;
      }
      for (const std::string& arg : harrier::launch::ConfigArgs(*p)) std::printf("%s\n", arg.c_str());
      return 0;
    }
    const Deployment d = LoadDeployment(file);
    if (*check) {
      CheckConfigs(d);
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
