//! Logging through the importer's `fmi2CallbackLogger`, with categories.
//!
//! Filtering rule: a message with status `fmi2Error` or `fmi2Fatal` is always passed on (the
//! standard expects the logger to have been called before an error status is returned); any
//! other message is passed on when its category is enabled. Enabled categories:
//! - debug logging off (the default, or `loggingOn = fmi2False`): `logStatusWarning` only;
//! - debug logging on with no categories: all but `logCalls`, the per-call trace (one line per
//!   FMI call, millions in one long run), which is enabled by naming it or `logAll`;
//! - debug logging on with categories: exactly those (`logAll` means all).

use crate::ffi::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};
use crate::model::{LogCategory, ModelInfo};
use std::cell::Cell;
use std::ffi::{CStr, CString};
use std::path::Path;

/// Names of the categories the glue itself declares and uses.
pub mod log_category {
    /// Lifecycle and model events (status OK).
    pub const EVENTS: &str = "logEvents";
    /// Every FMI call with its arguments (status OK; verbose).
    pub const CALLS: &str = "logCalls";
    /// Messages returned with `fmi2Warning`.
    pub const STATUS_WARNING: &str = "logStatusWarning";
    /// Messages returned with `fmi2Discard`.
    pub const STATUS_DISCARD: &str = "logStatusDiscard";
    /// Messages returned with `fmi2Error` (always logged).
    pub const STATUS_ERROR: &str = "logStatusError";
    /// Messages returned with `fmi2Fatal` (always logged).
    pub const STATUS_FATAL: &str = "logStatusFatal";
    /// Enables every category in `fmi2SetDebugLogging`.
    pub const ALL: &str = "logAll";
}

/// The glue's categories, declared first in every model description.
pub static STANDARD_LOG_CATEGORIES: &[LogCategory] = &[
    LogCategory {
        name: log_category::EVENTS,
        description: "Lifecycle transitions and model events",
    },
    LogCategory {
        name: log_category::CALLS,
        description: "Every FMI function call with its arguments: one line per call, so only when named (or logAll)",
    },
    LogCategory {
        name: log_category::STATUS_WARNING,
        description: "Messages of calls returning fmi2Warning",
    },
    LogCategory {
        name: log_category::STATUS_DISCARD,
        description: "Messages of calls returning fmi2Discard",
    },
    LogCategory {
        name: log_category::STATUS_ERROR,
        description: "Messages of calls returning fmi2Error (always logged)",
    },
    LogCategory {
        name: log_category::STATUS_FATAL,
        description: "Messages of calls returning fmi2Fatal (always logged)",
    },
    LogCategory {
        name: log_category::ALL,
        description: "Enables all categories",
    },
];

/// The category under which a message of the given status is logged by default.
pub fn category_for_status(status: fmi2Status) -> &'static str {
    match status {
        fmi2Status::fmi2OK | fmi2Status::fmi2Pending => log_category::EVENTS,
        fmi2Status::fmi2Warning => log_category::STATUS_WARNING,
        fmi2Status::fmi2Discard => log_category::STATUS_DISCARD,
        fmi2Status::fmi2Error => log_category::STATUS_ERROR,
        fmi2Status::fmi2Fatal => log_category::STATUS_FATAL,
    }
}

/// Which declared categories are enabled.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct LogSettings {
    names: Vec<&'static str>,
    enabled: Vec<bool>,
    /// `is_enabled(log_category::CALLS)`, kept for the per-call trace check.
    calls: bool,
}

impl LogSettings {
    pub(crate) fn new(categories: &[LogCategory], logging_on: bool) -> Self {
        let names: Vec<&'static str> = categories.iter().map(|c| c.name).collect();
        let mut settings = LogSettings {
            enabled: vec![false; names.len()],
            names,
            calls: false,
        };
        settings
            .set_debug_logging(logging_on, &[])
            .unwrap_or_default();
        settings
    }

    /// Applies `fmi2SetDebugLogging`; on an unknown category nothing changes.
    pub(crate) fn set_debug_logging(
        &mut self,
        logging_on: bool,
        categories: &[String],
    ) -> Result<(), String> {
        if let Some(unknown) = categories
            .iter()
            .find(|c| !self.names.contains(&c.as_str()))
        {
            return Err(format!(
                "unknown log category '{unknown}'; declared categories: {}",
                self.names.join(", ")
            ));
        }
        let all = logging_on && categories.iter().any(|c| c == log_category::ALL);
        for (name, enabled) in self.names.iter().zip(self.enabled.iter_mut()) {
            *enabled = if !logging_on {
                *name == log_category::STATUS_WARNING
            } else if categories.is_empty() {
                *name != log_category::CALLS
            } else {
                all || categories.iter().any(|c| c == name)
            };
        }
        self.calls = self.is_enabled(log_category::CALLS);
        Ok(())
    }

    pub(crate) fn is_enabled(&self, category: &str) -> bool {
        match self.names.iter().position(|n| *n == category) {
            Some(i) => self.enabled[i],
            // An undeclared category (a model bug) is shown only when everything is.
            None => self.enabled.iter().all(|e| *e),
        }
    }
}

/// The importer's logger for one instance.
pub(crate) struct Logger {
    callback: Option<fmi2CallbackLogger>,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    pub(crate) settings: LogSettings,
}

/// Turns text into a C string, replacing interior NULs (which would cut the message short).
pub(crate) fn to_c_string_lossy(text: &str) -> CString {
    CString::new(text.replace('\0', "\u{FFFD}")).unwrap_or_default()
}

impl Logger {
    pub(crate) fn new(
        callback: Option<fmi2CallbackLogger>,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        settings: LogSettings,
    ) -> Self {
        Logger {
            callback,
            environment,
            instance_name: to_c_string_lossy(instance_name),
            settings,
        }
    }

    pub(crate) fn instance_name(&self) -> &CStr {
        &self.instance_name
    }

    /// Whether a message of this status and category would be passed on.
    pub(crate) fn wants(&self, status: fmi2Status, category: &str) -> bool {
        self.callback.is_some()
            && (matches!(status, fmi2Status::fmi2Error | fmi2Status::fmi2Fatal)
                || self.settings.is_enabled(category))
    }

    /// `wants(fmi2OK, log_category::CALLS)`, without the category lookup: checked on every call.
    #[inline]
    pub(crate) fn wants_calls(&self) -> bool {
        self.callback.is_some() && self.settings.calls
    }

    /// Sends one message, if it passes the filter.
    pub(crate) fn log(&self, status: fmi2Status, category: &str, message: &str) {
        if !self.wants(status, category) {
            return;
        }
        if let Some(callback) = self.callback {
            let category = to_c_string_lossy(category);
            let message = to_c_string_lossy(message);
            // SAFETY: `callback` is the importer's logger, valid for the instance's lifetime by
            // the FMI contract. Every pointer argument is a live NUL-terminated string owned by
            // this frame or by `self`; the format "%s" consumes exactly the one variadic
            // argument passed, a `*const c_char`.
            unsafe {
                callback(
                    self.environment,
                    self.instance_name.as_ptr(),
                    status,
                    category.as_ptr(),
                    c"%s".as_ptr(),
                    message.as_ptr(),
                );
            }
        }
    }
}

/// What a model callback gets to talk to the importer: logging, and the instance's name.
///
/// Messages logged through [`Context::warning`] also raise the status the glue returns for the
/// current call to at least `fmi2Warning`.
pub struct Context<'a> {
    logger: &'a Logger,
    raised: Cell<fmi2Status>,
}

impl<'a> Context<'a> {
    pub(crate) fn new(logger: &'a Logger) -> Self {
        Context {
            logger,
            raised: Cell::new(fmi2Status::fmi2OK),
        }
    }

    /// The worst status a message of this call asked for.
    pub(crate) fn raised_status(&self) -> fmi2Status {
        self.raised.get()
    }

    /// The instance name given to `fmi2Instantiate`.
    pub fn instance_name(&self) -> &str {
        self.logger.instance_name().to_str().unwrap_or("")
    }

    /// Whether a debug message of `category` would be shown; use it to skip costly formatting.
    pub fn is_enabled(&self, category: &str) -> bool {
        self.logger.wants(fmi2Status::fmi2OK, category)
    }

    /// Logs a debug message (status OK) under `category` (one of [`log_category`] or a
    /// category of the model's table).
    pub fn log(&self, category: &str, message: &str) {
        self.logger.log(fmi2Status::fmi2OK, category, message);
    }

    /// Logs an event message (category `logEvents`, status OK).
    pub fn log_event(&self, message: &str) {
        self.log(log_category::EVENTS, message);
    }

    /// Logs a warning and makes the current FMI call return (at least) `fmi2Warning`.
    pub fn warning(&self, message: &str) {
        self.logger.log(
            fmi2Status::fmi2Warning,
            log_category::STATUS_WARNING,
            message,
        );
        self.raised
            .set(self.raised.get().max(fmi2Status::fmi2Warning));
    }
}

/// What [`crate::FmuModel::instantiate`] gets: the instance name, the resource directory (already
/// converted from the URI) and the logger.
pub struct InstantiateContext<'a> {
    context: Context<'a>,
    resource_dir: Option<&'a Path>,
    visible: bool,
}

impl<'a> InstantiateContext<'a> {
    pub(crate) fn new(logger: &'a Logger, resource_dir: Option<&'a Path>, visible: bool) -> Self {
        InstantiateContext {
            context: Context::new(logger),
            resource_dir,
            visible,
        }
    }

    /// The resource directory, if the importer gave a location.
    pub fn resource_dir(&self) -> Option<&Path> {
        self.resource_dir
    }

    /// `resource_dir/relative`, or an error naming the file when there is no resource directory.
    pub fn resource_path(&self, relative: &str) -> Result<std::path::PathBuf, crate::FmuError> {
        match self.resource_dir {
            Some(dir) => Ok(dir.join(relative)),
            None => Err(crate::FmuError::error(format!(
                "resource file '{relative}' needed, but fmi2Instantiate was given no resource location"
            ))),
        }
    }

    /// The `visible` argument of `fmi2Instantiate`.
    pub fn visible(&self) -> bool {
        self.visible
    }
}

impl<'a> std::ops::Deref for InstantiateContext<'a> {
    type Target = Context<'a>;
    fn deref(&self) -> &Context<'a> {
        &self.context
    }
}

impl ModelInfo {
    /// Every log category the FMU declares: the glue's standard ones, then the model's.
    pub fn all_log_categories(&self) -> Vec<LogCategory> {
        let mut all: Vec<LogCategory> = STANDARD_LOG_CATEGORIES.to_vec();
        all.extend_from_slice(self.log_categories);
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(on: bool) -> LogSettings {
        LogSettings::new(STANDARD_LOG_CATEGORIES, on)
    }

    #[test]
    fn default_shows_warnings_only() {
        let s = settings(false);
        assert!(s.is_enabled(log_category::STATUS_WARNING));
        assert!(!s.is_enabled(log_category::EVENTS));
        assert!(!s.is_enabled(log_category::STATUS_DISCARD));
    }

    #[test]
    fn on_without_categories_shows_all_but_the_call_trace() {
        let s = settings(true);
        for c in STANDARD_LOG_CATEGORIES {
            assert_eq!(
                s.is_enabled(c.name),
                c.name != log_category::CALLS,
                "{}",
                c.name
            );
        }
        assert!(!s.calls);
    }

    #[test]
    fn categories_are_honoured_and_unknown_ones_rejected() {
        let mut s = settings(false);
        s.set_debug_logging(true, &["logEvents".to_owned()])
            .unwrap();
        assert!(s.is_enabled("logEvents"));
        assert!(!s.is_enabled("logCalls"));
        assert!(!s.is_enabled("logStatusWarning"));
        let before = s.clone();
        let err = s
            .set_debug_logging(true, &["logNoSuchThing".to_owned()])
            .unwrap_err();
        assert!(err.contains("logNoSuchThing"));
        assert_eq!(s, before, "unchanged on error");
        s.set_debug_logging(true, &["logAll".to_owned()]).unwrap();
        assert!(s.is_enabled("logCalls"));
        s.set_debug_logging(false, &[]).unwrap();
        assert!(!s.is_enabled("logCalls"));
    }

    #[test]
    fn the_kept_calls_flag_follows_the_settings() {
        let mut s = settings(false);
        let cases: [(bool, &[&str]); 6] = [
            (true, &[]),
            (true, &["logEvents"]),
            (true, &["logCalls"]),
            (false, &["logCalls"]),
            (true, &["logAll"]),
            (false, &[]),
        ];
        for (on, names) in cases {
            let names: Vec<String> = names.iter().map(|n| (*n).to_owned()).collect();
            s.set_debug_logging(on, &names).unwrap();
            assert_eq!(s.calls, s.is_enabled(log_category::CALLS), "{on} {names:?}");
        }
    }

    #[test]
    fn errors_pass_even_with_logging_off_but_need_a_callback() {
        let no_callback = Logger::new(None, std::ptr::null_mut(), "x", settings(false));
        assert!(!no_callback.wants(fmi2Status::fmi2Error, log_category::STATUS_ERROR));
    }

    #[test]
    fn interior_nul_is_replaced() {
        assert_eq!(
            to_c_string_lossy("a\0b").as_bytes(),
            "a\u{FFFD}b".as_bytes()
        );
    }
}
