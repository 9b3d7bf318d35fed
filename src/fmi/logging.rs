//! Log categories and the call into the master's logger.

use std::ffi::CString;

use super::ffi::{Fmi2ComponentEnvironment, Logger, Status};

/// The categories declared in `<LogCategories>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    Error,
    Warning,
    Discard,
    Calls,
}

impl Category {
    pub const ALL: [Category; 4] = [Category::Error, Category::Warning, Category::Discard, Category::Calls];

    pub fn name(self) -> &'static str {
        match self {
            Category::Error => "logStatusError",
            Category::Warning => "logStatusWarning",
            Category::Discard => "logStatusDiscard",
            Category::Calls => "logCalls",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Category::Error => "Refused calls and failures: wrong state, bad pointers or value references, invalid values",
            Category::Warning => "Questionable but accepted use",
            Category::Discard => "Steps the simulation could not complete (divergence, singular configuration)",
            Category::Calls => "Every API call with its arguments (verbose)",
        }
    }

    pub fn from_name(name: &str) -> Option<Category> {
        Category::ALL.into_iter().find(|c| c.name() == name)
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// The master's logger with the instance's name and the enabled categories.
#[derive(Debug, Clone)]
pub struct Log {
    logger: Option<Logger>,
    environment: Fmi2ComponentEnvironment,
    instance_name: CString,
    enabled: [bool; 4],
}

impl Log {
    /// With `logging_on` every category is enabled; without it only the failure
    /// categories, since a refused call with no reason is useless to the user.
    pub fn new(logger: Option<Logger>, environment: Fmi2ComponentEnvironment, instance_name: CString, logging_on: bool) -> Self {
        let mut log = Log { logger, environment, instance_name, enabled: [true; 4] };
        if !logging_on {
            log.enabled[Category::Calls.index()] = false;
            log.enabled[Category::Warning.index()] = false;
        }
        log
    }

    pub fn set_all(&mut self, on: bool) {
        self.enabled = [on; 4];
    }

    pub fn set(&mut self, category: Category, on: bool) {
        self.enabled[category.index()] = on;
    }

    pub fn is_enabled(&self, category: Category) -> bool {
        self.enabled[category.index()]
    }

    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("?")
    }

    pub fn log(&self, status: Status, category: Category, text: &str) {
        if !self.is_enabled(category) {
            return;
        }
        if let Some(logger) = self.logger {
            // SAFETY: the master promised a valid logger and environment for the instance's lifetime (FMI 2.0 §2.1.5).
            unsafe { emit(logger, self.environment, &self.instance_name, status, category, text) };
        }
    }
}

/// Calls the logger with `"%s"` as the format, so `%` and `#` in the text are harmless. The
/// text is made one line, with numbers written in full beyond 24 characters shortened
/// (see [`crate::error::tidy_message`]).
///
/// # Safety
/// `logger` must be callable with `environment` (the master's callbacks, still valid).
pub unsafe fn emit(logger: Logger, environment: Fmi2ComponentEnvironment, instance_name: &CString, status: Status, category: Category, text: &str) {
    let text = CString::new(crate::error::tidy_message(text).replace('\0', " ")).expect("NULs removed");
    let category = CString::new(category.name()).expect("no NUL in category names");
    // SAFETY: the caller vouches for logger and environment; every string passed is
    // NUL-terminated and outlives the call.
    unsafe { logger(environment, instance_name.as_ptr(), status as i32, category.as_ptr(), c"%s".as_ptr(), text.as_ptr()) };
}
