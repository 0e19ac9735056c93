//! The FMUs' log messages, collected per instance.
//!
//! rust-fmi registers its own `fmi2CallbackLogger` with every instance: a small C function that
//! formats the variadic message with `vsnprintf` (so any format string of any FMU is expanded
//! correctly, not only our glue's `"%s"` with one `char*`) and hands the text to the `log`
//! facade as a record whose *target* is the instance name and whose level encodes the status
//! (Info = fmi2OK, Warn = fmi2Warning, Trace = fmi2Discard, Error = fmi2Error or fmi2Fatal; the
//! category is not passed on). This module installs a process-wide [`log::Log`] that files each
//! record under its instance name, when that name was registered by a [`LogSink`], and drops the
//! rest (rust-fmi's own debug records among them).
//!
//! Instance names are made unique in the process ([`LogSink::register`] appends `#2`, `#3`, ...
//! to a name in use), so several runs in parallel threads keep their messages apart. If the
//! embedding program installed another `log` logger first, the sinks stay empty: the error
//! messages then say "(no log message)".

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

/// Lines kept per instance (the latest ones), as hevtools/cosim.py keeps 20.
pub const KEEP_LINES: usize = 20;

type Lines = Arc<Mutex<VecDeque<String>>>;

struct Router {
    sinks: Mutex<HashMap<String, Lines>>,
}

static ROUTER: OnceLock<Router> = OnceLock::new();
static INSTALLED: OnceLock<bool> = OnceLock::new();

fn router() -> &'static Router {
    ROUTER.get_or_init(|| Router {
        sinks: Mutex::new(HashMap::new()),
    })
}

impl log::Log for Router {
    fn enabled(&self, _: &log::Metadata<'_>) -> bool {
        true
    }

    fn log(&self, record: &log::Record<'_>) {
        let lines = {
            let sinks = self.sinks.lock().unwrap_or_else(PoisonError::into_inner);
            match sinks.get(record.target()) {
                Some(lines) => Arc::clone(lines),
                None => return,
            }
        };
        let label = match record.level() {
            log::Level::Info | log::Level::Debug => "ok",
            log::Level::Warn => "warning",
            log::Level::Trace => "discard",
            log::Level::Error => "error",
        };
        let mut lines = lines.lock().unwrap_or_else(PoisonError::into_inner);
        if lines.len() == KEEP_LINES {
            lines.pop_front();
        }
        lines.push_back(format!("[{label}] {}", record.args()));
    }

    fn flush(&self) {}
}

/// Installs the router as the `log` logger once per process; false when another logger was
/// installed before (then no FMU message is collected).
pub fn install() -> bool {
    *INSTALLED.get_or_init(|| {
        let ok = log::set_logger(router()).is_ok();
        if ok {
            // rust-fmi 0.8 calls the logger directly; the level filter only matters for a
            // version that would use the macros.
            log::set_max_level(log::LevelFilter::Trace);
        }
        ok
    })
}

/// The messages of one instance; unregisters its name when dropped.
#[derive(Debug)]
pub struct LogSink {
    name: String,
    lines: Lines,
}

impl LogSink {
    /// Registers `base` (or `base#N`, the first free one) and returns the sink; the name is the
    /// instance name to pass to `fmi2Instantiate`.
    pub fn register(base: &str) -> LogSink {
        install();
        let mut sinks = router()
            .sinks
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let mut name = base.to_owned();
        let mut n = 2;
        while sinks.contains_key(&name) {
            name = format!("{base}#{n}");
            n += 1;
        }
        let lines: Lines = Arc::new(Mutex::new(VecDeque::with_capacity(KEEP_LINES)));
        sinks.insert(name.clone(), Arc::clone(&lines));
        LogSink { name, lines }
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The kept lines, oldest first.
    pub fn lines(&self) -> Vec<String> {
        self.lines
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .iter()
            .cloned()
            .collect()
    }

    /// The kept lines joined with "; ", or "(no log message)" (hevtools/cosim.py's `last_log`).
    pub fn last_log(&self) -> String {
        let lines = self.lines();
        if lines.is_empty() {
            "(no log message)".to_owned()
        } else {
            lines.join("; ")
        }
    }
}

impl Drop for LogSink {
    fn drop(&mut self) {
        router()
            .sinks
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .remove(&self.name);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_filed_by_instance_and_names_are_unique() {
        assert!(install());
        let a = LogSink::register("unit-a");
        let b = LogSink::register("unit-a");
        assert_eq!(a.name(), "unit-a");
        assert_eq!(b.name(), "unit-a#2");
        log::logger().log(
            &log::Record::builder()
                .target("unit-a#2")
                .level(log::Level::Error)
                .args(format_args!("bad {}", 1))
                .build(),
        );
        assert!(a.lines().is_empty());
        assert_eq!(b.lines(), vec!["[error] bad 1".to_owned()]);
        for i in 0..30 {
            log::logger().log(
                &log::Record::builder()
                    .target("unit-a")
                    .level(log::Level::Info)
                    .args(format_args!("line {i}"))
                    .build(),
            );
        }
        let lines = a.lines();
        assert_eq!(lines.len(), KEEP_LINES);
        assert_eq!(lines[0], "[ok] line 10");
        drop(b);
        assert_eq!(LogSink::register("unit-a").name(), "unit-a#2");
    }
}
