#pragma once
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

// The readers take a path; an anonymous in-memory file (memfd) gives them one
// without touching the disk, rewritten for every fuzz input.
class InMemoryFile {
 public:
  InMemoryFile() : fd_(memfd_create("wbvh-fuzz", 0)) {
    if (fd_ < 0) std::abort();
  }
  // The path of a file holding exactly `data`.
  std::string write(const std::uint8_t* data, std::size_t size) const {
    if (ftruncate(fd_, 0) != 0) std::abort();
    for (std::size_t done = 0; done < size;) {
      const ssize_t n = pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
      if (n <= 0) std::abort();
      done += static_cast<std::size_t>(n);
    }
    return "/proc/self/fd/" + std::to_string(fd_);
  }

 private:
  int fd_;
};
