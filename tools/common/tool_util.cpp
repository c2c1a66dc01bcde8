#include "tool_util.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace harrier::tools {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << text;
}

std::string Fmt(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

int RunAndWait(const std::vector<std::string>& argv, const std::string& log_path) {
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    std::FILE* log = log_path.empty() ? nullptr : std::fopen(log_path.c_str(), "w");
    if (log != nullptr) {
      dup2(fileno(log), 1);
      dup2(fileno(log), 2);
    }
    close_range(3, ~0U, 0);  // none of this process's sockets or files (not close-on-exec)
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

StallProbe::StallProbe(int priority, double period_ms) {
  const auto period_ns = static_cast<long long>(period_ms * 1e6);
  thread_ = std::thread([this, priority, period_ns] {
    sched_param param{};
    param.sched_priority = priority;
    realtime_ = priority > 0 && pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) == 0;
    const auto now_ns = [] {
      timespec t{};
      clock_gettime(CLOCK_MONOTONIC, &t);
      return t.tv_sec * 1000000000LL + t.tv_nsec;
    };
    long long prev = now_ns();
    long long due = prev;
    while (!stop_) {
      due += period_ns;
      const timespec d{static_cast<time_t>(due / 1000000000LL), static_cast<long>(due % 1000000000LL)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &d, nullptr) == EINTR) {
      }
      const long long t = now_ns();
      if (t - prev > max_gap_ns_) max_gap_ns_ = t - prev;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        lateness_ms_.push_back(1e-6 * static_cast<double>(t - due));
        if (t - prev > 2 * period_ns) {
          timespec wall{};
          clock_gettime(CLOCK_REALTIME, &wall);
          stalls_.push_back({wall.tv_sec * 1000000000LL + wall.tv_nsec, 1e-6 * static_cast<double>(t - prev)});
        }
      }
      prev = t;
      due = std::max(due, t - period_ns);  // after a stall, resume the grid from now
    }
  });
}

std::vector<StallProbe::Stall> StallProbe::Stalls() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stalls_;
}

std::vector<double> StallProbe::LatenessMs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return lateness_ms_;
}

StallProbe::~StallProbe() {
  stop_ = true;
  thread_.join();
}

}  // namespace harrier::tools
