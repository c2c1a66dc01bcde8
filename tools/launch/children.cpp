#include "children.hpp"

#include <spdlog/spdlog.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <sstream>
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

std::vector<std::size_t> ReapChildren(std::vector<Child>* children) {
  std::vector<std::size_t> died;
  for (std::size_t i = 0; i < children->size(); ++i) {
    Child& c = (*children)[i];
    if (c.exited) continue;
    int status = 0;
    if (waitpid(c.pid, &status, WNOHANG) != c.pid) continue;
    c.exited = true;
    c.status = status;
    if (c.end_expected) {
      spdlog::info("{} (pid {}) {}, as asked", c.name, c.pid, DescribeStatus(status));
    } else {
      died.push_back(i);
    }
  }
  return died;
}

namespace {

enum class Group { kPlain, kLast, kAfterAll };

Group GroupOf(const Child& c) {
  if (c.stop_after_all) return Group::kAfterAll;
  return c.stop_last ? Group::kLast : Group::kPlain;
}

void StopGroup(std::vector<Child>* children, Group group) {
  // Reverse start order, all signalled at once: the tracker stops before the plant notices
  // it went quiet.
  for (auto it = children->rbegin(); it != children->rend(); ++it) {
    if (!it->exited && GroupOf(*it) == group) {
      kill(it->pid, SIGCONT);  // a process stopped by a fault could not take the SIGINT
      kill(it->pid, SIGINT);
    }
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  for (Child& c : *children) {
    if (GroupOf(c) != group) continue;
    while (!c.exited) {
      int status = 0;
      if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
        c.exited = true;
        c.status = status;
        break;
      }
      if (std::chrono::steady_clock::now() > end) {
        spdlog::warn("{} did not stop within 5 s of SIGINT: SIGKILL", c.name);
        kill(c.pid, SIGKILL);
        waitpid(c.pid, &status, 0);
        c.exited = true;
        c.status = status;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

}  // namespace

void StopChildren(std::vector<Child>* children) {
  StopGroup(children, Group::kPlain);
  StopGroup(children, Group::kLast);
  StopGroup(children, Group::kAfterAll);
}

}  // namespace harrier::launch
