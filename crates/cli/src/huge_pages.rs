//! The system allocator, with large blocks backed by transparent huge pages where the
//! kernel offers them on request (Linux `madvise` mode).
//!
//! Every page a solve touches is fresh from the kernel, which zeroes and maps it on the
//! first write; with 4 KiB pages a million-unknown f_cp solve took 328 000 page faults
//! (Jacobians, JᵀJ, occurrence lists, orderings' graphs, per-step point arrays), with
//! this advice 93 000, and ran 5–10 % faster (glibc's `glibc.malloc.hugetlb=1` tunable
//! does the like, but it can only be set before the process starts). The advice
//! changes how memory is backed, never what it holds.

use std::alloc::{GlobalAlloc, Layout, System};

/// Blocks from this size on get the advice (only the whole 2 MiB pages inside a block
/// are advised, so nothing outside it is ever backed; smaller blocks rarely hold one).
const FROM_BYTES: usize = 4 << 20;

/// The global allocator of the `cpmesh` binary (and of a program built with
/// [`crate::main_with`] that declares it `#[global_allocator]`): the system allocator
/// with huge-page advice for blocks from 4 MiB.
#[derive(Debug)]
pub struct HugePageHint;

impl HugePageHint {
    #[inline]
    fn advise(ptr: *mut u8, size: usize) {
        if size >= FROM_BYTES && !ptr.is_null() {
            // SAFETY: [ptr, ptr + size) is the block just allocated.
            unsafe { cpmesh_lsq::memory::advise_huge_pages(ptr, size) };
        }
    }
}

// SAFETY: every call is forwarded to `System` unchanged; `advise` only gives the kernel
// a hint about memory inside the returned block.
unsafe impl GlobalAlloc for HugePageHint {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        Self::advise(p, layout.size());
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        Self::advise(p, layout.size());
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        Self::advise(p, new_size);
        p
    }
}
