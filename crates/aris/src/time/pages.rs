//! Faulting in the pages of fresh output memory before it is written.
//!
//! A large output (the time history's rows, the frequency response's channels) is fresh
//! anonymous memory: its first write to each 4 KiB page costs a page fault. Faulting a range
//! in one system call, `madvise(MADV_POPULATE_WRITE)` (Linux ≥ 5.14), maps the same pages
//! without a trap per page; measured on this project's 2-core virtual machine with a C probe,
//! 38 MB written once by one thread: 13.7 ms with a fault per page, 7.6 ms populated first.
//! The call does not change the memory's contents (the pages read as before: zeros for fresh
//! memory), so a caller that then writes every element sees exactly what it would have seen
//! without it. Where the call is refused (an older kernel, another system) the pages are
//! touched instead, one write per page, which is what the first write would have done anyway.
//!
//! **Why 4 KiB pages, not transparent huge pages.** A 2 MiB page costs one fault instead of
//! 512, and the C probe of issue 8 faulted 208 MB on two threads in 21–25 ms against 46–52 ms.
//! But with the usual `defrag = madvise` setting (this machine's), a `MADV_HUGEPAGE` range
//! is compacted synchronously on fault when no free 2 MiB block is at hand. Measured on the
//! time-history workload itself (24 coordinates, 1e6 steps, 26 rows of 8 MB, `MADV_HUGEPAGE`
//! on each row's 2 MiB-aligned interior before the prefault, alternating with the 4 KiB
//! build, 2026-12-15, load 6–7): 0.74–1.1× the 4 KiB time (median 0.79, 6 pairs) with free
//! 2 MiB blocks at hand; with the page cache filled to leave about 20 of them, one call in four
//! 7.8× slower; with free memory fragmented (every other 4 KiB page of 11 GB held by
//! another process, the remaining free 2 MiB blocks taken), 4.4–6.6× slower in four pairs of
//! five (`compact_stall` counted the stalls). Measured again on a fresh machine of the same
//! kind (2026-12-15, C probe, 208 MB populated per call, five runs of 8 calls, no compaction
//! stalls): 12–22 ms on two threads with huge pages against 29–35 ms without, but 7 calls of
//! 40 took 108–426 ms: the free
//! 2 MiB blocks they were given had been handed back to the host (the guest kernel runs with
//! free page reporting, `page_reporting.page_reporting_order=11`), which then backs them again
//! page by page; 4 KiB allocations, served first from recently freed pages, were hit on the
//! first call only. A speed-up that turns into a 5–20× slow-down with the state of the rest of
//! the machine is not taken (the frequency response's channels, 1.6 MB each at 1e5
//! frequencies, hold no whole aligned 2 MiB page anyway). Measurements and method:
//! BENCHMARKS.md, section "transparent huge pages measured and not adopted".

/// Faults in the pages of `y` for writing; its contents are unchanged.
///
/// The whole pages inside `y` go to one `madvise(MADV_POPULATE_WRITE)`; the partial pages at
/// its ends (shared with neighbouring memory) are left to the caller's writes. If the kernel
/// refuses the call, every page is touched instead ([`touch`]).
pub(crate) fn prefault<T: Copy>(y: &mut [T]) {
    if !populate(y) {
        touch(y);
    }
}

/// Page size assumed for the range's rounding and the touching stride. On a system with larger
/// pages, a 4 KiB-aligned range still covers every whole page (madvise needs the start aligned
/// to the real page size: a misaligned start is refused with EINVAL and the touching fallback
/// runs), and touching every 4 KiB touches every larger page.
const PAGE: usize = 4096;

/// One `madvise(MADV_POPULATE_WRITE)` over the whole pages of `y`; false if refused.
#[cfg(target_os = "linux")]
fn populate<T>(y: &mut [T]) -> bool {
    let start = y.as_mut_ptr() as usize;
    let end = start + std::mem::size_of_val(y);
    let a = start.next_multiple_of(PAGE);
    let b = end - end % PAGE;
    if b <= a {
        return true;
    }
    // SAFETY: `[a, b)` lies inside `y`, which is borrowed mutably here (no other reference can
    // observe it). MADV_POPULATE_WRITE only populates the page tables of that range as a write
    // to each page would (copy-on-write broken, fresh pages zero-filled); it does not change
    // the values stored in memory, free it, or change its protection. It returns 0 or -1
    // (errno set: EINVAL on kernels without it, ENOMEM/EFAULT/EINTR/...), and on any failure
    // the caller touches the pages itself.
    let rc = unsafe { libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_POPULATE_WRITE) };
    rc == 0
}

/// Not Linux: nothing to call; the caller touches the pages.
#[cfg(not(target_os = "linux"))]
fn populate<T>(_y: &mut [T]) -> bool {
    false
}

/// Writes one element of every 4 KiB of `y` back to itself, faulting its pages in (a write,
/// not a read: a read of a fresh page maps the shared zero page and the later write faults
/// again). `black_box` keeps the stores, which a compiler may otherwise drop as storing a value
/// into the place it came from.
pub(crate) fn touch<T: Copy>(y: &mut [T]) {
    let size = std::mem::size_of::<T>().max(1);
    let stride = (PAGE / size).max(1);
    let n = y.len();
    let mut i = 0;
    while i < n {
        let v = y[i];
        *std::hint::black_box(&mut y[i]) = v;
        i += stride;
    }
    if n > 0 {
        let v = y[n - 1];
        *std::hint::black_box(&mut y[n - 1]) = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prefaulting and touching leave every value as it was, for a fresh zeroed buffer, a
    /// buffer of data, one not aligned to a page (a sub-slice) and ones shorter than a page.
    #[test]
    fn prefault_and_touch_keep_the_contents() {
        let mut z = vec![0.0_f64; 3 * 1024 * 1024 + 7];
        prefault(&mut z);
        assert!(z.iter().all(|&v| v.to_bits() == 0));
        let mut d: Vec<f64> = (0..1_000_003).map(|i| i as f64 * 0.5 - 7.0).collect();
        let want = d.clone();
        prefault(&mut d[3..999_001]);
        touch(&mut d[1..]);
        prefault(&mut d[..5]);
        prefault(&mut d[..0]);
        touch(&mut d[..0]);
        assert_eq!(d, want);
        let mut c = vec![crate::frf::C64::new(1.5, -2.5); 100_001];
        prefault(&mut c[1..]);
        assert!(c.iter().all(|v| *v == crate::frf::C64::new(1.5, -2.5)));
    }
}
