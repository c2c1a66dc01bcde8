#include "children.hpp"

#include <spdlog/spdlog.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <optional>
#include <set>
#include <csignal>
#include <cstring>
#include <fstream>
#include <sstream>
#include <cctype>
#include <thread>

namespace harrier::launch {

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double CpuSeconds(pid_t pid) {
  // proc(5): utime and stime are fields 14 and 15, in clock ticks; the name (field 2) is
  // in parentheses and may hold spaces, so fields are counted after its ')'.
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t close = text.rfind(')');
  if (close == std::string::npos) return -1.0;
  std::istringstream fields(text.substr(close + 2));
  std::string field;
  double ticks = 0.0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i >= 14) ticks += std::stod(field);
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

pid_t Spawn(const std::vector<std::string>& argv, int realtime_priority) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid != 0) return pid;
  setpgid(0, 0);
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  // Nothing of the launcher's but the standard streams: its DDS sockets (a host launcher's
  // clock responder, a console) are not close-on-exec, and a child holding them keeps
  // the launcher's ports bound after the launcher has gone.
  close_range(3, ~0U, 0);
  if (getppid() != parent) _exit(127);
  // Never the launcher's own scheduling: a child runs at its own priority or the default.
  sched_param param{};
  param.sched_priority = std::max(realtime_priority, 0);
  if (realtime_priority <= 0) {
    sched_setscheduler(0, SCHED_OTHER, &param);
  } else {
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
      static const char kWarn[] = "harrier_launch: SCHED_FIFO refused for a child\n";
      (void)!write(2, kWarn, sizeof(kWarn) - 1);
    }
  }
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  execvp(args[0], args.data());
  static const char kMsg[] = "harrier_launch: exec failed\n";
  (void)!write(2, kMsg, sizeof(kMsg) - 1);
  _exit(127);
}

std::string DescribeStatus(int status) {
  if (WIFEXITED(status)) return "exited with code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
  return "stopped";
}

int SegmentPidBits(const std::string& name) {
  // fast_datasharing_01.0f.HH.HH.PP.PP.RR.RR.II.II.II.II_<entity id>
  std::string n = name;
  if (n.rfind("sem.", 0) == 0) n = n.substr(4);
  const std::string prefix = "fast_datasharing_";
  if (n.rfind(prefix, 0) != 0) return -1;
  std::vector<int> bytes;
  std::istringstream in(n.substr(prefix.size(), 35));
  std::string octet;
  while (bytes.size() < 12 && std::getline(in, octet, '.')) {
    if (octet.size() != 2 || !std::isxdigit(static_cast<unsigned char>(octet[0])) ||
        !std::isxdigit(static_cast<unsigned char>(octet[1]))) {
      return -1;
    }
    bytes.push_back(std::stoi(octet, nullptr, 16));
  }
  if (bytes.size() != 12) return -1;
  return bytes[4] | (bytes[5] << 8);
}

namespace {

// Whether /proc hides other users' processes (mounted with hidepid): then what a process
// maps cannot be known.
bool ProcHidesProcesses() {
  std::ifstream mounts("/proc/mounts");
  std::string device, mount_point, type, options;
  while (mounts >> device >> mount_point >> type >> options) {
    std::string rest;
    std::getline(mounts, rest);
    if (mount_point == "/proc" && type == "proc" &&
        (options.find("hidepid=1") != std::string::npos ||
         options.find("hidepid=2") != std::string::npos ||
         options.find("hidepid=invisible") != std::string::npos ||
         options.find("hidepid=noaccess") != std::string::npos)) {
      return true;
    }
  }
  return false;
}

// Whether `proc` (a /proc/<pid> directory) runs in another PID namespace than this
// process: Fast DDS then wrote its namespaced pid, which /proc does not show here. False
// when that cannot be read.
bool InOtherPidNamespace(const std::filesystem::path& proc, const std::filesystem::path& own_ns) {
  std::error_code ec;
  const std::filesystem::path ns = std::filesystem::read_symlink(proc / "ns" / "pid", ec);
  return !ec && !own_ns.empty() && ns != own_ns;
}

// Every path under shm_dir that a live process which could own the segments (its pid has
// `pid_bits`, or it runs in another PID namespace) has open or mapped; nullopt when such a
// process cannot be read (another user's, not dumpable): then nothing is known free. Other
// processes can only be the other side of a segment (a reader mapping a writer's, a writer
// notifying a reader's), and removing a name does not take the mapping from them: they keep
// it until they unmatch.
std::optional<std::set<std::string>> SegmentsInUse(const std::string& shm_dir, int pid_bits) {
  std::set<std::string> used;
  std::error_code ec;
  std::error_code own_ec;
  const std::filesystem::path own_ns = std::filesystem::read_symlink("/proc/self/ns/pid", own_ec);
  for (const auto& proc : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string pid = proc.path().filename().string();
    if (pid.empty() || !std::all_of(pid.begin(), pid.end(), ::isdigit)) continue;
    if ((std::stol(pid) & 0xffff) != pid_bits && !InOtherPidNamespace(proc.path(), own_ns)) continue;
    std::ifstream maps(proc.path() / "maps");
    if (!maps) {
      std::error_code gone_ec;
      if (!std::filesystem::exists(proc.path(), gone_ec)) continue;  // it exited meanwhile
      return std::nullopt;
    }
    std::string line;
    while (std::getline(maps, line)) {
      const std::size_t at = line.find(shm_dir + "/");
      if (at != std::string::npos) used.insert(line.substr(at, line.find(' ', at) - at));
    }
    std::error_code fd_ec;
    for (const auto& fd : std::filesystem::directory_iterator(proc.path() / "fd", fd_ec)) {
      std::error_code link_ec;
      const std::string target = std::filesystem::read_symlink(fd.path(), link_ec).string();
      if (!link_ec && target.rfind(shm_dir + "/", 0) == 0) used.insert(target);
    }
  }
  return used;
}

}  // namespace

int RemoveSegmentsOf(pid_t pid, const std::string& shm_dir_given) {
  // As the kernel writes the paths in /proc: symbolic links resolved, no "//", no trailing
  // "/" (a /dev/shm that is a link to /run/shm is seen as /run/shm).
  std::error_code ec;
  const std::string shm_dir = std::filesystem::canonical(shm_dir_given, ec).string();
  if (ec || shm_dir.empty()) return 0;
  std::vector<std::string> candidates;
  for (const auto& e : std::filesystem::directory_iterator(shm_dir, ec)) {
    if (SegmentPidBits(e.path().filename().string()) == (pid & 0xffff)) {
      candidates.push_back(e.path().string());
    }
  }
  if (candidates.empty() || ProcHidesProcesses()) return 0;
  // Fails closed: nothing is removed while a possible owner cannot be seen.
  const std::optional<std::set<std::string>> used = SegmentsInUse(shm_dir, pid & 0xffff);
  if (!used) return 0;
  int removed = 0;
  for (const std::string& path : candidates) {
    std::error_code rm_ec;
    if (used->count(path) == 0 && std::filesystem::remove(path, rm_ec)) ++removed;
  }
  return removed;
}

std::vector<std::size_t> ReapChildren(std::vector<Child>* children) {
  std::vector<std::size_t> died;
  for (std::size_t i = 0; i < children->size(); ++i) {
    Child& c = (*children)[i];
    if (c.exited) continue;
    int status = 0;
    if (waitpid(c.pid, &status, WNOHANG) != c.pid) continue;
    c.exited = true;
    c.status = status;
    if (const int removed = RemoveSegmentsOf(c.pid); removed > 0) {
      spdlog::info("{} (pid {}): removed the {} shared-memory segments it left", c.name, c.pid,
                   removed);
    }
    if (c.end_expected) {
      spdlog::info("{} (pid {}) {}, as asked", c.name, c.pid, DescribeStatus(status));
    } else {
      died.push_back(i);
    }
  }
  return died;
}

std::vector<std::vector<std::size_t>> StopGroups(const std::vector<Child>& children) {
  // Reverse start order: the tracker stops before the plant notices it went quiet.
  std::vector<std::vector<std::size_t>> groups(3);
  for (std::size_t i = children.size(); i-- > 0;) {
    const Child& c = children[i];
    groups[c.stop_after_all ? 2 : c.stop_last ? 1 : 0].push_back(i);
  }
  return groups;
}

namespace {

void StopGroup(std::vector<Child>* children, const std::vector<std::size_t>& group) {
  for (const std::size_t i : group) {
    const Child& c = (*children)[i];
    if (!c.exited) {
      kill(c.pid, SIGCONT);  // a process stopped by a fault could not take the SIGINT
      kill(c.pid, SIGINT);
    }
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  for (const std::size_t i : group) {
    Child& c = (*children)[i];
    while (!c.exited) {
      int status = 0;
      if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
        c.exited = true;
        c.status = status;
        RemoveSegmentsOf(c.pid);
        break;
      }
      if (std::chrono::steady_clock::now() > end) {
        spdlog::warn("{} did not stop within 5 s of SIGINT: SIGKILL", c.name);
        kill(c.pid, SIGKILL);
        waitpid(c.pid, &status, 0);
        c.exited = true;
        c.status = status;
        RemoveSegmentsOf(c.pid);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

}  // namespace

void StopChildren(std::vector<Child>* children) {
  for (const std::vector<std::size_t>& group : StopGroups(*children)) StopGroup(children, group);
}

}  // namespace harrier::launch
