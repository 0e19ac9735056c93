//! Faulting in the solver's large per-solve arrays ahead of the backward pass.
//!
//! The backward pass writes the cost-to-go, level set and input map of every stage for the first
//! time (37.5 MB each for the concurrent FTP-75 problem): with 4 KiB pages, every 4 KiB first
//! written is a page fault on the thread that writes it, 10-15 % of that solve's CPU, and most
//! stages run on one thread. [`Prefault`] has the kernel fault the pages in from another thread
//! (`madvise(MADV_POPULATE_WRITE)`, Linux 5.14 on), stage by stage in the backward pass's order,
//! while that thread would otherwise wait. The call reads and writes none of the memory: a page
//! already present is left as it is, one not yet present is mapped zeroed, as its first write
//! would have mapped it; where the kernel declines, the writes fault as before.
//!
//! Huge pages (`MADV_HUGEPAGE`) were measured instead and gave nothing on the 2-CPU virtual
//! machine of docs/performance.md: 25,000 fewer faults, but the kernel then clears 2 MiB pages of
//! memory the host has not backed yet, and `clear_page` rose from 2 % to 11-22 % of the samples.
//!
//! Besides `simd`, this is the crate's only `unsafe` code: one system call.

/// Address ranges of the arrays a stage writes, to fault in from stage `stages - 1` down to 0.
pub(crate) struct Prefault {
    /// Per array: the address of stage 0's first element and the bytes per stage.
    arrays: Vec<(usize, usize)>,
    stages: usize,
}

/// Fault in at most this many bytes per call, so that the pages come in about as fast as the
/// backward pass needs them and the calling thread is free again soon.
const CHUNK_BYTES: usize = 1 << 20;

impl Prefault {
    /// For arrays of `stages` equal parts (the stages; an array may hold more, which is left).
    pub fn new(stages: usize) -> Self {
        Self {
            arrays: Vec::new(),
            stages,
        }
    }

    /// Adds `values`, whose first `stages * per_stage` elements are the stages' parts.
    pub fn add<T>(&mut self, values: &[T], per_stage: usize) {
        assert!(values.len() >= self.stages * per_stage);
        let bytes = per_stage * std::mem::size_of::<T>();
        self.arrays.push((values.as_ptr() as usize, bytes));
    }

    /// Faults the pages in, the last stage first, in calls of about [`CHUNK_BYTES`].
    pub fn run(&self) {
        let Some(&(_, stage_bytes)) = self.arrays.first() else {
            return;
        };
        let stages_per_call = (CHUNK_BYTES / (stage_bytes.max(1) * self.arrays.len())).max(1);
        let mut end = self.stages;
        while end > 0 {
            let start = end.saturating_sub(stages_per_call);
            for &(base, bytes) in &self.arrays {
                if !populate_writable(base + start * bytes, (end - start) * bytes) {
                    return;
                }
            }
            end = start;
        }
    }
}

/// Faults in the whole pages of `[start, start + bytes)`; `false` if the kernel declined.
fn populate_writable(start: usize, bytes: usize) -> bool {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let first = start.next_multiple_of(PAGE);
        let length = (start + bytes).saturating_sub(first) / PAGE * PAGE;
        if length == 0 {
            return true;
        }
        // SAFETY: MADV_POPULATE_WRITE reads and writes no memory of this process: it maps
        // zeroed pages where none are present (the contents the first write would find) and
        // leaves present ones as they are. The range lies inside a live allocation (the caller's
        // arrays, alive until the backward pass has finished) and starts on a page boundary.
        // A refusal (an older kernel) leaves the pages to fault on first write.
        unsafe {
            libc::madvise(
                first as *mut libc::c_void,
                length,
                libc::MADV_POPULATE_WRITE,
            ) == 0
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (start, bytes);
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefaulting_leaves_the_contents() {
        let mut values = vec![0.0f64; 3 << 20];
        values[5] = 1.5;
        let last = values.len() - 1;
        values[last] = -2.0;
        let mut prefault = Prefault::new(3);
        prefault.add(&values, 1 << 20);
        prefault.run();
        assert_eq!(values[5], 1.5);
        assert_eq!(values[last], -2.0);
        assert_eq!(values.iter().filter(|v| **v != 0.0).count(), 2);
    }
}
