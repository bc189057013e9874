// `wbvh params`: the parameter table (params/parameters.h) that build, run
// and verify take their flags from; --json is what the harness's config
// schema is checked against.
#include <cstdio>

#include "cli/command.h"
#include "common/json_output.h"
#include "params/parameters.h"

namespace wbvh::cli {
namespace {

CommandAction setup(CLI::App&, GlobalOptions& global) {
  return [&global] {
    const nlohmann::ordered_json table = parameter_table_json();
    if (global.json) {
      emit_json(table);
      return 0;
    }
    std::printf("%-22s %-8s %-8s %-12s %s\n", "flag", "stage", "type", "default", "allowed");
    for (const auto& p : table["parameters"]) {
      std::string allowed;
      if (p.contains("choices")) allowed = p["choices"].dump();
      else if (p.contains("max_area")) allowed = "area <= " + p["max_area"].dump();
      else if (p.contains("maximum"))
        allowed = (p.contains("exclusive_minimum") ? "(" + p["exclusive_minimum"].dump() : "[" + p["minimum"].dump()) +
                  ", " + p["maximum"].dump() + "]";
      std::printf("%-22s %-8s %-8s %-12s %s\n", p["flag"].get<std::string>().c_str(),
                  p["stage"].get<std::string>().c_str(), p["type"].get<std::string>().c_str(),
                  p["default"].dump().c_str(), allowed.c_str());
    }
    for (const auto& c : table["constraints"]) std::printf("rule: %s\n", c["rule"].get<std::string>().c_str());
    return 0;
  };
}

}  // namespace
WBVH_COMMAND("params", "Print the build, trace and render parameters: flags, allowed values, defaults", setup);
}  // namespace wbvh::cli
