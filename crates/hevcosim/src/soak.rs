//! Back-to-back co-simulations in one process, watching its resident memory: an FMU that leaks
//! per instance, per step or per log line shows as growth from run to run.
//!
//! Each run is a whole [`cosim::run`]: unzip both FMUs, load their libraries, instantiate,
//! initialize, simulate, terminate, free, unload and remove the folders. The first run also
//! pays for what a process allocates once (the allocator's arenas, the logger, lazily
//! initialized statics), so growth is measured from the end of the first run to the end of
//! the last.

use std::time::Instant;

use crate::Error;
use crate::cosim::{self, RunConfig, Summary};

/// Called after each run with its number (from 1) and figures.
pub type Progress<'a> = &'a mut dyn FnMut(usize, &SoakRun);

/// One run of the soak.
#[derive(Clone, Debug, PartialEq)]
pub struct SoakRun {
    /// Resident set of the process after the run, KiB (`VmRSS` of /proc/self/status).
    pub rss_kib: u64,
    /// The run's SOC-corrected fuel consumption, l/100 km.
    pub fuel_l_per_100km: f64,
    /// Its wall time, s.
    pub wall_s: f64,
}

/// The result of [`soak`].
#[derive(Clone, Debug)]
pub struct SoakReport {
    pub runs: Vec<SoakRun>,
    /// Every run's summary (timings left out) equal to the first one's.
    pub identical: bool,
}

impl SoakReport {
    /// Resident-set growth from the end of the first run to the end of the last, KiB (negative
    /// when the process shrank).
    pub fn growth_kib(&self) -> i64 {
        match (self.runs.first(), self.runs.last()) {
            (Some(a), Some(b)) => b.rss_kib as i64 - a.rss_kib as i64,
            _ => 0,
        }
    }

    /// The largest resident set after any run, KiB.
    pub fn peak_rss_kib(&self) -> u64 {
        self.runs.iter().map(|r| r.rss_kib).max().unwrap_or(0)
    }

    /// The report as JSON (`runs`, `rss_kib` per run, `growth_kib`, `identical`, ...).
    pub fn to_json(&self) -> String {
        #[derive(serde::Serialize)]
        struct Report {
            runs: usize,
            growth_kib: i64,
            peak_rss_kib: u64,
            identical: bool,
            rss_kib: Vec<u64>,
            wall_s: Vec<f64>,
            fuel_l_per_100km: Vec<f64>,
        }
        crate::json::pretty(&Report {
            runs: self.runs.len(),
            growth_kib: self.growth_kib(),
            peak_rss_kib: self.peak_rss_kib(),
            identical: self.identical,
            rss_kib: self.runs.iter().map(|r| r.rss_kib).collect(),
            wall_s: self.runs.iter().map(|r| r.wall_s).collect(),
            fuel_l_per_100km: self.runs.iter().map(|r| r.fuel_l_per_100km).collect(),
        })
    }
}

/// Resident set of this process, KiB, from /proc/self/status.
pub fn rss_kib() -> Result<u64, Error> {
    let status = std::fs::read_to_string("/proc/self/status")
        .map_err(|e| Error::Cosim(format!("cannot read /proc/self/status: {e}")))?;
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmRSS:"))
        .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
        .ok_or_else(|| Error::Cosim("no VmRSS line in /proc/self/status".into()))
}

/// The summary without the keys that measure the machine.
fn comparable(summary: &Summary) -> serde_json::Value {
    let mut value = serde_json::to_value(summary).unwrap_or_default();
    if let Some(fields) = value.as_object_mut() {
        for key in ["wall_s", "loop_wall_s", "realtime_factor"] {
            fields.remove(key);
        }
    }
    value
}

/// Runs `config` `runs` times back to back (summaries only, nothing written), calling
/// `progress(run, report)` after each.
pub fn soak(
    config: &RunConfig,
    runs: usize,
    mut progress: Option<Progress<'_>>,
) -> Result<SoakReport, Error> {
    if runs == 0 {
        return Err(Error::Usage("--runs must be at least 1".into()));
    }
    let mut config = config.clone();
    config.record = false;
    let mut report = SoakReport {
        runs: Vec::with_capacity(runs),
        identical: true,
    };
    let mut first: Option<serde_json::Value> = None;
    for i in 0..runs {
        let start = Instant::now();
        let result = cosim::run(&config, None)?;
        let wall_s = start.elapsed().as_secs_f64();
        let fuel = result.summary.fuel_l_per_100km;
        let key = comparable(&result.summary);
        match &first {
            None => first = Some(key),
            Some(f) => report.identical &= *f == key,
        }
        drop(result);
        let run = SoakRun {
            rss_kib: rss_kib()?,
            fuel_l_per_100km: fuel,
            wall_s,
        };
        if let Some(p) = progress.as_mut() {
            p(i + 1, &run);
        }
        report.runs.push(run);
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rss_is_read_and_plausible() {
        let kib = rss_kib().expect("VmRSS");
        assert!(kib > 100 && kib < 64 * 1024 * 1024, "{kib} KiB");
    }

    #[test]
    fn growth_is_last_minus_first() {
        let run = |rss_kib| SoakRun {
            rss_kib,
            fuel_l_per_100km: 5.0,
            wall_s: 1.0,
        };
        let report = SoakReport {
            runs: vec![run(1000), run(1500), run(900)],
            identical: true,
        };
        assert_eq!(report.growth_kib(), -100);
        assert_eq!(report.peak_rss_kib(), 1500);
    }

    #[test]
    fn zero_runs_is_a_usage_error() {
        let config = RunConfig::new("/nonexistent/p.fmu", "/nonexistent/c.fmu");
        assert!(matches!(soak(&config, 0, None), Err(Error::Usage(_))));
    }
}
