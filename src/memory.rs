//! How the process's allocator gives memory back.
//!
//! glibc's `malloc` serves a block of 128 KiB or more with a mapping of its
//! own, returned to the system when it is freed; but after such a block is
//! freed it raises that threshold to the block's size (up to 32 MiB), so
//! later blocks below it come from its heaps, whose freed pages stay with
//! the process. Loading a large scene frees many blocks of a few
//! megabytes (the hierarchy's subtrees as they are built, the boxes of
//! their items): a million triangles left 35 MB of them resident at the
//! end of the build, as much as the hierarchy itself. A fixed threshold
//! keeps large blocks in mappings of their own, so what is freed leaves.

/// Blocks of this size or more get mappings of their own, freed at once.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD: libc::c_int = 1 << 20;

/// Makes the allocator give large freed blocks back to the system at
/// once (glibc; elsewhere nothing to do). For the binaries, at their
/// start, before any thread is started.
pub fn return_large_blocks() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only changes the allocator's parameters; it is
    // called before other threads allocate. Failure leaves the defaults.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
    }
}
