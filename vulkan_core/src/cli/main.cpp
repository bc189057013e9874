// wbvh: the widebvh core. One JSON document on stdout (with --json),
// diagnostics on stderr, a non-zero exit code on any error (common/error.h).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "cli/command.h"
#include "common/error.h"
#include "device/context.h"

namespace wbvh::cli {
std::vector<CommandInfo>& command_registry() {
  static std::vector<CommandInfo> registry;
  return registry;
}
}  // namespace wbvh::cli

int main(int argc, char** argv) {
  using namespace wbvh;
  CLI::App app{"wbvh - wide BVH build, traversal and measurement on Vulkan"};
  app.require_subcommand(1);
  app.fallthrough();
  cli::GlobalOptions global;
  app.add_option("--device", global.device,
                 "Device index, deviceUUID (as wbvh info or nvidia-smi print it) or name substring "
                 "(default: best present)")
      ->envname("WBVH_DEVICE");
  app.add_option("--device-type", global.device_type,
                 "Only a device of this type: discrete, integrated, virtual or cpu; none present is an error")
      ->envname("WBVH_DEVICE_TYPE")
      ->check(CLI::IsMember(std::vector<std::string>(std::begin(kDeviceTypes), std::end(kDeviceTypes))));
  app.add_flag("--validate", global.validate, "Enable the Khronos validation layer; any message fails the run");
  app.add_option("--timeout-s", global.timeout_s, "Seconds to wait for any dispatch before giving up, in (0, 1e6]");
  app.add_flag("--json", global.json, "Print one JSON document on stdout");

  cli::CommandAction action;
  for (const auto& info : cli::command_registry()) {
    CLI::App* sub = app.add_subcommand(info.name, info.description);
    auto make = info.setup;
    auto made = std::make_shared<cli::CommandAction>(make(*sub, global));
    sub->callback([&action, made] { action = *made; });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(ExitCode::kUsage);
  }
  try {
    const int code = action();
    if (const std::uint32_t messages = validation_message_count(); messages > 0 && code == 0) {
      std::fprintf(stderr, "wbvh: error: %u validation message(s), see above\n", messages);
      return static_cast<int>(ExitCode::kError);
    }
    return code;
  } catch (const Error& e) {
    std::fprintf(stderr, "wbvh: error: %s\n", e.what());
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wbvh: internal error: %s\n", e.what());
    return static_cast<int>(ExitCode::kError);
  }
}
