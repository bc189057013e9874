#pragma once
#include <stdexcept>
#include <string>

namespace wbvh {

// Process exit codes of `wbvh`; the harness maps them to run statuses.
enum class ExitCode : int {
  kOk = 0,
  kError = 1,          // bad input (scene, views, parameters) or internal error
  kUsage = 2,          // unknown flag, missing argument (CLI11)
  kUnsupported = 3,    // the requested variant cannot run on this device
  kCheckFailed = 4,    // --check / verify found a violation
  kFenceTimeout = 10,  // a dispatch did not finish within --timeout-s
  kDeviceLost = 11,
  kOutOfMemory = 12,
};

// Every error the core reports: a message for people (stderr) and the exit
// code the process ends with.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message, ExitCode code = ExitCode::kError)
      : std::runtime_error(message), code_(code) {}
  ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

}  // namespace wbvh
