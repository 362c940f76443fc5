//! Logging through the importer's callback (FMI 2.0 section 2.1.5,
//! `fmi2CallbackLogger`, and section 2.2.4, `LogCategories`; FMI 3.0
//! section 2.3.1, `fmi3LogMessageCallback`, the same categories).
//!
//! Rules, chosen to be strict to the standard and safe with every importer:
//! - Every message goes through the importer's logger only, never to
//!   stdout or stderr; with a NULL logger nothing is logged.
//! - Every message carries a declared, non-NULL category, the instance
//!   name (FMI 2.0; FMI 3.0's callback has none), and a preformatted text
//!   in which interior NULs are replaced (so building the C string cannot
//!   fail) and, for FMI 2.0, `%` is doubled (some importers pass the
//!   message to printf as a format; FMI 3.0's message is no format).
//! - Messages returned with fmi2Warning or fmi2Error are always passed to
//!   the logger, whatever fmi2SetDebugLogging said: section 2.1.3 defines
//!   those statuses as "the logger was called" with the reason. Debug
//!   logging (fmi2SetDebugLogging) filters the informational (fmi2OK)
//!   messages by category.

use std::ffi::CString;

use super::types::{Fmi2CallbackLogger, Fmi2ComponentEnvironment, Fmi2Status};
use crate::fmi3::types::{Fmi3LogMessageCallback, Fmi3Status};

pub use crate::variables::log_category::{Category, UnknownCategory};

/// The importer's logger and the debug-logging settings of one instance.
pub struct Logger {
    callback: Option<Sink>,
    environment: Fmi2ComponentEnvironment,
    instance_name: CString,
    logging_on: bool,
    enabled: [bool; Category::ALL.len()],
}

// SAFETY: `environment` is the importer's opaque handle; the FMU never
// dereferences it, it only passes it back to the importer's own callback.
// FMI 2.0 (section 2.1.5) lets an importer call an instance from any thread
// as long as the calls are not concurrent, which `&mut` access guarantees.
unsafe impl Send for Logger {}

/// The importer's callback, of either standard.
#[derive(Clone, Copy)]
enum Sink {
    /// fmi2CallbackLogger.
    Fmi2(Fmi2CallbackLogger),
    /// fmi3LogMessageCallback.
    Fmi3(Fmi3LogMessageCallback),
}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger")
            .field("has_callback", &self.callback.is_some())
            .field("instance_name", &self.instance_name)
            .field("logging_on", &self.logging_on)
            .field("enabled", &self.enabled)
            .finish()
    }
}

impl Logger {
    /// A logger for `instance_name`; `logging_on` is fmi2Instantiate's
    /// argument (all categories enabled, as with nCategories = 0).
    pub fn new(
        callback: Option<Fmi2CallbackLogger>,
        environment: Fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Logger {
        Logger {
            callback: callback.map(Sink::Fmi2),
            environment,
            instance_name: c_text(instance_name),
            logging_on,
            enabled: [true; Category::ALL.len()],
        }
    }

    /// A logger through an FMI 3.0 callback (fmi3Instantiate*'s
    /// `logMessage` and `instanceEnvironment`).
    pub fn fmi3(
        callback: Option<Fmi3LogMessageCallback>,
        environment: Fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Logger {
        Logger {
            callback: callback.map(Sink::Fmi3),
            environment,
            instance_name: c_text(instance_name),
            logging_on,
            enabled: [true; Category::ALL.len()],
        }
    }

    /// fmi2SetDebugLogging (section 2.1.5): `on` with no categories enables
    /// all; `on` with a list enables exactly those; off with no categories
    /// disables debug logging; off with a list disables those. Unknown names
    /// are refused and nothing changes.
    pub fn set_debug_logging(
        &mut self,
        on: bool,
        categories: &[&str],
    ) -> Result<(), UnknownCategory> {
        let mut chosen = Vec::with_capacity(categories.len());
        for name in categories {
            chosen
                .push(Category::from_name(name).ok_or_else(|| UnknownCategory(name.to_string()))?);
        }
        if chosen.is_empty() {
            self.logging_on = on;
            self.enabled = [true; Category::ALL.len()];
        } else if on {
            self.logging_on = true;
            self.enabled = [false; Category::ALL.len()];
            for c in chosen {
                self.enabled[c.index()] = true;
            }
        } else {
            for c in chosen {
                self.enabled[c.index()] = false;
            }
        }
        Ok(())
    }

    /// Whether an fmi2OK message of `category` would be shown.
    pub fn is_enabled(&self, category: Category) -> bool {
        self.logging_on && (self.enabled[category.index()] || self.enabled[Category::All.index()])
    }

    /// Logs an informational (fmi2OK) message, if debug logging shows its
    /// category.
    pub fn info(&self, category: Category, message: &str) {
        if self.is_enabled(category) {
            self.emit(Fmi2Status::Ok, category, message);
        }
    }

    /// Logs the reason of an fmi2Warning (always, see the module rules).
    pub fn warning(&self, message: &str) {
        self.emit(Fmi2Status::Warning, Category::StatusWarning, message);
    }

    /// Logs the reason of an fmi2Error (always, see the module rules).
    pub fn error(&self, message: &str) {
        self.emit(Fmi2Status::Error, Category::StatusError, message);
    }

    fn emit(&self, status: Fmi2Status, category: Category, message: &str) {
        match self.callback {
            None => {}
            Some(Sink::Fmi2(callback)) => {
                let text = c_text(&message.replace('%', "%%"));
                // SAFETY: the callback was given by the importer for this
                // purpose; every pointer passed is valid, NUL-terminated
                // and outlives the call; no variadic argument is passed
                // (the text is preformatted and has no conversion
                // specification left, `%` being doubled).
                unsafe {
                    callback(
                        self.environment,
                        self.instance_name.as_ptr(),
                        status,
                        category.c_name().as_ptr(),
                        text.as_ptr(),
                    );
                }
            }
            Some(Sink::Fmi3(callback)) => {
                let text = c_text(message);
                // SAFETY: as above (no variadic arguments in FMI 3.0).
                unsafe {
                    callback(
                        self.environment,
                        Fmi3Status::from(status),
                        category.c_name().as_ptr(),
                        text.as_ptr(),
                    );
                }
            }
        }
    }
}

/// A C string from any text: interior NULs become U+FFFD, so it cannot fail.
pub fn c_text(text: &str) -> CString {
    let clean = if text.contains('\0') {
        text.replace('\0', "\u{FFFD}")
    } else {
        text.to_string()
    };
    // No NUL is left in `clean`, so `new` cannot fail; the fallback (an
    // empty string) is there only to avoid an unwrap.
    CString::new(clean).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_logging_rules() {
        let mut log = Logger::new(None, std::ptr::null_mut(), "x", false);
        assert!(!log.is_enabled(Category::Events));
        log.set_debug_logging(true, &[]).unwrap();
        assert!(log.is_enabled(Category::Events));
        log.set_debug_logging(true, &["logStatusWarning"]).unwrap();
        assert!(!log.is_enabled(Category::Events));
        assert!(log.is_enabled(Category::StatusWarning));
        log.set_debug_logging(true, &["logAll"]).unwrap();
        assert!(log.is_enabled(Category::Events));
        assert!(log.set_debug_logging(false, &["logNothing"]).is_err());
        assert!(log.is_enabled(Category::Events), "refusal changes nothing");
        log.set_debug_logging(false, &[]).unwrap();
        assert!(!log.is_enabled(Category::All));
        assert_eq!(c_text("a\0b").to_str().unwrap(), "a\u{FFFD}b");
    }
}
