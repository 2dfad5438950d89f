#pragma once
// Process-wide allocator setting for gestalt's own programs (the CLI, the Python module's batch
// workers), never applied by the library: glibc hands a large freed block back to the kernel
// (munmap, or trimming the heap's top), and the next frame's buffers of the same size are then
// faulted in page by page again. Reading a PCD frame and scoring it allocate some 20 MB a frame,
// so a loop over a data set spends much of its time in page faults (docs/python.md measures it).
// Keeping freed memory in the process makes those buffers come back from the heap; memory use
// stays at the run's peak.
#include <cstdlib>
#include <cstring>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace gestalt::tools {

/// Sets glibc's trim threshold to 1 GiB and its mmap threshold to 32 MiB (glibc's largest), so
/// freed blocks stay in the process. Returns false (nothing changed) where the C library is not
/// glibc, or when the environment sets GESTALT_KEEP_FREED_MEMORY=0 (to measure without it).
inline bool keep_freed_memory() {
  const char* env = std::getenv("GESTALT_KEEP_FREED_MEMORY");
  if (env && std::strcmp(env, "0") == 0) return false;
#if defined(__GLIBC__)
  return mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1 && mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1;
#else
  return false;
#endif
}

}  // namespace gestalt::tools
