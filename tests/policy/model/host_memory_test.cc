#include "services/policy/model/host_memory.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <torch/torch.h>

#include <vector>

namespace msact::policy {
namespace {

// Minor page faults this process has taken so far.
long MinorPageFaults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

// A tensor far above glibc's largest mmap threshold (32 MiB), freed and allocated again, is
// served from memory the process holds: touching it again takes almost none of the page faults
// of a fresh mapping (one per 4 KiB page). Whichever allocator the build links: glibc's
// malloc with the setting, or tcmalloc.
TEST(HostMemoryTest, ALargeFreedTensorIsReusedWithoutPageFaults) {
  KeepLargeHostBuffersForReuse();
  constexpr int64_t kBytes = int64_t{96} << 20;
  torch::ones({kBytes}, torch::kUInt8);
  const long before = MinorPageFaults();
  const torch::Tensor again = torch::full({kBytes}, 2, torch::kUInt8);
  const long faults = MinorPageFaults() - before;
  EXPECT_EQ(again[kBytes - 1].item<uint8_t>(), 2);
  EXPECT_LT(faults, kBytes / 4096 / 10) << "the block was mapped afresh";
}

// The peak covers a block larger than anything the process holds or held.
TEST(HostMemoryTest, PeakResidentMemoryCoversATouchedBlock) {
  const double before_mb = PeakResidentMemoryMb();
  ASSERT_GT(before_mb, 0);
  const size_t bytes = static_cast<size_t>(before_mb + 400) << 20;
  const std::vector<char> block(bytes, 1);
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
