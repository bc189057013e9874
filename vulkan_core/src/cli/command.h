#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace wbvh::cli {

// Options every subcommand shares (device choice, validation, fence timeout).
struct GlobalOptions {
  std::string device;      // index, deviceUUID or name substring; empty = best device ($WBVH_DEVICE)
  std::string device_type; // discrete, integrated, virtual or cpu; empty = any ($WBVH_DEVICE_TYPE)
  bool validate = false;   // enable VK_LAYER_KHRONOS_validation; errors fail the run
  double timeout_s = 120;  // every fence wait
  bool json = false;       // one JSON document on stdout
};

// A subcommand registers itself with one WBVH_COMMAND line in its own file:
// setup() declares its flags on `sub` and returns the action to run.
using CommandAction = std::function<int()>;
using CommandSetup = std::function<CommandAction(CLI::App& sub, GlobalOptions& global)>;

struct CommandInfo {
  std::string name;
  std::string description;
  CommandSetup setup;
};

std::vector<CommandInfo>& command_registry();

struct CommandRegistrar {
  explicit CommandRegistrar(CommandInfo info) { command_registry().push_back(std::move(info)); }
};

}  // namespace wbvh::cli

#define WBVH_CONCAT_INNER(a, b) a##b
#define WBVH_CONCAT(a, b) WBVH_CONCAT_INNER(a, b)
#define WBVH_COMMAND(name, description, setup) \
  static ::wbvh::cli::CommandRegistrar WBVH_CONCAT(wbvh_command_, __LINE__)({name, description, setup})
