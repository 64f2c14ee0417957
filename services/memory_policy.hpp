// How the rigloop process asks for memory. Long records (1e6 samples) are vectors of 8 MB that
// the estimators and scores allocate and free many times over; with glibc's defaults each of
// them comes fresh from the kernel and is faulted in page by page, which on the team's VM cost
// more than the fit itself (docs/performance.md, "Input and the whole identify command").
#pragma once

#include <cstddef>

namespace rigloop::services {

// Call once at the start of main, before any large allocation. It sets glibc malloc to keep
// freed memory for reuse (M_TRIM_THRESHOLD, a fixed M_MMAP_THRESHOLD of 32 MiB instead of the
// sliding one), reserves its heap in one 1 GiB step of address space (M_TOP_PAD; only what is
// touched becomes resident) and advises that heap for transparent huge pages, so a record is
// faulted in 2 MiB at a time where the kernel allows it. Only performance: no allocation
// changes size or content, and where a call is not supported the defaults stay.
void ConfigureMemoryForLargeRecords();

// Asks the kernel to back [data, data + bytes) with transparent huge pages when it is first
// touched (the 2 MiB-aligned part of it; nothing below 4 MiB). For one large buffer, in any
// process (the readers of services/io use it for file contents and tables). Only advice: no
// effect where THP is off, the contents are unchanged.
void AdviseHugePages(void* data, std::size_t bytes);

}  // namespace rigloop::services
