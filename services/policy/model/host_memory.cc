#include "services/policy/model/host_memory.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>  // defines __GLIBC__ on glibc
#include <fstream>
#include <mutex>
#include <string>
#include <unordered_map>
#include <utility>

#include <c10/core/CPUAllocator.h>
#include <torch/version.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace msact::policy {

void KeepLargeHostBuffersForReuse() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_MAX, 0);         // large blocks from the heap, not fresh mappings
  mallopt(M_TRIM_THRESHOLD, -1);  // never give the heap's free top back to the kernel
  mallopt(M_ARENA_MAX, 1);        // every thread allocates from that one heap
#endif
}

namespace {

// [MiB] a "kB" field of /proc/self/status.
double ProcStatusMb(const std::string& field) {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind(field + ":", 0) == 0) return std::stod(line.substr(field.size() + 1)) / 1024;
  }
  return 0;
}

std::atomic<int64_t> tensor_bytes{0};
std::atomic<int64_t> tensor_peak_bytes{0};

// Every counted block: its size and the deleter of the allocator that made it. The data
// pointer stays the context (some LibTorch code allocates raw and asserts so).
std::mutex blocks_mutex;
std::unordered_map<void*, std::pair<int64_t, c10::DeleterFnPtr>>* blocks =
    new std::unordered_map<void*, std::pair<int64_t, c10::DeleterFnPtr>>();  // never destroyed

c10::DeleterFnPtr inner_raw_deleter = nullptr;

void FreeCounted(void* data) {
  std::pair<int64_t, c10::DeleterFnPtr> block{0, inner_raw_deleter};
  {
    std::lock_guard<std::mutex> lock(blocks_mutex);
    auto it = blocks->find(data);
    if (it != blocks->end()) {
      block = it->second;
      blocks->erase(it);
    }
  }
  tensor_bytes -= block.first;
  if (data != nullptr && block.second != nullptr) block.second(data);
}

// Delegates to the allocator it replaced and counts what is alive.
class CountingAllocator final : public c10::Allocator {
 public:
  explicit CountingAllocator(c10::Allocator* inner) : inner_(inner) {
    inner_raw_deleter = inner->raw_deleter();
  }
  c10::DeleterFnPtr raw_deleter() const override { return &FreeCounted; }
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 3)
  c10::DataPtr allocate(size_t n) override {
#else
  c10::DataPtr allocate(size_t n) const override {
#endif
    c10::DataPtr inner = inner_->allocate(n);
    void* data = inner.get();
    const c10::Device device = inner.device();
    // Only plain blocks (context == data, a function deleter) can be wrapped; others, and empty
    // ones, pass through uncounted.
    if (data == nullptr || inner.get_context() != data || inner.get_deleter() == nullptr) {
      return inner;
    }
    const c10::DeleterFnPtr deleter = inner.get_deleter();
    inner.release_context();
    {
      std::lock_guard<std::mutex> lock(blocks_mutex);
      (*blocks)[data] = {static_cast<int64_t>(n), deleter};
    }
    const int64_t now = tensor_bytes += static_cast<int64_t>(n);
    int64_t peak = tensor_peak_bytes.load();
    while (now > peak && !tensor_peak_bytes.compare_exchange_weak(peak, now)) {
    }
    return {data, data, &FreeCounted, device};
  }
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 3)
  void copy_data(void* dest, const void* src, std::size_t count) const override {
    default_copy_data(dest, src, count);
  }
#endif

 private:
  c10::Allocator* inner_;
};

constexpr double kBytesPerMb = 1024.0 * 1024.0;

}  // namespace

void TensorMemoryMeter::Install() {
  static std::once_flag once;
  std::call_once(once, [] {
    static CountingAllocator allocator(c10::GetCPUAllocator());
    c10::SetCPUAllocator(&allocator, /*priority=*/1);
  });
}

double TensorMemoryMeter::CurrentMb() { return std::max<int64_t>(0, tensor_bytes) / kBytesPerMb; }
double TensorMemoryMeter::PeakMb() { return std::max<int64_t>(0, tensor_peak_bytes) / kBytesPerMb; }
void TensorMemoryMeter::ResetPeak() { tensor_peak_bytes = tensor_bytes.load(); }

double PeakResidentMemoryMb() { return ProcStatusMb("VmHWM"); }

}  // namespace msact::policy
