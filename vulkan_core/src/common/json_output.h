#pragma once
#include <cstdio>
#include <nlohmann/json.hpp>

namespace wbvh {

// Version of every JSON document `wbvh` prints; bump on incompatible changes.
inline constexpr int kJsonSchemaVersion = 1;

// A document with schema_version first.
inline nlohmann::ordered_json versioned(nlohmann::ordered_json doc) {
  nlohmann::ordered_json out;
  out["schema_version"] = kJsonSchemaVersion;
  for (auto& [key, value] : doc.items()) out[key] = value;
  return out;
}

// Prints one JSON document (with schema_version first) on stdout.
inline void emit_json(nlohmann::ordered_json doc) {
  std::printf("%s\n", versioned(std::move(doc)).dump(2).c_str());
  std::fflush(stdout);
}

}  // namespace wbvh
