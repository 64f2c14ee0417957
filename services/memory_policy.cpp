#include "services/memory_policy.hpp"

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>

namespace rigloop::services {
namespace {

constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;

}  // namespace

void AdviseHugePages(void* data, std::size_t bytes) {
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (begin + kHugePage - 1) & ~(kHugePage - 1);
  const std::uintptr_t last = (begin + bytes) & ~(kHugePage - 1);
  if (last >= first + kHugePage) {
    // Advice only: an error (no THP in this kernel) leaves ordinary pages, which is correct.
    (void)::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
  }
}

void ConfigureMemoryForLargeRecords() {
  // glibc caps the threshold at 32 MiB on 64-bit; above it allocations stay mmap-ed.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 1 << 30);
  // One allocation below the threshold makes malloc extend its heap now, by the pad; freed at
  // once, the space stays in the heap (trim threshold).
  const auto before = reinterpret_cast<std::uintptr_t>(::sbrk(0));
  void* volatile probe = std::malloc(1 << 20);  // volatile: the pair is not optimised away
  std::free(probe);
  const auto after = reinterpret_cast<std::uintptr_t>(::sbrk(0));
  if (after > before) AdviseHugePages(reinterpret_cast<void*>(before), after - before);
}

}  // namespace rigloop::services
