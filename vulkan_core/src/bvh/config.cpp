#include "bvh/config.h"

#include "common/error.h"
#include "params/parameters.h"

namespace wbvh {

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
  throw Error("unknown builder " + name);
}

void validate(const BuildConfig& config) {
  RunParameters values;
  values.build = config;
  check_parameters(values);
}

}  // namespace wbvh
