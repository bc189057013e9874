#include "params/parameters.h"

#include <gtest/gtest.h>

#include <set>

#include "common/error.h"
#include "common/layout.h"

namespace wbvh {
namespace {

std::string error_of(const std::string& name, const std::string& text) {
  try {
    parse_parameter(find_parameter(name), text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Parameters, NamesFlagsAndJsonKeysAreUnique) {
  std::set<std::string> names, flags, keys;
  for (const Parameter& p : parameter_table()) {
    EXPECT_TRUE(names.insert(p.name).second) << p.name;
    EXPECT_TRUE(flags.insert(p.flag).second) << p.flag;
    if (!p.json_key.empty()) {
      EXPECT_TRUE(keys.insert(p.json_key).second) << p.json_key;
    }
    std::string flag = "--" + p.name;
    for (char& c : flag) c = c == '_' ? '-' : c;
    EXPECT_EQ(p.flag, flag) << "flags spell the parameter's name";
    EXPECT_FALSE(p.commands.empty()) << p.name;
  }
}

TEST(Parameters, DefaultsAreAllowedAndTheirTextReadsBack) {
  const RunParameters defaults;
  EXPECT_NO_THROW(check_parameters(defaults));
  for (const Parameter& p : parameter_table()) {
    if (p.type == ParameterType::kFlag) continue;
    const ParameterValue value = p.get(defaults);
    EXPECT_EQ(parse_parameter(p, parameter_text(p, value)), value) << p.name;
    RunParameters changed;
    p.put(changed, value);
    EXPECT_EQ(p.get(changed), value) << p.name;
  }
}

// Except the test hooks' (kSpecTest*), which no parameter sets.
TEST(Parameters, EveryTraceSpecializationConstantBelongsToOneParameter) {
  std::multiset<std::uint32_t> ids;
  for (const Parameter& p : parameter_table()) ids.insert(p.specialization_constants.begin(), p.specialization_constants.end());
  for (std::uint32_t id = 0; id < gpu::kTraceSpecCount; ++id)
    EXPECT_EQ(ids.count(id), id == gpu::kSpecTestTraversalSpin || id == gpu::kSpecTestCountSpeculation ? 0u : 1u)
        << "constant_id " << id;
  EXPECT_EQ(ids.size(), gpu::kTraceSpecCount - 2);
}

TEST(Parameters, ErrorsNameTheFlagAndTheRule) {
  EXPECT_EQ(error_of("spp", "0"), "--spp 0: must be between 1 and 1048576");
  EXPECT_EQ(error_of("arity", "5"), "--arity 5: must be 2, 4, 6 or 8");
  EXPECT_EQ(error_of("ploc_radius", "65"), "--ploc-radius 65: must be between 1 and 64");
  EXPECT_EQ(error_of("ct", "1e300"), "--ct 1e300: must be a finite number > 0");
  EXPECT_EQ(error_of("ct", "inf"), "--ct inf: must be a finite number > 0");
  EXPECT_EQ(error_of("ct", "0"), "--ct 0: must be a finite number > 0");
  EXPECT_EQ(error_of("ct", "abc"), "--ct abc: not a number; must be a finite number > 0");
  EXPECT_EQ(error_of("bounces", "65"), "--bounces 65: must be between 0 and 64");
  EXPECT_EQ(error_of("bounces", "-1"), "--bounces -1: not a whole number; must be between 0 and 64");
  EXPECT_EQ(error_of("nodes", "packed"), "--nodes packed: must be full or quantized");
  EXPECT_EQ(error_of("resolution", "16384x8193"),
            "--resolution 16384x8193: at most 67108864 cells (x times y), not 134234112");
  EXPECT_EQ(error_of("ct", "1.0000001"), "");
}

TEST(Parameters, RealsKeepEveryFloatDigit) {
  const Parameter& ct = find_parameter("ct");
  RunParameters v;
  ct.put(v, parse_parameter(ct, "1.0000001"));
  EXPECT_EQ(v.build.ct, 1.0000001f);
  EXPECT_EQ(parameter_text(ct, ct.get(v)), "1.0000001");
}

TEST(Parameters, LaunchesOfOneViewAreBounded) {
  RunParameters v;
  v.trace.spp = 1u << 16;
  v.trace.bounces = 16;
  try {
    check_parameters(v);
    FAIL() << "spp x (bounces + 1) above 2^20 must be refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("spp x (bounces + 1) = 1114112 launches"), std::string::npos) << e.what();
  }
}

// The CWBVH is 8-wide, has its own nodes and stack entries, and is GLSL only
// (Slang: exit 3, unsupported rather than wrong).
TEST(Parameters, CwbvhNamesWhatItCannotRunWith) {
  auto error_of_run = [](auto change) -> std::pair<std::string, ExitCode> {
    RunParameters v;
    v.build.arity = 8;
    v.trace.traversal = "cwbvh";
    change(v);
    try {
      check_parameters(v);
    } catch (const Error& e) {
      return {e.what(), e.code()};
    }
    return {"", ExitCode::kOk};
  };
  EXPECT_EQ(error_of_run([](RunParameters&) {}).first, "");
  EXPECT_NE(error_of_run([](RunParameters& v) { v.build.arity = 4; }).first.find("--traversal cwbvh with --arity 4"),
            std::string::npos);
  EXPECT_NE(error_of_run([](RunParameters& v) { v.trace.nodes = NodeFormat::kQuantized; })
                .first.find("--traversal cwbvh with --nodes quantized"),
            std::string::npos);
  EXPECT_NE(error_of_run([](RunParameters& v) { v.trace.stack_entry = StackEntry::kNodeDistance; })
                .first.find("--traversal cwbvh with --stack-entry node_distance"),
            std::string::npos);
  EXPECT_EQ(error_of_run([](RunParameters& v) { v.trace.language = "slang"; }).second, ExitCode::kUnsupported);
  RunParameters sorting_network;
  sorting_network.build.arity = 4;
  EXPECT_NO_THROW(check_parameters(sorting_network));
}

TEST(Parameters, JsonWriterFollowsTheKeys) {
  nlohmann::ordered_json trace;
  write_parameters(trace, default_parameters(), "trace", "gpu");
  EXPECT_EQ(trace["nodes"]["format"], "full");
  EXPECT_EQ(trace["workgroup"], nlohmann::ordered_json({32, 2}));
  nlohmann::ordered_json embree;
  write_parameters(embree, default_parameters(), "trace", "embree");
  EXPECT_FALSE(embree.contains("kernel"));
  EXPECT_EQ(embree["backend"], "gpu");
  EXPECT_EQ(embree["resolution"], nlohmann::ordered_json({256, 256}));
  EXPECT_FALSE(embree.contains("arity")) << "build parameters stay in the build block";
  // The driver's traversal takes our kernel mode and workgroup, not our BVH's layout or stack.
  nlohmann::ordered_json ray_query;
  write_parameters(ray_query, default_parameters(), "trace", "ray_query");
  EXPECT_EQ(ray_query["kernel"], "separated");
  EXPECT_EQ(ray_query["workgroup"], nlohmann::ordered_json({32, 2}));
  EXPECT_FALSE(ray_query.contains("nodes"));
  EXPECT_FALSE(ray_query.contains("stack_entry"));
  EXPECT_FALSE(ray_query.contains("fetch_threshold_requested"));
}

TEST(Parameters, BuildParametersApplyToOurBackendOnly) {
  for (const char* name : {"arity", "ct", "builder"}) {
    EXPECT_TRUE(applies_to(find_parameter(name), "gpu")) << name;
    EXPECT_FALSE(applies_to(find_parameter(name), "ray_query")) << name;
    EXPECT_FALSE(applies_to(find_parameter(name), "embree")) << name;
  }
  EXPECT_TRUE(applies_to(find_parameter("workgroup"), "ray_query"));
  EXPECT_FALSE(applies_to(find_parameter("workgroup"), "embree"));
  EXPECT_FALSE(applies_to(find_parameter("counters"), "ray_query"));
  EXPECT_TRUE(applies_to(find_parameter("spp"), "ray_query"));
}

}  // namespace
}  // namespace wbvh
