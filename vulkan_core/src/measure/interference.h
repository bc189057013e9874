#pragma once
// What else had the machine while a sample ran (docs/measurement.md,
// "Interference"): the sample's wall time, this process's CPU time, and the
// CPU time the hypervisor stole from the machine's CPUs (/proc/stat `steal`,
// the one place the project reads it). On a GPU, host interference shows as
// wall time beyond the device's time; on a CPU driver, as steal or as
// process CPU time short of wall time x driver threads.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <vector>

namespace wbvh {

struct InterferenceReading {
  double wall_ms = 0, process_cpu_ms = 0;
  std::optional<double> steal_ms;  // since boot, all CPUs; empty where /proc/stat has none
};
InterferenceReading read_interference();

// The `steal` field (jiffies, all CPUs) of /proc/stat's aggregate `cpu` line;
// empty when the text has no such line or field (kernels before 2.6.11).
std::optional<std::uint64_t> parse_steal_jiffies(std::string_view proc_stat);

struct Interference {
  double wall_ms = 0, process_cpu_ms = 0;
  std::optional<double> steal_ms;
};
Interference between(const InterferenceReading& start, const InterferenceReading& end);

// {cpus, wall_ms: [...], process_cpu_ms: [...], steal_ms: [...] (null where
// unknown), steal_share: [...] (stolen over wall x cpus)}, one entry per sample.
nlohmann::ordered_json interference_json(const std::vector<Interference>& samples);

}  // namespace wbvh
