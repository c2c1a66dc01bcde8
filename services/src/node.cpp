#include "harrier/services/node.hpp"

#include <sched.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>

#include "harrier/config/config.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/runtime.hpp"

namespace harrier::services {

std::string DefaultDeployDir() { return HARRIER_DEPLOY_DIR; }

namespace {

// Flushes what the process wrote and ends it without static destructors: the DDS
// participant factory's would delete the participants RunNode() left in the domain
// (LeaveDomainsWithoutNotice()).
[[noreturn]] void EndProcess(int code) {
  spdlog::shutdown();
  std::fflush(nullptr);
  std::_Exit(code);
}

int RunNodeBody(const std::string& process_name, int argc, char** argv, bool config_required,
                const std::function<void(CLI::App&)>& extend,
                const std::function<int(const NodeOptions&)>& body) {
  NodeOptions options;
  options.name = process_name;
  CLI::App app{"Harrier " + process_name};
  auto* config = app.add_option("--config", options.config_path,
                                "configuration file (protobuf text format)");
  if (config_required) config->required();
  app.add_option("--set", options.config_overrides,
                 "a change to the configuration file in protobuf text format, e.g. "
                 "'horizon_s: 2' (repeatable, applied in order; repeated fields replaced)")
      ->needs(config)
      ->take_all()
      ->expected(1);
  app.add_option("--domain", options.domain_id,
                 "DDS domain id (default: $HARRIER_DOMAIN_ID, else 0)");
  app.add_option("--dds-profiles", options.profiles_file,
                 "Fast DDS XML profiles (default: $HARRIER_DDS_PROFILES, else deploy/dds_profiles.xml)");
  app.add_option("--log-level", options.log_level, "trace, debug, info, warn, error");
  app.add_option("--name", options.name, "participant name, written as the source of samples");
  app.add_option("--realtime-priority", options.realtime_priority,
                 "SCHED_FIFO priority 1-99 for this process (0: default scheduler)")
      ->check(CLI::Range(0, 99));
  app.add_option("--inject-data-loss", options.drop_data_percent,
                 "fault injection: drop this share [%] of outgoing DATA messages")
      ->check(CLI::Range(0, 100));
  app.add_option("--security", options.security_dir,
                 "DDS Security credentials directory (deploy/security_setup.sh; default: "
                 "$HARRIER_SECURITY_DIR, else plain DDS)");
  app.add_option("--identity", options.identity,
                 "with --security: the identity in DIR/identities (default: the name)");
  if (extend) extend(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitBadConfig;
  }
  try {
    InitLogging(options.name, options.log_level);
    options.domain_id = ResolveDomainId(options.domain_id);
    if (options.profiles_file.empty()) {
      const char* env = std::getenv("HARRIER_DDS_PROFILES");
      options.profiles_file =
          (env != nullptr && *env != '\0') ? env : DefaultDeployDir() + "/dds_profiles.xml";
    }
    if (options.security_dir.empty()) {
      const char* env = std::getenv("HARRIER_SECURITY_DIR");
      if (env != nullptr) options.security_dir = env;
    }
    if (options.identity.empty()) options.identity = options.name;
    InstallShutdownHandlers();
    if (options.realtime_priority > 0) {
      sched_param param{};
      param.sched_priority = options.realtime_priority;
      if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
        spdlog::warn("SCHED_FIFO priority {} refused ({}): running with the default scheduler",
                     options.realtime_priority, std::strerror(errno));
      }
    }
    return body(options);
  } catch (const config::ConfigError& e) {
    spdlog::critical("{}", e.what());
    return kExitBadConfig;
  } catch (const std::invalid_argument& e) {
    spdlog::critical("{}", e.what());
    return kExitBadConfig;
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return kExitFailure;
  }
}

}  // namespace

[[noreturn]] int RunNode(const std::string& process_name, int argc, char** argv,
                         bool config_required, const std::function<void(CLI::App&)>& extend,
                         const std::function<int(const NodeOptions&)>& body) {
  LeaveDomainsWithoutNotice();
  EndProcess(RunNodeBody(process_name, argc, argv, config_required, extend, body));
}

ParticipantOptions MakeParticipantOptions(const NodeOptions& node) {
  ParticipantOptions p;
  p.domain_id = node.domain_id;
  p.profiles_file = node.profiles_file;
  p.name = node.name;
  p.drop_data_percent = node.drop_data_percent;
  p.security_dir = node.security_dir;
  p.identity = node.identity;
  return p;
}

}  // namespace harrier::services
