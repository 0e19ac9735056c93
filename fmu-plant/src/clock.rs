//! The plant's clock: time as a whole number of internal steps (ticks) since the cycle's start.
//!
//! Importers hand `currentCommunicationPoint` over in two ways: as `i * h` (fmpy's
//! `simulate_fmu`, libcosim, fmi-sim) or as a running sum `t += h` (fmpy's SSP master, the FMU
//! Compliance Checker). The sum drifts from `i * h` by a few ulps per step (1.6e-9 s after
//! 187,400 steps of 10 ms), and a drive-cycle breakpoint looked up at a time one ulp early picks
//! the previous segment. So the plant counts ticks and takes its time from the count; it follows
//! the importer's value only where that is not within half a tick of the count (after a step
//! size that is not a whole number of ticks).

use serde::{Deserialize, Serialize};

/// How far from a whole number of ticks (in ticks) a time still counts as on the grid: far
/// above the drift of summed steps, far below any step size an importer means.
const ON_GRID_TICKS: f64 = 1e-3;

/// The tick count, or `None` while the last step ended off the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TickClock {
    ticks: Option<u64>,
}

/// `time_s` as a whole number of ticks of `tick_s`, when it is one within [`ON_GRID_TICKS`].
fn on_grid(time_s: f64, tick_s: f64) -> Option<u64> {
    let ticks = time_s / tick_s;
    let whole = ticks.round();
    // (non-negative and below 2^53: the `as` conversion is exact)
    ((ticks - whole).abs() <= ON_GRID_TICKS && (0.0..9.0e15).contains(&whole))
        .then_some(whole as u64)
}

impl TickClock {
    /// At the cycle's start.
    pub const fn at_start() -> Self {
        TickClock { ticks: Some(0) }
    }

    /// The time (s since the cycle's start) a step starts at, for the importer's
    /// `importer_s` (its communication point less the start time): the count's time while
    /// the importer is within half a tick of it; otherwise the clock resynchronises to the
    /// importer's value (on the grid when that is within `ON_GRID_TICKS` of a tick).
    pub fn step_start_s(&mut self, importer_s: f64, tick_s: f64) -> f64 {
        if let Some(n) = self.ticks {
            let counted_s = n as f64 * tick_s;
            if (importer_s - counted_s).abs() < 0.5 * tick_s {
                return counted_s;
            }
        }
        self.ticks = on_grid(importer_s, tick_s);
        self.ticks.map_or(importer_s, |n| n as f64 * tick_s)
    }

    /// Counts a completed step of `h_s`: whole ticks when `h_s` is a whole number of them,
    /// otherwise the count is dropped until the next step resynchronises it.
    pub fn advance(&mut self, h_s: f64, tick_s: f64) {
        self.ticks = match (self.ticks, on_grid(h_s, tick_s)) {
            (Some(n), Some(m)) if m > 0 => n.checked_add(m),
            _ => None,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TICK_S: f64 = 1e-3;

    /// Steps of `h_s` from 0 with the communication point as the importer computes it.
    fn start_times(h_s: f64, steps: usize, summed: bool) -> Vec<f64> {
        let mut clock = TickClock::at_start();
        let mut t = 0.0;
        (0..steps)
            .map(|i| {
                let importer_s = if summed { t } else { i as f64 * h_s };
                let start = clock.step_start_s(importer_s, TICK_S);
                clock.advance(h_s, TICK_S);
                t += h_s;
                start
            })
            .collect()
    }

    #[test]
    fn summed_and_multiplied_communication_points_give_the_same_times() {
        let multiplied = start_times(0.01, 187_400, false);
        let summed = start_times(0.01, 187_400, true);
        assert_eq!(multiplied, summed);
        // and they are the i * h of the ordinary master, bit for bit
        for (i, t) in multiplied.iter().enumerate() {
            assert_eq!(t.to_bits(), (i as f64 * 0.01).to_bits(), "step {i}");
        }
        // the sum did drift
        let drifted: f64 = (0..187_400).fold(0.0, |t, _| t + 0.01);
        assert_ne!(drifted, 1874.0);
    }

    #[test]
    fn an_off_grid_step_follows_the_importer_and_regains_the_grid() {
        let times = start_times(0.0015, 5, false);
        assert_eq!(times[1].to_bits(), 0.0015f64.to_bits());
        assert_eq!(
            times[2].to_bits(),
            (3.0 * TICK_S).to_bits(),
            "0.003 s is on the grid"
        );
        assert_eq!(times[3].to_bits(), (3.0 * 0.0015f64).to_bits());
    }

    #[test]
    fn a_jump_of_the_importer_resynchronises_the_count() {
        let mut clock = TickClock::at_start();
        assert_eq!(clock.step_start_s(0.0, TICK_S), 0.0);
        clock.advance(0.01, TICK_S);
        // e.g. after fmi2SetFMUstate of another instance's state: the importer's time wins
        assert_eq!(clock.step_start_s(5.0, TICK_S), 5.0);
        clock.advance(0.01, TICK_S);
        assert_eq!(clock.step_start_s(5.01 + 1e-12, TICK_S), 5010.0 * TICK_S);
    }
}
