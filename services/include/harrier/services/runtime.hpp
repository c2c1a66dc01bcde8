#pragma once
// Process skeleton shared by every Harrier node: clock, shutdown signal, domain id.
#include <chrono>
#include <cstdint>
#include <string>

namespace harrier::services {

/// System clock (CLOCK_REALTIME) in nanoseconds: the stamp base of every sample header.
int64_t NowNs();

/// Installs SIGINT/SIGTERM handlers that request a graceful stop (entities are deleted
/// by the destructors after the main loop returns). Idempotent.
void InstallShutdownHandlers();
/// True once SIGINT or SIGTERM arrived (or RequestShutdown() was called).
bool ShutdownRequested();
void RequestShutdown();
/// Sleeps up to `timeout`, returning early (true) when a stop is requested.
bool WaitForShutdown(std::chrono::nanoseconds timeout);

/// The DDS domain of this run: `cli_value` if >= 0, else $HARRIER_DOMAIN_ID, else 0.
/// Throws std::invalid_argument naming the source when outside [0, 232] (the UDP port
/// mapping of RTPS allows no more).
int ResolveDomainId(int cli_value);

}  // namespace harrier::services
