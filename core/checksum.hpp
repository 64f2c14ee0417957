// Integrity checksum for long sample records (drive files, responses) that cross process or file
// boundaries. A receiver recomputes it to reject truncated or corrupted records.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

namespace rigloop::core {

// 64-bit FNV-1a over the IEEE-754 bit patterns of `samples`, each taken as a little-endian
// uint64, followed by the sample count. Deterministic across processes and hosts with IEEE-754
// doubles. It detects truncation, reordering and bit flips; it is not a cryptographic hash.
std::uint64_t SampleChecksum(std::span<const double> samples);

// 64-bit FNV-1a over the bytes of `text`, followed by its length as a little-endian uint64:
// the digest of a canonical text (a rig config's keys and values), the same on every host.
std::uint64_t TextChecksum(std::string_view text);

}  // namespace rigloop::core
