#pragma once
#include <vulkan/vulkan.h>

#include <string>

namespace wbvh {

// Throws wbvh::Error for a failed Vulkan call, naming what was being done;
// device loss and memory exhaustion get their own exit codes and wording.
void vk_check(VkResult result, const std::string& what);
const char* vk_result_name(VkResult result);

// Ends the process at once for a dispatch that never finished: unwinding
// would destroy objects the hung device still uses and wait forever.
[[noreturn]] void exit_hung_dispatch(const std::string& label, double waited_s);

}  // namespace wbvh
