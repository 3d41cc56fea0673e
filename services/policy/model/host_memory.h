#pragma once

namespace msact::policy {

/// Makes glibc's malloc keep freed large blocks in the process for reuse instead of returning
/// them to the kernel. LibTorch's CPU allocator goes through malloc, and glibc serves every
/// block above 32 MiB with a fresh mmap that is page-faulted in on first touch and unmapped on
/// free. A training step allocates hundreds of such blocks (the attention module alone runs on
/// B x K future frames) and 4-camera inference several, so with mmap each step paid again
/// for the same memory: the MSA's forward + backward on 80 frames took 5.6-7.9 s with mmap and
/// 2.9-3.2 s without, on this project's 2-core VM. Threads other than the main one allocate
/// from arenas of their own, small mmap-ed heaps that give memory back as eagerly, so all
/// threads share the main heap here: the policy service's inference thread ran a 4-camera ACT
/// in 2.5 s with its own arena and 1.3 s without, as fast as the main thread. The process's
/// resident memory then stays at its peak, which is what a training or serving process needs.
/// Call once, early in main, before worker threads start. glibc only; elsewhere a no-op, and moot
/// where the build links tcmalloc (services/policy/CMakeLists.txt), which keeps freed blocks for
/// reuse itself and fragments less: the paper's MSACT training step at 240x320 peaked at 8.1 GB
/// resident with tcmalloc and 14.4 GB with this setting.
void KeepLargeHostBuffersForReuse();

/// This process's peak resident memory since it started (VmHWM of /proc/self/status) [MiB];
/// 0 where that is unreadable. With KeepLargeHostBuffersForReuse the heap keeps what it had,
/// so this is what the process holds; for what one step needs use TensorMemoryMeter.
double PeakResidentMemoryMb();

/// Counts the bytes of LibTorch's CPU tensors (every allocation through c10's CPU allocator):
/// what a forward pass or training step needs, free of what the heap keeps for reuse (which
/// the process's resident size includes). Install once, before the tensors to count exist;
/// tensors allocated before are freed uncounted (the count cannot go below what was counted).
class TensorMemoryMeter {
 public:
  /// Puts the counting allocator in front of c10's CPU allocator (idempotent, thread-safe).
  static void Install();
  static double CurrentMb();  ///< [MiB] counted tensor bytes alive now
  static double PeakMb();     ///< [MiB] the most alive at once since the last ResetPeak
  static void ResetPeak();    ///< restarts the peak at the current count
};

}  // namespace msact::policy
