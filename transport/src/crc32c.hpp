// CRC-32C (Castagnoli), the frame checksum of docs/protocol.md. Hardware
// instruction when the build targets SSE4.2 (x86-64-v2 does), else a table.
#pragma once

#include <cstddef>
#include <cstdint>

namespace freefloat::transport::detail {

std::uint32_t crc32c(const void* data, std::size_t size);

}  // namespace freefloat::transport::detail
