// `wbvh selftest`: one small dispatch checked on the host; with --hang, a
// dispatch that never ends, to show the fence timeout at work.
#include <cstdio>
#include <vector>

#include "cli/session.h"
#include "common/error.h"
#include "common/json_output.h"
#include "device/commands.h"
#include "device/info.h"

namespace wbvh::cli {
namespace {

CommandAction setup(CLI::App& sub, GlobalOptions& global) {
  auto hang = std::make_shared<bool>(false);
  sub.add_flag("--hang", *hang, "Dispatch a kernel that never finishes (exits with the fence-timeout code)");
  return [&global, hang] {
    DeviceSession session(global);
    Commands commands(session.context);
    if (*hang) {
      Buffer flag(session.context, 8, "spin state");
      commands.fill(flag, 0);
      commands.barrier();
      commands.dispatch(session.pipelines.get({"test/spin", {}, 1, 0}), {&flag}, 1);
      commands.submit_and_wait("test/spin");
      throw Error("internal: the spinning kernel finished");
    }
    struct Push { std::uint32_t count, multiplier; } push{100000, 3};
    Buffer values(session.context, push.count * 4, "values");
    const std::uint32_t workgroup = 64;
    commands.dispatch(session.pipelines.get({"test/iota", {workgroup}, 1, sizeof(Push)}), {&values}, push,
                      (push.count + workgroup - 1) / workgroup);
    commands.submit_and_wait("test/iota");
    const auto result = values.download_vector<std::uint32_t>(push.count);
    for (std::uint32_t i = 0; i < push.count; ++i)
      if (result[i] != i * push.multiplier)
        throw Error("selftest: values[" + std::to_string(i) + "] = " + std::to_string(result[i]) + ", expected " +
                        std::to_string(i * push.multiplier),
                    ExitCode::kCheckFailed);
    if (global.json)
      emit_json({{"device", describe_device(session.context.physical_device(), session.context.device_index())},
                 {"selftest", "passed"}});
    else
      std::printf("selftest passed on %s\n", session.context.properties().deviceName);
    return 0;
  };
}

}  // namespace
WBVH_COMMAND("selftest", "Run a small dispatch and check it (--hang: test the fence timeout)", setup);
}  // namespace wbvh::cli
