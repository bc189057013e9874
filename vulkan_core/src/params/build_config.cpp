#include "params/build_config.h"

#include "common/error.h"
#include "params/parameters.h"

namespace wbvh {

std::string to_string(Builder b) { return enum_name(kBuilderNames, b); }
Builder builder_from_string(const std::string& name) { return enum_value(kBuilderNames, name, "builder"); }

void validate(const BuildConfig& config) {
  RunParameters values;
  values.build = config;
  check_parameters(values);
}

}  // namespace wbvh
