#include "services/policy/model/host_memory.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdlib>
#include <cstring>

namespace msact::policy {
namespace {

// A block far above glibc's largest mmap threshold (32 MiB) comes from the heap once the
// setting is made, and its memory stays in the process after free.
TEST(HostMemoryTest, LargeBlocksComeFromTheHeapAndStayForReuse) {
  KeepLargeHostBuffersForReuse();
  constexpr size_t kBytes = size_t{96} << 20;
  const size_t mapped_before = mallinfo2().hblkhd;
  void* block = std::malloc(kBytes);
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, kBytes);
  EXPECT_LT(mallinfo2().hblkhd, mapped_before + kBytes) << "served by a fresh mmap";
  std::free(block);
  EXPECT_GE(mallinfo2().fordblks, kBytes) << "returned to the kernel instead of kept";
}

}  // namespace
}  // namespace msact::policy
