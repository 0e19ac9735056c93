//! The solver's large per-solve arrays, backed by transparent huge pages where the kernel
//! offers them.
//!
//! The backward pass writes the cost-to-go, level set and input map of every stage for the first
//! time (37.5 MB each for the concurrent FTP-75 problem). With 4 KiB pages each first write of
//! 4 KiB is a page fault, 10-15 % of that solve's CPU; asked for huge pages
//! (`madvise(MADV_HUGEPAGE)`, honoured where `/sys/kernel/mm/transparent_hugepage/enabled` is
//! `always` or `madvise`) the kernel takes one fault per 2 MiB. The advice changes how the pages
//! are backed, never their contents, and it is only advice: where the kernel declines, the
//! arrays are ordinary zeroed memory.
//!
//! Besides `simd`, this is the crate's only `unsafe` code: one system call.

/// Arrays smaller than this stay on ordinary pages (a huge page is 2 MiB; advising a smaller
/// allocation would only split the allocator's mapping).
const MIN_HUGE_BYTES: usize = 4 << 20;

/// A zeroed `Vec<f64>` of `len` values, on huge pages if large enough.
pub(crate) fn zeroed_f64(len: usize) -> Vec<f64> {
    // `vec![0.0; len]` is a `calloc`: large blocks come fresh from `mmap`, untouched, so the
    // advice below comes before the first fault.
    let values = vec![0.0f64; len];
    advise_huge_pages(&values);
    values
}

/// A zeroed `Vec<f32>` of `len` values, on huge pages if large enough.
pub(crate) fn zeroed_f32(len: usize) -> Vec<f32> {
    let values = vec![0.0f32; len];
    advise_huge_pages(&values);
    values
}

/// Asks the kernel to back the whole pages inside `values` with huge pages.
fn advise_huge_pages<T>(values: &[T]) {
    let bytes = std::mem::size_of_val(values);
    if bytes < MIN_HUGE_BYTES {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let start = values.as_ptr() as usize;
        let first = start.next_multiple_of(PAGE);
        let length = (start + bytes - first) / PAGE * PAGE;
        // SAFETY: madvise with MADV_HUGEPAGE reads and writes no memory of this process and
        // changes neither the contents nor the mapping of the range, which lies inside the live
        // allocation of `values` and starts on a page boundary as madvise requires. Its result
        // is ignored on purpose: a refusal leaves ordinary pages.
        unsafe {
            libc::madvise(first as *mut libc::c_void, length, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_are_zeroed_at_every_size() {
        for len in [0, 1, 4095, MIN_HUGE_BYTES / 8 + 3, 3 * MIN_HUGE_BYTES / 8] {
            let values = zeroed_f64(len);
            assert_eq!(values.len(), len);
            assert!(values.iter().all(|v| v.to_bits() == 0));
            let values = zeroed_f32(len);
            assert_eq!(values.len(), len);
            assert!(values.iter().all(|v| v.to_bits() == 0));
        }
    }
}
