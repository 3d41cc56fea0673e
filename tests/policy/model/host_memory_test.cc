#include "services/policy/model/host_memory.h"

#include <gtest/gtest.h>
#include <malloc.h>
#include <torch/torch.h>

#include <cstdlib>
#include <cstring>
#include <vector>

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

// The peak covers a block larger than anything the process touched before.
TEST(HostMemoryTest, PeakResidentMemoryCoversATouchedBlock) {
  const double before_mb = PeakResidentMemoryMb();
  ASSERT_GT(before_mb, 0);
  constexpr size_t kBytes = size_t{512} << 20;
  const std::vector<char> block(kBytes, 1);
  EXPECT_GE(PeakResidentMemoryMb(), before_mb + 300) << "block of " << block.size();
}

// The meter counts tensors alive, not what the heap keeps: a freed tensor leaves the count and
// stays in the peak until the peak is reset.
TEST(HostMemoryTest, TensorMemoryMeterCountsTensorsAlive) {
  TensorMemoryMeter::Install();
  TensorMemoryMeter::ResetPeak();
  const double before_mb = TensorMemoryMeter::CurrentMb();
  {
    const torch::Tensor block = torch::ones({64, 1024, 1024}, torch::kUInt8);  // 64 MiB
    EXPECT_NEAR(TensorMemoryMeter::CurrentMb(), before_mb + 64, 1);
  }
  EXPECT_NEAR(TensorMemoryMeter::CurrentMb(), before_mb, 1);
  EXPECT_NEAR(TensorMemoryMeter::PeakMb(), before_mb + 64, 1);
  TensorMemoryMeter::ResetPeak();
  EXPECT_NEAR(TensorMemoryMeter::PeakMb(), before_mb, 1);
}

}  // namespace
}  // namespace msact::policy
