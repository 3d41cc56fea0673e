#include "services/policy/model/host_memory.h"

#include <cstdlib>  // defines __GLIBC__ on glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace msact::policy {

void KeepLargeHostBuffersForReuse() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_MAX, 0);              // large blocks from the heap, not fresh mappings
  mallopt(M_TRIM_THRESHOLD, 1 << 30);  // keep up to 1 GiB of free heap top for reuse
  mallopt(M_ARENA_MAX, 1);             // every thread allocates from that one heap
#endif
}

}  // namespace msact::policy
