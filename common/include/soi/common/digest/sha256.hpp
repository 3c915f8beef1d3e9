// SHA-256 (OpenSSL's EVP) as lower-case hex: a published sea's content hash (host/serve) and the
// checksums a batch task records of its outputs (host/batch).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

#include "soi/common/core/status.hpp"

namespace soi {

std::string Sha256Hex(std::span<const std::uint8_t> bytes);
// The file's bytes, read in 1 MiB pieces; errors name the file.
Result<std::string> Sha256File(const std::filesystem::path& path);

}  // namespace soi
