#include "harrier/services/runtime.hpp"

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <stdexcept>
#include <thread>

namespace harrier::services {
namespace {
std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop.store(true); }
}  // namespace

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void InstallShutdownHandlers() {
  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool ShutdownRequested() { return g_stop.load(); }
void RequestShutdown() { g_stop.store(true); }

bool WaitForShutdown(std::chrono::nanoseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!g_stop.load()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= end) return false;
    std::this_thread::sleep_for(std::min<std::chrono::nanoseconds>(end - now,
                                                                    std::chrono::milliseconds(5)));
  }
  return true;
}

int ResolveDomainId(int cli_value) {
  int value = cli_value;
  std::string source = "--domain";
  if (value < 0) {
    const char* env = std::getenv("HARRIER_DOMAIN_ID");
    if (env == nullptr || *env == '\0') return 0;
    source = "HARRIER_DOMAIN_ID";
    char* end = nullptr;
    const long parsed = std::strtol(env, &end, 10);
    if (*end != '\0') {
      throw std::invalid_argument("ResolveDomainId(): HARRIER_DOMAIN_ID = '" + std::string(env) +
                                  "' is not an integer");
    }
    value = static_cast<int>(parsed);
  }
  if (value < 0 || value > 232) {
    throw std::invalid_argument("ResolveDomainId(): " + source + " = " + std::to_string(value) +
                                ": must be in [0, 232]");
  }
  return value;
}

}  // namespace harrier::services
