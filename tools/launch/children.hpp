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
  bool flight_critical = true;  // its unexpected end stops the flight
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

/// Reaps every child that ended; returns those that ended unexpectedly (indices). The
/// shared-memory segments each one left behind go with it (RemoveSegmentsOf).
std::vector<std::size_t> ReapChildren(std::vector<Child>* children);

/// Removes from `shm_dir` the Fast DDS data-sharing segments of the ended process `pid`:
/// fast_datasharing_<GUID prefix>_<entity> (and its sem. lock) whose prefix names that
/// process (Fast DDS 2.9 writes the pid's low 16 bits, little-endian, in prefix bytes 4-5)
/// and that no live process sharing those bits has open or mapped (/proc/*/fd,
/// /proc/*/maps), so that a segment of a live owner is never touched. A segment that only
/// the other side maps (a live writer notifying the dead process's reader, a live reader of
/// its writer) is removed: they keep their mapping until they unmatch, and no one else
/// would ever remove the name. A killed process leaves
/// them (~22 kB a writer), and so does a clean stop, which leaves its participant to the
/// lease. A process in another PID namespace (a container run with --ipc=host) counts as a
/// possible owner whatever its pid here. It fails closed: nothing is removed when a
/// possible owner cannot be read (another user's, not dumpable), or /proc hides processes
/// (hidepid). A launcher inside a PID namespace cannot see the processes outside it: do not
/// share its /dev/shm with them. Returns how many were removed.
int RemoveSegmentsOf(pid_t pid, const std::string& shm_dir = "/dev/shm");

/// The pid's low 16 bits a data-sharing segment's name carries; -1 when the name is not one.
int SegmentPidBits(const std::string& file_name);

/// The order StopChildren stops the children in (indices): the plain ones first, then the
/// stop_last ones, then the stop_after_all ones, each group in reverse start order.
std::vector<std::vector<std::size_t>> StopGroups(const std::vector<Child>& children);

/// SIGINT to every child still running, group by group (StopGroups: a group's all at once),
/// each group waited for up to 5 s before SIGKILL.
void StopChildren(std::vector<Child>* children);

}  // namespace harrier::launch
