//! The log categories the model description declares (FMI 2.0 section
//! 2.2.4, `LogCategories`): their names, descriptions and C names. A leaf
//! module: the model-description writer lists them and the FMI layer's
//! logger filters by them, so neither imports the other.

/// A log category declared in the model description's `LogCategories`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    /// Life-cycle events: instantiation, initialization, reset, termination,
    /// effect switches, FMU-state save and restore.
    Events,
    /// Warnings, e.g. inputs clamped to the amplifiers' range.
    StatusWarning,
    /// Errors: the reason of every fmi2Error.
    StatusError,
    /// Every category (enabling it enables all of them).
    All,
}

impl Category {
    /// Every declared category, in model-description order.
    pub const ALL: [Category; 4] = [
        Category::Events,
        Category::StatusWarning,
        Category::StatusError,
        Category::All,
    ];

    /// The category's name (standard names of section 2.2.4).
    pub fn name(self) -> &'static str {
        match self {
            Category::Events => "logEvents",
            Category::StatusWarning => "logStatusWarning",
            Category::StatusError => "logStatusError",
            Category::All => "logAll",
        }
    }

    /// The category's description in the model description.
    pub fn description(self) -> &'static str {
        match self {
            Category::Events => "Life-cycle events: instantiation, initialization, reset, termination, effect switches, FMU-state save and restore",
            Category::StatusWarning => "Messages of calls that return fmi2Warning (always logged)",
            Category::StatusError => "Messages of calls that return fmi2Error (always logged)",
            Category::All => "All categories",
        }
    }

    /// The same name as a C string (static: never allocates, never NULL),
    /// as the importer's logger receives it.
    pub fn c_name(self) -> &'static std::ffi::CStr {
        match self {
            Category::Events => c"logEvents",
            Category::StatusWarning => c"logStatusWarning",
            Category::StatusError => c"logStatusError",
            Category::All => c"logAll",
        }
    }

    /// The category's position in [`Category::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The category with this name.
    pub fn from_name(name: &str) -> Option<Category> {
        Category::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// A category name that is not declared (fmi2SetDebugLogging refuses it).
#[derive(thiserror::Error, Debug, Clone, PartialEq, Eq)]
#[error("unknown log category '{0}': the declared ones are logEvents, logStatusWarning, logStatusError, logAll")]
pub struct UnknownCategory(pub String);
