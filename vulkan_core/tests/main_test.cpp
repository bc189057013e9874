// The core's tests' main: every test runs on the CPU driver (lavapipe), whatever the
// machine's default device, since exact counters, images and Embree agreement assume it
// (a GPU divides approximately and flushes denormals). Contexts that name no device take
// a CPU device (pin_device_type), and the wbvh processes the tests start get the same
// through WBVH_DEVICE_TYPE; WBVH_DEVICE, which would point them elsewhere, is cleared.
// A machine without a CPU driver fails the tests that need a device, naming the devices.
#include <gtest/gtest.h>

#include <cstdlib>

#include "device/context.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  wbvh::pin_device_type("cpu");
  setenv("WBVH_DEVICE_TYPE", "cpu", 1);
  unsetenv("WBVH_DEVICE");
  return RUN_ALL_TESTS();
}
