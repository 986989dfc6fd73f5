//! What a model implements to become an FMU: plain Rust, no FFI.

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::ffi::fmi2Status;
use crate::logger::{Category, Logger};
use crate::variables::ModelTable;

/// A failure of the model's own computation, reported as `fmi2Error` with
/// this message. The model promises its state is unchanged when it returns one.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError(pub String);

impl<T: Into<String>> From<T> for ModelError {
    fn from(s: T) -> Self {
        ModelError(s.into())
    }
}

/// What a model sees of its instance while it computes: time and logging.
pub struct Context<'a> {
    pub(crate) logger: &'a Logger,
}

impl Context<'_> {
    /// A warning (category `logStatusWarning`, status fmi2Warning).
    pub fn warning(&self, message: &str) {
        self.logger.log(fmi2Status::Warning, message);
    }

    /// An event (category `logEvents`).
    pub fn event(&self, message: &str) {
        self.logger
            .log_in(Category::Events, fmi2Status::OK, message);
    }

    /// A debug message (category `logAll`).
    pub fn debug(&self, message: &str) {
        self.logger.debug(message);
    }
}

/// A Co-Simulation model. `Clone` gives the FMU state snapshots, serde the
/// portable serialization; everything else is computation.
pub trait FmuModel: Clone + Serialize + DeserializeOwned + 'static {
    /// The variable table: the single declaration of every variable.
    fn table() -> &'static ModelTable<Self>;

    /// A model before start values: the layer then applies every declared
    /// start value through the setters.
    fn blank() -> Self;

    /// `fmi2EnterInitializationMode`.
    fn enter_initialization(&mut self, _ctx: &Context, _start_time: f64) -> Result<(), ModelError> {
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: parameters are final from here on.
    fn exit_initialization(&mut self, ctx: &Context, start_time: f64) -> Result<(), ModelError>;

    /// Bring every output up to date with the current state and inputs; the
    /// layer calls it before a get when a set or a step happened since.
    fn update_outputs(&mut self, ctx: &Context, time: f64);

    /// Advance from `t` to `t + h` (inputs held). On error the state must be
    /// as before the call.
    fn do_step(&mut self, ctx: &Context, t: f64, h: f64) -> Result<(), ModelError>;

    /// Check a deserialized state for consistency (e.g. matrix sizes).
    fn check_restored(&self) -> Result<(), ModelError> {
        Ok(())
    }
}
