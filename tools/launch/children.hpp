#pragma once
// The launcher's child processes: start, reap, stop in order.
#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace harrier::launch {

struct Child {
  std::string name;
  std::vector<std::string> argv;
  pid_t pid = -1;
  bool exited = false;
  int status = 0;
  bool end_expected = false;  // it was asked to end (a fault, a stop)
  bool stop_last = false;     // stopped after the others (a recorder)
  bool stop_after_all = false;  // stopped after even the stop_last ones (a discovery server)
  int64_t started_ns = 0;       // [ns] steady clock at the (last) spawn
};

/// [ns] the steady clock (for process lifetimes).
int64_t SteadyNs();

/// CPU time [s] (user + system, all threads) a running process has used; -1 if unknown.
double CpuSeconds(pid_t pid);

/// fork + execvp of argv in a process group of its own (Ctrl-C reaches the launcher
/// only, which stops the children in order), with SIGTERM if the launcher dies. -1 if the
/// fork failed; an exec failure is the child's exit code 127.
/// `realtime_priority` > 0: SCHED_FIFO at that priority from before the exec (a warning
/// from the child if refused); otherwise the default scheduler, whatever the launcher's.
pid_t Spawn(const std::vector<std::string>& argv, int realtime_priority = 0);

/// "exited with code N" / "killed by signal S".
std::string DescribeStatus(int status);

/// Reaps every child that ended; returns those that ended unexpectedly (indices).
std::vector<std::size_t> ReapChildren(std::vector<Child>* children);

/// SIGINT to every child, the plain ones first (reverse start order, all at once), then
/// the stop_last ones, then the stop_after_all ones, each group waited for up to 5 s
/// before SIGKILL.
void StopChildren(std::vector<Child>* children);

}  // namespace harrier::launch
