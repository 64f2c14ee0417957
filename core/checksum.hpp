// Integrity checksum for long sample records (drive files, responses) that cross process or file
// boundaries. A receiver recomputes it to reject truncated or corrupted records.
#pragma once

#include <cstdint>
#include <span>

namespace rigloop::core {

// 64-bit FNV-1a over the IEEE-754 bit patterns of `samples`, each taken as a little-endian
// uint64, followed by the sample count. Deterministic across processes and hosts with IEEE-754
// doubles. It detects truncation, reordering and bit flips; it is not a cryptographic hash.
std::uint64_t SampleChecksum(std::span<const double> samples);

}  // namespace rigloop::core
