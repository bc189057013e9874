#include "bvh/config.h"

#include <cmath>
#include <sstream>

#include "bvh/params.h"
#include "common/error.h"
#include "common/layout.h"

namespace wbvh {
namespace {

template <typename T>
[[noreturn]] void reject(const char* flag, T value, const char* rule) {
  std::ostringstream message;
  message << flag << ' ' << value << ": " << rule;
  throw Error(message.str());
}

void require_positive_cost(const char* flag, float value) {
  if (!(std::isfinite(value) && value > 0.0f)) reject(flag, value, "must be a finite number > 0");
}

}  // namespace

std::string to_string(Builder b) {
  switch (b) {
    case Builder::kPloc:
      return "ploc";
    case Builder::kLbvh:
      return "lbvh";
  }
  throw Error("unknown builder value " + std::to_string(static_cast<int>(b)));
}

Builder builder_from_string(const std::string& name) {
  if (name == "ploc") return Builder::kPloc;
  if (name == "lbvh") return Builder::kLbvh;
  throw Error("--builder " + name + ": must be ploc or lbvh");
}

void validate(const BuildConfig& config) {
  if (config.arity != 2 && config.arity != 4 && config.arity != 6 && config.arity != 8) {
    reject("--arity", config.arity, "must be 2, 4, 6 or 8");
  }
  require_positive_cost("--ct", config.ct);
  require_positive_cost("--ci", config.ci);
  // The device's nearest-neighbour search keeps its window of boxes in registers.
  if (config.ploc_radius < 1 || config.ploc_radius > WBVH_PLOC_MAX_RADIUS) {
    reject("--ploc-radius", config.ploc_radius,
           ("must be between 1 and " + std::to_string(WBVH_PLOC_MAX_RADIUS)).c_str());
  }
  if (config.max_leaf_size < 1 || config.max_leaf_size > gpu::kMaxLeafSize) {
    reject("--max-leaf-size", config.max_leaf_size, "must be between 1 and 15");
  }
}

}  // namespace wbvh
