#pragma once
#include <cstddef>
#include <span>
#include <string>

namespace wbvh {

// SHA-256 of `data` as 64 lowercase hex digits (OpenSSL EVP).
std::string sha256_hex(std::span<const std::byte> data);

}  // namespace wbvh
