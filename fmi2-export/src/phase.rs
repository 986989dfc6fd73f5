//! The FMI 2.0 Co-Simulation state machine (standard §4.2.4) and, per API
//! function, the set of states in which it may be called.

/// The states an instance can be in. `StepInProgress` never occurs: every
/// `fmi2DoStep` here completes synchronously.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
    Fatal,
}

impl Phase {
    const fn bit(self) -> u16 {
        1 << self as u16
    }

    /// Whether `self` is one of the states of the mask.
    pub fn is_in(self, mask: Mask) -> bool {
        mask.0 & self.bit() != 0
    }

    /// The state's name as the standard writes it.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated",
            Phase::InitializationMode => "initializationMode",
            Phase::StepComplete => "stepComplete",
            Phase::StepFailed => "stepFailed",
            Phase::StepCanceled => "stepCanceled",
            Phase::Terminated => "terminated",
            Phase::Error => "error",
            Phase::Fatal => "fatal",
        }
    }
}

/// A set of [`Phase`]s.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mask(u16);

const fn mask(phases: &[Phase]) -> Mask {
    let mut bits = 0;
    let mut i = 0;
    while i < phases.len() {
        bits |= phases[i].bit();
        i += 1;
    }
    Mask(bits)
}

use Phase::*;

pub const ANY: Mask = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
    Fatal,
]);
/// Every state but fatal: reset, FMU state handling, debug logging.
pub const NOT_FATAL: Mask = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
]);
pub const INSTANTIATED: Mask = mask(&[Instantiated]);
pub const INIT_MODE: Mask = mask(&[InitializationMode]);
pub const STEP_COMPLETE: Mask = mask(&[StepComplete]);
/// fmi2Get* (standard §4.2.4 state table).
pub const GET: Mask = mask(&[
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
]);
/// fmi2Set*: further restricted per variable by causality and variability.
pub const SET: Mask = mask(&[Instantiated, InitializationMode, StepComplete]);
pub const TERMINATE: Mask = mask(&[StepComplete, StepFailed, StepCanceled]);
pub const DIRECTIONAL: Mask = GET;
pub const OUTPUT_DERIVATIVES: Mask =
    mask(&[StepComplete, StepFailed, StepCanceled, Terminated, Error]);
pub const STATUS: Mask = mask(&[StepComplete, StepFailed, StepCanceled, Terminated]);
/// fmi2CancelStep is legal only while a step is in progress, which never
/// happens with synchronous steps.
pub const CANCEL: Mask = mask(&[]);
