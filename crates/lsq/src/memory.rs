//! Transparent huge pages for large buffers.
//!
//! Every page a solve writes is fresh from the kernel, which zeroes and maps it on the
//! first write. With 4 KiB pages that is one fault per 4 KiB: at a million unknowns the
//! Cholesky factor alone (~1 GB) took 230 000 faults, 6 % of an f_bp run. Where the
//! kernel offers huge pages on request (Linux THP in `madvise` mode), advising a buffer
//! makes it 2 MiB pages: 512 times fewer faults. The advice changes how memory is
//! backed, never what it holds.
//!
//! [`available_bytes`] is what a factor may take by default: a solve that would need
//! more stops before it allocates instead of meeting the out-of-memory killer.

/// The memory the machine can give now without swapping: `MemAvailable` of
/// `/proc/meminfo` on Linux (free memory plus the page cache the kernel can drop).
/// `None` where it is not known (other systems, no `/proc`); the caller then has no
/// machine cap, only its own.
pub fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_mem_available(&text)
}

/// `MemAvailable:   123456 kB` → bytes.
fn parse_mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line["MemAvailable:".len()..].split_whitespace();
    let value: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") => value.checked_mul(1024),
        _ => None,
    }
}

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
    use super::{advise_huge_pages, parse_mem_available};

    #[test]
    fn mem_available_is_read_in_bytes() {
        let text = "MemTotal:       24576000 kB\nMemFree:  100 kB\nMemAvailable:   20000000 kB\n";
        assert_eq!(parse_mem_available(text), Some(20_000_000 * 1024));
        assert_eq!(parse_mem_available("MemFree: 3 kB\n"), None);
        assert_eq!(parse_mem_available("MemAvailable: 3 MB\n"), None);
        // This machine: Linux has the line, and a machine that runs the tests has more
        // than 64 MiB available.
        #[cfg(target_os = "linux")]
        assert!(super::available_bytes().is_some_and(|b| b > 64 << 20));
    }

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
