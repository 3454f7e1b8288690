//! Transparent huge pages for large buffers.
//!
//! Every page a solve writes is fresh from the kernel, which zeroes and maps it on the
//! first write. With 4 KiB pages that is one fault per 4 KiB: at a million unknowns the
//! Cholesky factor alone (~1 GB) took 230 000 faults, 6 % of an f_bp run. Where the
//! kernel offers huge pages on request (Linux THP in `madvise` mode), advising a buffer
//! makes it 2 MiB pages: 512 times fewer faults. The advice changes how memory is
//! backed, never what it holds.

/// Advise the kernel to back the whole 2 MiB pages inside `[ptr, ptr + bytes)` with
/// transparent huge pages. Does nothing off Linux, for ranges that hold no whole huge
/// page, or where the kernel has no THP support.
///
/// # Safety
/// The range must lie inside one live allocation of the caller.
pub unsafe fn advise_huge_pages(ptr: *const u8, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = ptr as usize;
        let (lo, hi) = (start.next_multiple_of(HUGE), (start + bytes) / HUGE * HUGE);
        if hi > lo {
            // SAFETY: [lo, hi) lies inside the caller's allocation; MADV_HUGEPAGE only
            // changes how the pages are backed. A failure is harmless and ignored.
            unsafe {
                libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (ptr, bytes);
}

#[cfg(test)]
mod tests {
    use super::advise_huge_pages;

    #[test]
    fn advice_keeps_the_contents() {
        // Odd offsets and lengths, so that the advised range starts and ends inside
        // the buffer and pages on both sides keep 4 KiB backing.
        let mut v: Vec<u64> = (0..3_000_001u64)
            .map(|i| i.wrapping_mul(0x9e37_79b9))
            .collect();
        let before = v.clone();
        // SAFETY: ranges inside v.
        unsafe {
            advise_huge_pages(v.as_ptr().cast::<u8>().add(12_345), 8 * 2_000_000);
            advise_huge_pages(v.as_ptr().cast(), 0);
        }
        assert_eq!(v, before);
        for x in v.iter_mut().step_by(4096) {
            *x ^= 1;
        }
        assert!(
            v.iter()
                .zip(&before)
                .step_by(4096)
                .all(|(a, b)| *a == b ^ 1)
        );
    }
}
