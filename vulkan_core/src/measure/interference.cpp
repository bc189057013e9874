#include "measure/interference.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace wbvh {
namespace {

double read_clock_ms(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

std::optional<double> steal_ms_since_boot() {
  std::ifstream file("/proc/stat");
  if (!file) return std::nullopt;
  std::string line;
  std::getline(file, line);
  const std::optional<std::uint64_t> jiffies = parse_steal_jiffies(line);
  const long ticks_per_second = sysconf(_SC_CLK_TCK);
  if (!jiffies || ticks_per_second <= 0) return std::nullopt;
  return static_cast<double>(*jiffies) * 1e3 / static_cast<double>(ticks_per_second);
}

unsigned machine_cpus() {
  const long online = sysconf(_SC_NPROCESSORS_ONLN);
  return online > 0 ? static_cast<unsigned>(online) : std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace

std::optional<std::uint64_t> parse_steal_jiffies(std::string_view proc_stat) {
  std::istringstream lines{std::string(proc_stat)};
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::string name;
    fields >> name;
    if (name != "cpu") continue;
    // user nice system idle iowait irq softirq steal ...
    std::uint64_t value = 0;
    for (int field = 0; field < 8; ++field)
      if (!(fields >> value)) return std::nullopt;
    return value;
  }
  return std::nullopt;
}

InterferenceReading read_interference() {
  return {read_clock_ms(CLOCK_MONOTONIC), read_clock_ms(CLOCK_PROCESS_CPUTIME_ID), steal_ms_since_boot()};
}

Interference between(const InterferenceReading& start, const InterferenceReading& end) {
  Interference out{end.wall_ms - start.wall_ms, end.process_cpu_ms - start.process_cpu_ms, std::nullopt};
  if (start.steal_ms && end.steal_ms) out.steal_ms = *end.steal_ms - *start.steal_ms;
  return out;
}

nlohmann::ordered_json interference_json(const std::vector<Interference>& samples) {
  const unsigned cpus = machine_cpus();
  nlohmann::ordered_json wall = nlohmann::ordered_json::array(), cpu = nlohmann::ordered_json::array(),
                         steal = nlohmann::ordered_json::array(), share = nlohmann::ordered_json::array();
  for (const Interference& s : samples) {
    wall.push_back(s.wall_ms);
    cpu.push_back(s.process_cpu_ms);
    if (s.steal_ms && s.wall_ms > 0) {
      steal.push_back(*s.steal_ms);
      share.push_back(*s.steal_ms / (s.wall_ms * cpus));
    } else {
      steal.push_back(nullptr);
      share.push_back(nullptr);
    }
  }
  return {{"cpus", cpus}, {"wall_ms", wall}, {"process_cpu_ms", cpu}, {"steal_ms", steal}, {"steal_share", share}};
}

}  // namespace wbvh
