//! Runtime selection of the instruction set the fast kernel is compiled for.
//!
//! With `memory`'s one system call, this is the crate's only `unsafe` code. The fast kernel is ordinary Rust written so that it
//! auto-vectorises (structure-of-arrays, branch-free selects, no early exits); what makes it fast
//! is compiling it, together with the model's `#[inline]` row evaluation, for the widest vector
//! unit of the machine it runs on. Release builds target baseline x86-64 (SSE2), so the kernel is
//! instantiated three times: inside a `#[target_feature(enable = "avx512f,...")]` function, inside
//! an AVX2 + FMA one, and plainly. Calling a `target_feature` function is `unsafe` because running
//! it on a CPU without those features is undefined behaviour; [`run`] makes that call only after
//! `is_x86_feature_detected!` confirmed every feature, which is the whole safety argument.
//!
//! Target features change the instructions, never the arithmetic: Rust does not contract `a * b +
//! c` into a fused multiply-add on its own, and IEEE addition, multiplication, division and square
//! root are correctly rounded at every width, so the three instantiations compute bitwise the same
//! numbers.

use std::sync::atomic::{AtomicU8, Ordering};

/// Instruction sets the fast kernel is compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Isa {
    /// AVX-512 (F, VL, DQ, BW) with AVX2 and FMA: 8 `f64` lanes.
    Avx512,
    /// AVX2 with FMA: 4 `f64` lanes.
    Avx2,
    /// The build's baseline (SSE2 on x86-64, or any other architecture).
    Scalar,
}

impl Isa {
    /// The widest instruction set this CPU supports (detected once, then cached).
    pub fn detect() -> Self {
        static CACHED: AtomicU8 = AtomicU8::new(0);
        match CACHED.load(Ordering::Relaxed) {
            1 => Self::Avx512,
            2 => Self::Avx2,
            3 => Self::Scalar,
            _ => {
                let isa = Self::probe();
                let code = match isa {
                    Self::Avx512 => 1,
                    Self::Avx2 => 2,
                    Self::Scalar => 3,
                };
                CACHED.store(code, Ordering::Relaxed);
                isa
            }
        }
    }

    /// Name as in `summary.json` and the benchmarks.
    pub fn name(self) -> &'static str {
        match self {
            Self::Avx512 => "avx512",
            Self::Avx2 => "avx2",
            Self::Scalar => "scalar",
        }
    }

    #[cfg(target_arch = "x86_64")]
    fn probe() -> Self {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            Self::Avx512
        } else if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            Self::Avx2
        } else {
            Self::Scalar
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    fn probe() -> Self {
        Self::Scalar
    }
}

/// A piece of work to compile for one instruction set. Implement `run` with `#[inline(always)]`
/// and keep what it calls `#[inline]`, so the work is inlined into (and vectorised for) the
/// feature-enabled caller.
pub(crate) trait Task {
    type Output;
    fn run(self) -> Self::Output;
}

/// Runs `task` compiled for `isa`, degraded to what the CPU supports.
#[inline]
pub(crate) fn run<T: Task>(isa: Isa, task: T) -> T::Output {
    let available = Isa::detect();
    let isa = match (isa, available) {
        (Isa::Avx512, Isa::Avx512) => Isa::Avx512,
        (Isa::Avx512 | Isa::Avx2, Isa::Avx512 | Isa::Avx2) => Isa::Avx2,
        _ => Isa::Scalar,
    };
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::detect` found avx512f, avx512vl, avx512dq, avx512bw, avx2 and fma.
        Isa::Avx512 => unsafe { run_avx512(task) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::detect` found avx2 and fma.
        Isa::Avx2 => unsafe { run_avx2(task) },
        _ => task.run(),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2,fma")]
unsafe fn run_avx512<T: Task>(task: T) -> T::Output {
    task.run()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2<T: Task>(task: T) -> T::Output {
    task.run()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Sum<'a>(&'a [f64]);
    impl Task for Sum<'_> {
        type Output = f64;
        #[inline(always)]
        fn run(self) -> f64 {
            self.0.iter().map(|v| v.sqrt() / 3.0).sum()
        }
    }

    #[test]
    fn every_instruction_set_computes_the_same_bits() {
        let values: Vec<f64> = (0..1000).map(|i| f64::from(i) * 0.37 + 0.1).collect();
        let scalar = run(Isa::Scalar, Sum(&values));
        for isa in [Isa::Avx512, Isa::Avx2] {
            assert_eq!(
                run(isa, Sum(&values)).to_bits(),
                scalar.to_bits(),
                "{isa:?}"
            );
        }
    }
}

/// Inputs of the level-set row update for one input combination (see `level_row_fused` in
/// the solver, which computes the same values lane by lane).
pub(crate) struct LevelRow<'a> {
    /// Stage cost per row state (`INFINITY` = infeasible).
    pub cost: &'a [f64],
    /// Next value of dimension 0 per row state.
    pub next0: &'a [f64],
    /// The input's flat index.
    pub flat: f64,
    /// Dimension 0: lower and upper bound, 1 / step, last grid index.
    pub axis: (f64, f64, f64, f64),
    /// Box and level tolerances.
    pub limits: (f64, f64),
    /// `[value, slope]` of the cost-to-go per grid point of dimension 0.
    pub cost_table: &'a [[f64; 2]],
    /// The same for the level set, or `None` when the level is the final window's distance.
    pub level_table: Option<&'a [[f64; 2]]>,
    /// Final window of dimension 0 and the level of the other dimensions (window case only).
    pub window: (f64, f64, f64),
}

/// Running optima of one row, updated in place.
pub(crate) struct LevelState<'a> {
    pub best: &'a mut [f64],
    pub arg: &'a mut [f64],
    pub best_level: &'a mut [f64],
    pub arg_level: &'a mut [f64],
    pub cost_at_level: &'a mut [f64],
}

impl LevelState<'_> {
    /// The portable loops' update of state `i` by input `flat`: the lowest level of the
    /// feasible inputs (with its input and total), and the lowest total among the inputs inside
    /// the box and the level tolerance; selects, so the loops stay free of branches.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        i: usize,
        flat: f64,
        feasible: bool,
        total: f64,
        level: f64,
        outside: f64,
        (box_tolerance, level_tolerance): (f64, f64),
    ) {
        let better_level = feasible & (level < self.best_level[i]);
        self.arg_level[i] = if better_level {
            flat
        } else {
            self.arg_level[i]
        };
        self.cost_at_level[i] = if better_level {
            total
        } else {
            self.cost_at_level[i]
        };
        self.best_level[i] = if better_level {
            level
        } else {
            self.best_level[i]
        };
        let admissible = feasible
            & (outside <= box_tolerance)
            & (level <= level_tolerance)
            & (total < self.best[i]);
        self.arg[i] = if admissible { flat } else { self.arg[i] };
        self.best[i] = if admissible { total } else { self.best[i] };
    }
}

/// What the intrinsics' loads and stores rely on: every input and running optimum holds the
/// row's states, and the tables are not empty.
#[cfg(target_arch = "x86_64")]
fn check_lengths(row: &LevelRow<'_>, state: &LevelState<'_>) {
    let n = row.cost.len();
    assert!(row.next0.len() >= n && !row.cost_table.is_empty());
    assert!(row.level_table.is_none_or(|t| !t.is_empty()));
    assert!(state.best.len() >= n && state.arg.len() >= n && state.best_level.len() >= n);
    assert!(state.arg_level.len() >= n && state.cost_at_level.len() >= n);
}

/// The level-set row update with AVX-512 intrinsics (8 lanes, gathers from the tables), or
/// `None` when the CPU has no AVX-512 (the caller then runs the portable loop). Returns whether
/// a NaN was seen.
#[inline]
pub(crate) fn level_row_avx512(
    isa: Isa,
    row: &LevelRow<'_>,
    state: &mut LevelState<'_>,
) -> Option<bool> {
    #[cfg(target_arch = "x86_64")]
    if isa == Isa::Avx512 && Isa::detect() == Isa::Avx512 {
        check_lengths(row, state);
        // SAFETY: AVX-512 F/VL/DQ/BW were detected; every slice was checked to hold `n` values
        // and the gathers' indices are clamped to the tables' last entries.
        return Some(unsafe { avx512::level_row(row, state) });
    }
    let _ = (isa, row, state);
    None
}

/// The level-set row update with AVX2 intrinsics (4 lanes), or `None` when the CPU has neither
/// AVX2 nor AVX-512, `isa` is the baseline or the row has fewer than four states. Used where AVX-512 is missing: the portable
/// loop compiled for AVX2 stays scalar, with a branch per state. Returns whether a NaN was seen.
#[inline]
pub(crate) fn level_row_avx2(
    isa: Isa,
    row: &LevelRow<'_>,
    state: &mut LevelState<'_>,
) -> Option<bool> {
    #[cfg(target_arch = "x86_64")]
    // Rows of fewer than four states (the forward pass's single state) take the portable loop.
    if isa != Isa::Scalar && Isa::detect() != Isa::Scalar && row.cost.len() >= 4 {
        check_lengths(row, state);
        assert!(row.cost_table.len() <= i32::MAX as usize);
        assert!(row.level_table.is_none_or(|t| t.len() <= i32::MAX as usize));
        // SAFETY: AVX2 and FMA were detected (`Isa::detect` is not `Scalar`); every slice was
        // checked to hold `n` values and the table entries are clamped to the tables.
        return Some(unsafe { avx2::level_row(row, state) });
    }
    let _ = (isa, row, state);
    None
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{LevelRow, LevelState};
    use std::arch::x86_64::*;

    /// Loads lanes `i..i + 8` of `s` under `mask` (zeros elsewhere).
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2,fma")]
    unsafe fn load(s: &[f64], i: usize, mask: __mmask8) -> __m512d {
        // SAFETY: the caller guarantees that the lanes under `mask` lie inside `s`.
        unsafe { _mm512_maskz_loadu_pd(mask, s.as_ptr().add(i)) }
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2,fma")]
    unsafe fn store(s: &mut [f64], i: usize, mask: __mmask8, v: __m512d) {
        // SAFETY: as for `load`.
        unsafe { _mm512_mask_storeu_pd(s.as_mut_ptr().add(i), mask, v) }
    }

    /// `[value, slope]` of `table` at `entry` (clamped to the last entry).
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2,fma")]
    unsafe fn lookup(table: &[[f64; 2]], entry: __m512i) -> (__m512d, __m512d) {
        let top = _mm512_set1_epi64(table.len() as i64 - 1);
        let at = _mm512_slli_epi64::<1>(_mm512_min_epi64(entry, top));
        let base = table.as_ptr().cast::<f64>();
        // SAFETY: `at / 2 <= len - 1`, so both gathered values lie inside `table`.
        unsafe {
            let a = _mm512_i64gather_pd::<8>(at, base);
            let b = _mm512_i64gather_pd::<8>(_mm512_add_epi64(at, _mm512_set1_epi64(1)), base);
            (a, b)
        }
    }

    /// See [`super::level_row_avx512`]; the caller checked the CPU and the lengths.
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2,fma")]
    pub(super) unsafe fn level_row(row: &LevelRow<'_>, state: &mut LevelState<'_>) -> bool {
        let n = row.cost.len();
        let (lo, hi, inv_step, last) = row.axis;
        let (box_tolerance, level_tolerance) = row.limits;
        let (window_lo, window_hi, rest_level) = row.window;
        let zero = _mm512_setzero_pd();
        let infinity = _mm512_set1_pd(f64::INFINITY);
        let flat = _mm512_set1_pd(row.flat);
        let mut nan = 0u8;
        let mut i = 0;
        while i < n {
            let mask: __mmask8 = if n - i >= 8 {
                0xff
            } else {
                (1u8 << (n - i)) - 1
            };
            // SAFETY (all loads and stores): lanes `i..min(i + 8, n)` under `mask`.
            let c = unsafe { load(row.cost, i, mask) };
            let y = unsafe { load(row.next0, i, mask) };
            nan |= _mm512_mask_cmp_pd_mask::<_CMP_UNORD_Q>(mask, c, c)
                | _mm512_mask_cmp_pd_mask::<_CMP_UNORD_Q>(mask, y, y);
            let feasible = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(mask, c, infinity);
            // Operand order as in `f64::max`/`min`: a NaN first operand yields the second.
            let t = _mm512_mul_pd(
                _mm512_sub_pd(y, _mm512_set1_pd(lo)),
                _mm512_set1_pd(inv_step),
            );
            let t = _mm512_min_pd(_mm512_max_pd(t, zero), _mm512_set1_pd(last));
            let floor = _mm512_roundscale_pd::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(t);
            let w = _mm512_sub_pd(t, floor);
            let entry = _mm512_cvttpd_epi64(floor);
            let (a, b) = unsafe { lookup(row.cost_table, entry) };
            let total = _mm512_add_pd(c, _mm512_add_pd(a, _mm512_mul_pd(w, b)));
            let below = _mm512_sub_pd(_mm512_set1_pd(lo), y);
            let above = _mm512_sub_pd(y, _mm512_set1_pd(hi));
            let outside = _mm512_max_pd(_mm512_max_pd(below, above), zero);
            let level = match row.level_table {
                None => {
                    let below = _mm512_sub_pd(_mm512_set1_pd(window_lo), y);
                    let above = _mm512_sub_pd(y, _mm512_set1_pd(window_hi));
                    _mm512_max_pd(_mm512_max_pd(below, above), _mm512_set1_pd(rest_level))
                }
                Some(table) => {
                    let (la, lb) = unsafe { lookup(table, entry) };
                    _mm512_add_pd(_mm512_add_pd(la, _mm512_mul_pd(w, lb)), outside)
                }
            };
            let best_level = unsafe { load(state.best_level, i, mask) };
            let better_level =
                feasible & _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(mask, level, best_level);
            unsafe {
                store(state.arg_level, i, better_level, flat);
                store(state.cost_at_level, i, better_level, total);
                store(state.best_level, i, better_level, level);
            }
            let best = unsafe { load(state.best, i, mask) };
            let admissible = feasible
                & _mm512_mask_cmp_pd_mask::<_CMP_LE_OQ>(
                    mask,
                    outside,
                    _mm512_set1_pd(box_tolerance),
                )
                & _mm512_mask_cmp_pd_mask::<_CMP_LE_OQ>(
                    mask,
                    level,
                    _mm512_set1_pd(level_tolerance),
                )
                & _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(mask, total, best);
            unsafe {
                store(state.arg, i, admissible, flat);
                store(state.best, i, admissible, total);
            }
            i += 8;
        }
        nan != 0
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{LevelRow, LevelState};
    use std::arch::x86_64::*;

    /// The five running optima of four row states.
    struct Lanes {
        best: __m256d,
        arg: __m256d,
        best_level: __m256d,
        arg_level: __m256d,
        cost_at_level: __m256d,
    }

    /// `[value, slope]` of `table` at `entry`, which the caller clamped to the table.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn pair(table: &[[f64; 2]], entry: i32) -> __m128d {
        // SAFETY: `0 <= entry < table.len()` (the caller's clamp).
        unsafe { _mm_loadu_pd(table.as_ptr().add(entry as usize).cast::<f64>()) }
    }

    /// `[value, slope]` of `table` at four entries (clamped to the table) as two vectors: the
    /// pairs are adjacent in memory, so four 16-byte loads and two unpacks replace the gathers.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn lookup(table: &[[f64; 2]], entry: __m128i) -> (__m256d, __m256d) {
        let top = _mm_set1_epi32(table.len() as i32 - 1);
        let at = _mm_max_epi32(_mm_min_epi32(entry, top), _mm_setzero_si128());
        let mut index = [0i32; 4];
        // SAFETY: `index` holds four `i32`; each entry lies in `0..table.len()` after the clamp.
        unsafe {
            _mm_storeu_si128(index.as_mut_ptr().cast(), at);
            let even = _mm256_set_m128d(pair(table, index[2]), pair(table, index[0]));
            let odd = _mm256_set_m128d(pair(table, index[3]), pair(table, index[1]));
            (_mm256_unpacklo_pd(even, odd), _mm256_unpackhi_pd(even, odd))
        }
    }

    /// One input's update of four row states (`c` their costs, `y` their next values of
    /// dimension 0), branch-free; returns the lanes that saw a NaN (all bits set).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn update(row: &LevelRow<'_>, c: __m256d, y: __m256d, lanes: &mut Lanes) -> __m256d {
        let (lo, hi, inv_step, last) = row.axis;
        let (box_tolerance, level_tolerance) = row.limits;
        let (window_lo, window_hi, rest_level) = row.window;
        let zero = _mm256_setzero_pd();
        let flat = _mm256_set1_pd(row.flat);
        let nan = _mm256_or_pd(
            _mm256_cmp_pd::<_CMP_UNORD_Q>(c, c),
            _mm256_cmp_pd::<_CMP_UNORD_Q>(y, y),
        );
        let feasible = _mm256_cmp_pd::<_CMP_LT_OQ>(c, _mm256_set1_pd(f64::INFINITY));
        // Operand order as in `f64::max`/`min`: a NaN first operand yields the second.
        let t = _mm256_mul_pd(
            _mm256_sub_pd(y, _mm256_set1_pd(lo)),
            _mm256_set1_pd(inv_step),
        );
        let t = _mm256_min_pd(_mm256_max_pd(t, zero), _mm256_set1_pd(last));
        let floor = _mm256_floor_pd(t);
        let w = _mm256_sub_pd(t, floor);
        let entry = _mm256_cvttpd_epi32(floor);
        // SAFETY: `lookup` clamps the entries to the table.
        let (a, b) = unsafe { lookup(row.cost_table, entry) };
        let total = _mm256_add_pd(c, _mm256_add_pd(a, _mm256_mul_pd(w, b)));
        let below = _mm256_sub_pd(_mm256_set1_pd(lo), y);
        let above = _mm256_sub_pd(y, _mm256_set1_pd(hi));
        let outside = _mm256_max_pd(_mm256_max_pd(below, above), zero);
        let level = match row.level_table {
            None => {
                let below = _mm256_sub_pd(_mm256_set1_pd(window_lo), y);
                let above = _mm256_sub_pd(y, _mm256_set1_pd(window_hi));
                _mm256_max_pd(_mm256_max_pd(below, above), _mm256_set1_pd(rest_level))
            }
            Some(table) => {
                // SAFETY: as above.
                let (la, lb) = unsafe { lookup(table, entry) };
                _mm256_add_pd(_mm256_add_pd(la, _mm256_mul_pd(w, lb)), outside)
            }
        };
        let better_level = _mm256_and_pd(
            feasible,
            _mm256_cmp_pd::<_CMP_LT_OQ>(level, lanes.best_level),
        );
        lanes.arg_level = _mm256_blendv_pd(lanes.arg_level, flat, better_level);
        lanes.cost_at_level = _mm256_blendv_pd(lanes.cost_at_level, total, better_level);
        lanes.best_level = _mm256_blendv_pd(lanes.best_level, level, better_level);
        let in_box = _mm256_cmp_pd::<_CMP_LE_OQ>(outside, _mm256_set1_pd(box_tolerance));
        let reaches = _mm256_cmp_pd::<_CMP_LE_OQ>(level, _mm256_set1_pd(level_tolerance));
        let cheaper = _mm256_cmp_pd::<_CMP_LT_OQ>(total, lanes.best);
        let admissible = _mm256_and_pd(
            _mm256_and_pd(feasible, in_box),
            _mm256_and_pd(reaches, cheaper),
        );
        lanes.arg = _mm256_blendv_pd(lanes.arg, flat, admissible);
        lanes.best = _mm256_blendv_pd(lanes.best, total, admissible);
        nan
    }

    /// Lanes `i..i + 4` of `s`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn load(s: &[f64], i: usize) -> __m256d {
        // SAFETY: the caller guarantees `i + 4 <= s.len()`.
        unsafe { _mm256_loadu_pd(s.as_ptr().add(i)) }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn store(s: &mut [f64], i: usize, v: __m256d) {
        // SAFETY: as for `load`.
        unsafe { _mm256_storeu_pd(s.as_mut_ptr().add(i), v) }
    }

    /// One input's update of the four row states `i..i + 4`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn update_at(row: &LevelRow<'_>, state: &mut LevelState<'_>, i: usize) -> __m256d {
        // SAFETY (all loads and stores): the caller guarantees `i + 4 <= n`, and every slice
        // holds `n` values.
        unsafe {
            let mut lanes = Lanes {
                best: load(state.best, i),
                arg: load(state.arg, i),
                best_level: load(state.best_level, i),
                arg_level: load(state.arg_level, i),
                cost_at_level: load(state.cost_at_level, i),
            };
            let seen = update(row, load(row.cost, i), load(row.next0, i), &mut lanes);
            store(state.best, i, lanes.best);
            store(state.arg, i, lanes.arg);
            store(state.best_level, i, lanes.best_level);
            store(state.arg_level, i, lanes.arg_level);
            store(state.cost_at_level, i, lanes.cost_at_level);
            seen
        }
    }

    /// See [`super::level_row_avx2`]; the caller checked the CPU and that the row has at least
    /// four states. The last `n % 4` states are updated by a block of the last four, overlapping
    /// the one before: updating a state twice with the same input changes nothing the second
    /// time (every comparison is strict or already settled), so the overlap gives the same bits.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn level_row(row: &LevelRow<'_>, state: &mut LevelState<'_>) -> bool {
        let n = row.cost.len();
        let mut nan = _mm256_setzero_pd();
        let mut i = 0;
        while i + 4 <= n {
            // SAFETY: `i + 4 <= n`.
            nan = _mm256_or_pd(nan, unsafe { update_at(row, state, i) });
            i += 4;
        }
        if i < n {
            // SAFETY: `n >= 4`, so `n - 4 + 4 <= n`.
            nan = _mm256_or_pd(nan, unsafe { update_at(row, state, n - 4) });
        }
        _mm256_movemask_pd(nan) != 0
    }
}
