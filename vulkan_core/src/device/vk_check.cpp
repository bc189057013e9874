#include "device/vk_check.h"

#include <cstdio>
#include <unistd.h>

#include "common/error.h"

namespace wbvh {

const char* vk_result_name(VkResult result) {
  switch (result) {
#define WBVH_RESULT(name) \
  case name:              \
    return #name;
    WBVH_RESULT(VK_SUCCESS)
    WBVH_RESULT(VK_NOT_READY)
    WBVH_RESULT(VK_TIMEOUT)
    WBVH_RESULT(VK_INCOMPLETE)
    WBVH_RESULT(VK_ERROR_OUT_OF_HOST_MEMORY)
    WBVH_RESULT(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    WBVH_RESULT(VK_ERROR_INITIALIZATION_FAILED)
    WBVH_RESULT(VK_ERROR_DEVICE_LOST)
    WBVH_RESULT(VK_ERROR_MEMORY_MAP_FAILED)
    WBVH_RESULT(VK_ERROR_LAYER_NOT_PRESENT)
    WBVH_RESULT(VK_ERROR_EXTENSION_NOT_PRESENT)
    WBVH_RESULT(VK_ERROR_FEATURE_NOT_PRESENT)
    WBVH_RESULT(VK_ERROR_INCOMPATIBLE_DRIVER)
    WBVH_RESULT(VK_ERROR_TOO_MANY_OBJECTS)
    WBVH_RESULT(VK_ERROR_FORMAT_NOT_SUPPORTED)
    WBVH_RESULT(VK_ERROR_FRAGMENTED_POOL)
    WBVH_RESULT(VK_ERROR_UNKNOWN)
    WBVH_RESULT(VK_ERROR_OUT_OF_POOL_MEMORY)
    WBVH_RESULT(VK_ERROR_INVALID_SHADER_NV)
#undef WBVH_RESULT
    default:
      return "VkResult(unknown)";
  }
}

void vk_check(VkResult result, const std::string& what) {
  if (result == VK_SUCCESS) return;
  const std::string detail = what + ": " + vk_result_name(result);
  switch (result) {
    case VK_ERROR_DEVICE_LOST:
      throw Error("device lost while " + detail +
                      " (the driver reset the device: a kernel crashed or ran too long)",
                  ExitCode::kDeviceLost);
    case VK_ERROR_OUT_OF_DEVICE_MEMORY:
    case VK_ERROR_OUT_OF_HOST_MEMORY:
      throw Error("out of memory while " + detail + " (try a smaller scene or resolution)",
                  ExitCode::kOutOfMemory);
    default:
      throw Error(detail);
  }
}

void exit_hung_dispatch(const std::string& label, double waited_s) {
  std::fprintf(stderr,
               "wbvh: error: dispatch '%s' did not finish within %.1f s (fence timeout); "
               "the kernel is hung or too slow: raise --timeout-s if it is only slow\n",
               label.c_str(), waited_s);
  std::fflush(stderr);
  _exit(static_cast<int>(ExitCode::kFenceTimeout));
}

}  // namespace wbvh
