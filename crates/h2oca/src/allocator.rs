//! The C allocator's policy for this program's pattern of allocation.
//!
//! glibc hands a freed block above its mapping threshold (128 KiB, adapting up to 32 MiB)
//! back to the system at once, and gives the next one fresh pages that the kernel must zero
//! on first touch. The network's tensors are such blocks (a batch of 256 windows holds
//! 25 MB feed-forward activations), allocated and freed again at every layer of every step:
//! with glibc's defaults a training step at batch 256 spent most of its time in page faults
//! (`h2oca bench`: 4.6 s a step, 17.7 s of system time in a 44 s run; with freed memory
//! kept, 2.8 s a step and 1.8 s in a 29 s run). So the process keeps what it frees for its
//! next allocations.

/// Keeps freed memory in the process for reuse. Call first thing in `main`.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only sets two of the allocator's thresholds (it takes the allocator's
    // own lock); it is called before the program starts any thread.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, i32::MAX);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}
