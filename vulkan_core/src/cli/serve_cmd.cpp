// `wbvh serve`: runs on request, one JSON object per line on stdin and one
// reply per line on stdout, so that the harness can interleave the samples
// of the runs it compares (docs/measurement.md, "Interleaved rounds"). The
// device, the meshes, the built BVHs and the pipelines stay cached between
// runs (cli/prepared_run.h). Requests (docs/json.md, "wbvh serve"):
//   {"request": "prepare", "run": ID, "arguments": [the flags of `wbvh run`],
//    "renders_per_sample": [N per view, optional]} -> {"ok": true, "run": ID, "renders_per_sample": [...]}
//   {"request": "sample", "run": ID}   -> {"ok": true, "run": ID, "sample": {...}}
//   {"request": "finish", "run": ID}   -> {"ok": true, "run": ID, "document": what `wbvh run --json` prints}
//   {"request": "drop", "run": ID}     -> {"ok": true, "run": ID} (the run is gone, unreported)
//   {"request": "quit"}
// A failed request answers {"ok": false, "run": ID, "error": TEXT, "exit_code": N}
// with the code `wbvh run` would exit with; a run whose prepare or sample
// failed is gone. After a fence timeout or a lost device the process exits
// with that code: its device is no longer usable.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <string>

#include "cli/parameter_options.h"
#include "cli/prepared_run.h"
#include "common/error.h"
#include "common/json_output.h"

namespace wbvh::cli {
namespace {

void reply(const nlohmann::ordered_json& message) {
  std::printf("%s\n", message.dump().c_str());
  std::fflush(stdout);
}

RunInputs parse_arguments(const nlohmann::json& arguments) {
  if (!arguments.is_array() || !std::all_of(arguments.begin(), arguments.end(), [](const auto& a) { return a.is_string(); }))
    throw Error("prepare: \"arguments\" must be a list of strings (the flags of `wbvh run`)", ExitCode::kUsage);
  CLI::App app{"wbvh serve prepare"};
  RunInputs inputs;
  std::unique_ptr<ParameterOptions> parameters;
  add_run_options(app, inputs, parameters);
  std::vector<std::string> reversed;  // CLI11 takes a vector last argument first
  for (auto it = arguments.rbegin(); it != arguments.rend(); ++it) reversed.push_back(it->get<std::string>());
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    throw Error(std::string("prepare: ") + e.what(), ExitCode::kUsage);
  }
  inputs.parameters = parameters->values();
  return inputs;
}

std::vector<std::uint32_t> parse_renders(const nlohmann::json& renders) {
  if (!renders.is_array() || !std::all_of(renders.begin(), renders.end(), [](const auto& n) {
        return n.is_number_unsigned() && n.template get<std::uint64_t>() >= 1 && n.template get<std::uint64_t>() <= 1u << 16;
      }))
    throw Error("prepare: \"renders_per_sample\" must be a list of integers from 1 to 65536, one per view",
                ExitCode::kUsage);
  return renders.get<std::vector<std::uint32_t>>();
}

// Answers one request line; returns false on quit.
bool answer(const std::string& line, RunResources& resources, std::map<std::string, std::unique_ptr<PreparedRun>>& runs) {
  nlohmann::json request;
  std::string id;
  try {
    request = nlohmann::json::parse(line);
    if (!request.is_object() || !request.contains("request") || !request["request"].is_string())
      throw Error("a request is a JSON object with a \"request\" string", ExitCode::kUsage);
    const std::string kind = request["request"];
    if (kind == "quit") return false;
    if (!request.contains("run") || !request["run"].is_string())
      throw Error("request \"" + kind + "\" needs a \"run\" string naming the run", ExitCode::kUsage);
    id = request["run"];
    if (kind == "prepare") {
      if (runs.count(id)) throw Error("run \"" + id + "\" is prepared already", ExitCode::kUsage);
      RunInputs inputs = parse_arguments(request.value("arguments", nlohmann::json::array()));
      inputs.renders_per_sample = parse_renders(request.value("renders_per_sample", nlohmann::json::array()));
      const auto& prepared = runs[id] = std::make_unique<PreparedRun>(resources, std::move(inputs));
      reply({{"ok", true}, {"run", id}, {"renders_per_sample", prepared->renders_per_sample()}});
      return true;
    }
    const auto found = runs.find(id);
    if (kind != "sample" && kind != "finish" && kind != "drop")
      throw Error("unknown request \"" + kind + "\" (prepare, sample, finish, drop or quit)", ExitCode::kUsage);
    if (found == runs.end()) throw Error("no prepared run \"" + id + "\"", ExitCode::kUsage);
    if (kind == "drop") {
      runs.erase(found);
      reply({{"ok", true}, {"run", id}});
    } else if (kind == "sample") {
      try {
        reply({{"ok", true}, {"run", id}, {"sample", to_json(found->second->sample())}});
      } catch (...) {
        runs.erase(found);  // a run stopped by a failed render check cannot go on
        throw;
      }
    } else {
      const nlohmann::ordered_json document = versioned(found->second->finish());
      runs.erase(found);
      reply({{"ok", true}, {"run", id}, {"document", document}});
    }
  } catch (const nlohmann::json::exception& e) {
    reply({{"ok", false}, {"run", id}, {"error", std::string("not a JSON request: ") + e.what()},
           {"exit_code", static_cast<int>(ExitCode::kUsage)}});
  } catch (const Error& e) {
    reply({{"ok", false}, {"run", id}, {"error", e.what()}, {"exit_code", static_cast<int>(e.code())}});
    if (e.code() == ExitCode::kFenceTimeout || e.code() == ExitCode::kDeviceLost) throw;
  } catch (const std::exception& e) {
    reply({{"ok", false}, {"run", id}, {"error", std::string("internal error: ") + e.what()},
           {"exit_code", static_cast<int>(ExitCode::kError)}});
  }
  return true;
}

CommandAction setup(CLI::App&, GlobalOptions& global) {
  return [&global] {
    RunResources resources(global);
    std::map<std::string, std::unique_ptr<PreparedRun>> runs;
    std::string line;
    while (std::getline(std::cin, line)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      if (!answer(line, resources, runs)) break;
    }
    return 0;
  };
}

}  // namespace
WBVH_COMMAND("serve", "Prepare runs, take their timed samples and finish them on request (JSON lines on stdin/stdout)",
             setup);
}  // namespace wbvh::cli
