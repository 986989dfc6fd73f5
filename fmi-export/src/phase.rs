//! The FMI 2.0 state machines — Co-Simulation (standard §4.2.4) and Model
//! Exchange (§3.2.3) — and, per API function, the set of states in which it
//! may be called. An instance visits only the states of the interface it
//! was instantiated for, so one enum holds both.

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
    /// Model Exchange: discrete states may change (after initialization and
    /// at every event).
    EventMode,
    /// Model Exchange: the importer's solver integrates the states.
    ContinuousTimeMode,
    /// FMI 3.0: structural parameters may change (entered from and left
    /// to `Instantiated`).
    ConfigurationMode,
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
            Phase::EventMode => "eventMode",
            Phase::ContinuousTimeMode => "continuousTimeMode",
            Phase::ConfigurationMode => "configurationMode",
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
    EventMode,
    ContinuousTimeMode,
    ConfigurationMode,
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
    EventMode,
    ContinuousTimeMode,
    ConfigurationMode,
]);
pub const INSTANTIATED: Mask = mask(&[Instantiated]);
/// FMI 3.0 Configuration Mode.
pub const CONFIGURATION: Mask = mask(&[ConfigurationMode]);
/// fmi3SetUInt64: the structural parameters in Configuration Mode, besides
/// the states of every other set (checked per variable).
pub const SET_OR_CONFIGURE: Mask = Mask(SET.0 | CONFIGURATION.0);
/// fmi3GetUInt64: the states of every other get, and Configuration Mode
/// (an importer reads the structural parameters there to size the arrays).
/// Not Instantiated: no getter may run there (FMI 3.0 §2.3.1), and a read
/// would compute the model from parameters not all set yet.
pub const GET_OR_CONFIGURE: Mask = Mask(GET.0 | CONFIGURATION.0);
pub const INIT_MODE: Mask = mask(&[InitializationMode]);
pub const STEP_COMPLETE: Mask = mask(&[StepComplete]);
/// fmi2Get* (standard §4.2.4 and §3.2.3 state tables).
pub const GET: Mask = mask(&[
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
    EventMode,
    ContinuousTimeMode,
]);
/// fmi2Set*: further restricted per variable by causality and variability.
pub const SET: Mask = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    EventMode,
    ContinuousTimeMode,
]);
pub const TERMINATE: Mask = mask(&[
    StepComplete,
    StepFailed,
    StepCanceled,
    EventMode,
    ContinuousTimeMode,
]);
pub const DIRECTIONAL: Mask = GET;
/// FMI 2.0 §4.2.1: input derivatives go with the input values of the
/// next step (or the start).
pub const INPUT_DERIVATIVES: Mask = mask(&[InitializationMode, StepComplete]);
pub const OUTPUT_DERIVATIVES: Mask =
    mask(&[StepComplete, StepFailed, StepCanceled, Terminated, Error]);
pub const STATUS: Mask = mask(&[StepComplete, StepFailed, StepCanceled, Terminated]);
/// fmi2CancelStep is legal only while a step is in progress, which never
/// happens with synchronous steps.
pub const CANCEL: Mask = mask(&[]);

// Model Exchange (FMI 2.0 §3.2.3).
pub const EVENT_MODE: Mask = mask(&[EventMode]);
pub const CONTINUOUS_TIME_MODE: Mask = mask(&[ContinuousTimeMode]);
/// fmi2SetTime.
pub const EVENT_OR_CONTINUOUS: Mask = mask(&[EventMode, ContinuousTimeMode]);
/// fmi2GetDerivatives, fmi2GetEventIndicators, fmi2GetContinuousStates.
pub const ME_GET: Mask = mask(&[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]);
/// fmi2GetNominalsOfContinuousStates (also before initialization).
pub const ME_NOMINALS: Mask = mask(&[
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]);
