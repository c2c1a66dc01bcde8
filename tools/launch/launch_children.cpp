#include "launch_children.hpp"

#include <algorithm>

namespace harrier::launch {

void OrderForStart(config::Launch* launch) {
  auto* processes = launch->mutable_process();
  std::stable_partition(processes->begin(), processes->end(),
                        [](const config::Process& p) { return p.start_first(); });
}

Child ChildOf(const config::Process& process, const std::vector<std::string>& argv) {
  Child c;
  c.name = process.name();
  c.argv = argv;
  c.stop_last = process.stop_last();
  c.flight_critical = process.flight_critical();
  return c;
}

}  // namespace harrier::launch
