//! The C types of the FMI 2.0 headers (`fmi2TypesPlatform.h`,
//! `fmi2FunctionTypes.h`) and of FMI 3.0 (`fmi3PlatformTypes.h`,
//! `fmi3FunctionTypes.h`), declared by hand so that no build needs bindgen,
//! in one crate that both sides of the C boundary use: the export layer of
//! this project's FMUs (`fmi-export`) and the co-simulation master
//! (`harness`), which therefore does not link the exporter.
//!
//! Enum-typed arguments are taken as `c_int` and checked, because a C
//! caller may pass any integer and a Rust enum with an unlisted value
//! would be undefined behaviour; for the same reason the function-pointer
//! types an importer calls through ([`fmi2`]) return the status as a plain
//! [`fmi2StatusInt`], never as [`fmi2Status`].

#![allow(non_camel_case_types)]

use std::ffi::{c_char, c_int, c_void};

pub type fmi2Component = *mut c_void;
pub type fmi2ComponentEnvironment = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2ValueReference = u32;
pub type fmi2Real = f64;
pub type fmi2Integer = c_int;
pub type fmi2Boolean = c_int;
pub type fmi2Char = c_char;
pub type fmi2String = *const fmi2Char;
pub type fmi2Byte = c_char;

pub const FMI2_TRUE: fmi2Boolean = 1;
pub const FMI2_FALSE: fmi2Boolean = 0;

/// `fmi2Status`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum fmi2Status {
    OK = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

impl fmi2Status {
    /// The name the FMI 2.0 header gives the status.
    pub fn name(self) -> &'static str {
        match self {
            fmi2Status::OK => "fmi2OK",
            fmi2Status::Warning => "fmi2Warning",
            fmi2Status::Discard => "fmi2Discard",
            fmi2Status::Error => "fmi2Error",
            fmi2Status::Fatal => "fmi2Fatal",
            fmi2Status::Pending => "fmi2Pending",
        }
    }
}

/// `fmi2Type` values (passed as `c_int`).
pub const FMI2_MODEL_EXCHANGE: c_int = 0;
pub const FMI2_CO_SIMULATION: c_int = 1;

/// `fmi2StatusKind` values (passed as `c_int`).
pub const FMI2_DO_STEP_STATUS: c_int = 0;
pub const FMI2_PENDING_STATUS: c_int = 1;
pub const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
pub const FMI2_TERMINATED: c_int = 3;

/// `fmi2CallbackLogger`: a printf-style variadic function. The message we
/// pass has every `%` doubled so that no format directive is ever read.
pub type fmi2CallbackLogger = Option<
    unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    ),
>;
pub type fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
pub type fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
pub type fmi2StepFinished = Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct fmi2CallbackFunctions {
    pub logger: fmi2CallbackLogger,
    pub allocate_memory: fmi2CallbackAllocateMemory,
    pub free_memory: fmi2CallbackFreeMemory,
    pub step_finished: fmi2StepFinished,
    pub component_environment: fmi2ComponentEnvironment,
}

/// `fmi2EventInfo`, filled by `fmi2NewDiscreteStates`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct fmi2EventInfo {
    pub new_discrete_states_needed: fmi2Boolean,
    pub terminate_simulation: fmi2Boolean,
    pub nominals_of_continuous_states_changed: fmi2Boolean,
    pub values_of_continuous_states_changed: fmi2Boolean,
    pub next_event_time_defined: fmi2Boolean,
    pub next_event_time: fmi2Real,
}

// ---- FMI 3.0 (fmi3PlatformTypes.h, fmi3FunctionTypes.h) ----

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
pub type fmi3String = *const c_char;
pub type fmi3Byte = u8;
/// `fmi3Status` has the values 0–4 of `fmi2Status` (no Pending), the same
/// C enum representation: one Rust type serves both.
pub type fmi3Status = fmi2Status;
/// `fmi3Boolean` is C's `bool`. It is taken as a byte and compared with 0:
/// a C caller may pass any byte, and a Rust `bool` other than 0 or 1 would
/// be undefined behaviour.
pub type fmi3Boolean = u8;
pub const FMI3_TRUE: fmi3Boolean = 1;
pub const FMI3_FALSE: fmi3Boolean = 0;

/// `fmi3LogMessageCallback` (not variadic, unlike FMI 2.0's logger).
pub type fmi3LogMessageCallback =
    Option<unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String)>;
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        fmi3InstanceEnvironment,
        f64,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut f64,
    ),
>;
pub type fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(fmi3InstanceEnvironment)>;
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;

/// `fmi3DependencyKind` values (passed as `c_int`).
pub const FMI3_INDEPENDENT: c_int = 0;
pub const FMI3_DEPENDENT: c_int = 5;

/// A status as an importer receives it from an FMU: the raw C `int`, to be
/// checked (an FMU may return any integer; see [`fmi2Status::from_int`]).
pub type fmi2StatusInt = c_int;

impl fmi2Status {
    /// The status an FMU returned, if it is one of the six the standard
    /// defines.
    pub fn from_int(s: fmi2StatusInt) -> Option<fmi2Status> {
        Some(match s {
            0 => fmi2Status::OK,
            1 => fmi2Status::Warning,
            2 => fmi2Status::Discard,
            3 => fmi2Status::Error,
            4 => fmi2Status::Fatal,
            5 => fmi2Status::Pending,
            _ => return None,
        })
    }
}

/// The FMI 2.0 functions an importer calls, as the function-pointer types
/// of `fmi2FunctionTypes.h` (`fmi2DoStepTYPE` and so on), statuses as
/// [`fmi2StatusInt`], enum-typed arguments (`fmi2Type`, `fmi2StatusKind`)
/// as `c_int`.
pub mod fmi2 {
    use super::*;

    type Vrs = *const fmi2ValueReference;

    pub type fmi2GetTypesPlatformTYPE = unsafe extern "C" fn() -> *const c_char;
    pub type fmi2GetVersionTYPE = unsafe extern "C" fn() -> *const c_char;
    pub type fmi2SetDebugLoggingTYPE =
        unsafe extern "C" fn(fmi2Component, fmi2Boolean, usize, *const fmi2String) -> fmi2StatusInt;
    pub type fmi2InstantiateTYPE = unsafe extern "C" fn(
        fmi2String,
        c_int,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component;
    pub type fmi2FreeInstanceTYPE = unsafe extern "C" fn(fmi2Component);
    pub type fmi2SetupExperimentTYPE = unsafe extern "C" fn(
        fmi2Component,
        fmi2Boolean,
        fmi2Real,
        fmi2Real,
        fmi2Boolean,
        fmi2Real,
    ) -> fmi2StatusInt;
    pub type fmi2EnterInitializationModeTYPE = unsafe extern "C" fn(fmi2Component) -> fmi2StatusInt;
    pub type fmi2ExitInitializationModeTYPE = unsafe extern "C" fn(fmi2Component) -> fmi2StatusInt;
    pub type fmi2TerminateTYPE = unsafe extern "C" fn(fmi2Component) -> fmi2StatusInt;
    pub type fmi2GetRealTYPE =
        unsafe extern "C" fn(fmi2Component, Vrs, usize, *mut fmi2Real) -> fmi2StatusInt;
    pub type fmi2GetIntegerTYPE =
        unsafe extern "C" fn(fmi2Component, Vrs, usize, *mut fmi2Integer) -> fmi2StatusInt;
    pub type fmi2GetBooleanTYPE =
        unsafe extern "C" fn(fmi2Component, Vrs, usize, *mut fmi2Boolean) -> fmi2StatusInt;
    pub type fmi2GetStringTYPE =
        unsafe extern "C" fn(fmi2Component, Vrs, usize, *mut fmi2String) -> fmi2StatusInt;
    pub type fmi2SetRealTYPE =
        unsafe extern "C" fn(fmi2Component, Vrs, usize, *const fmi2Real) -> fmi2StatusInt;
    pub type fmi2SetIntegerTYPE =
        unsafe extern "C" fn(fmi2Component, Vrs, usize, *const fmi2Integer) -> fmi2StatusInt;
    pub type fmi2SetBooleanTYPE =
        unsafe extern "C" fn(fmi2Component, Vrs, usize, *const fmi2Boolean) -> fmi2StatusInt;
    pub type fmi2SetStringTYPE =
        unsafe extern "C" fn(fmi2Component, Vrs, usize, *const fmi2String) -> fmi2StatusInt;
    pub type fmi2DoStepTYPE =
        unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2StatusInt;
    /// Co-Simulation input interpolation and output derivatives (§4.2.1).
    pub type fmi2SetRealInputDerivativesTYPE = unsafe extern "C" fn(
        fmi2Component,
        Vrs,
        usize,
        *const fmi2Integer,
        *const fmi2Real,
    ) -> fmi2StatusInt;
    pub type fmi2GetRealOutputDerivativesTYPE = unsafe extern "C" fn(
        fmi2Component,
        Vrs,
        usize,
        *const fmi2Integer,
        *mut fmi2Real,
    ) -> fmi2StatusInt;
    /// `fmi2GetDirectionalDerivative` (§2.1.9): the unknowns' value
    /// references and count, the knowns' and their count, the knowns'
    /// seed, the unknowns' sensitivities.
    pub type fmi2GetDirectionalDerivativeTYPE = unsafe extern "C" fn(
        fmi2Component,
        Vrs,
        usize,
        Vrs,
        usize,
        *const fmi2Real,
        *mut fmi2Real,
    ) -> fmi2StatusInt;
    pub type fmi2GetFMUstateTYPE =
        unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2StatusInt;
    pub type fmi2SetFMUstateTYPE =
        unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2StatusInt;
    pub type fmi2FreeFMUstateTYPE =
        unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2StatusInt;
    /// `fmi2StatusKind` as `c_int`.
    pub type fmi2GetRealStatusTYPE =
        unsafe extern "C" fn(fmi2Component, c_int, *mut fmi2Real) -> fmi2StatusInt;
    pub type fmi2GetBooleanStatusTYPE =
        unsafe extern "C" fn(fmi2Component, c_int, *mut fmi2Boolean) -> fmi2StatusInt;

    // Model Exchange (FMI 2.0 §3.2).
    pub type fmi2SetTimeTYPE = unsafe extern "C" fn(fmi2Component, fmi2Real) -> fmi2StatusInt;
    pub type fmi2SetContinuousStatesTYPE =
        unsafe extern "C" fn(fmi2Component, *const fmi2Real, usize) -> fmi2StatusInt;
    pub type fmi2GetContinuousStatesTYPE =
        unsafe extern "C" fn(fmi2Component, *mut fmi2Real, usize) -> fmi2StatusInt;
    pub type fmi2GetDerivativesTYPE =
        unsafe extern "C" fn(fmi2Component, *mut fmi2Real, usize) -> fmi2StatusInt;
    pub type fmi2GetEventIndicatorsTYPE =
        unsafe extern "C" fn(fmi2Component, *mut fmi2Real, usize) -> fmi2StatusInt;
    pub type fmi2GetNominalsOfContinuousStatesTYPE =
        unsafe extern "C" fn(fmi2Component, *mut fmi2Real, usize) -> fmi2StatusInt;
    pub type fmi2EnterEventModeTYPE = unsafe extern "C" fn(fmi2Component) -> fmi2StatusInt;
    pub type fmi2NewDiscreteStatesTYPE =
        unsafe extern "C" fn(fmi2Component, *mut fmi2EventInfo) -> fmi2StatusInt;
    pub type fmi2EnterContinuousTimeModeTYPE = unsafe extern "C" fn(fmi2Component) -> fmi2StatusInt;
    pub type fmi2CompletedIntegratorStepTYPE = unsafe extern "C" fn(
        fmi2Component,
        fmi2Boolean,
        *mut fmi2Boolean,
        *mut fmi2Boolean,
    ) -> fmi2StatusInt;
}

/// The FMI 3.0 functions an importer calls, as the function-pointer types
/// of `fmi3FunctionTypes.h`, statuses as raw `c_int` (checked by the
/// importer), `fmi3Boolean` as a byte, and the logger's status as `c_int`
/// too (an FMU may pass any integer).
pub mod fmi3 {
    use super::*;

    type Vrs = *const fmi3ValueReference;
    pub type fmi3StatusInt = c_int;

    /// `fmi3LogMessageCallback` as the importer defines it.
    pub type fmi3LogMessageCallbackInt =
        Option<unsafe extern "C" fn(fmi3InstanceEnvironment, c_int, fmi3String, fmi3String)>;

    pub type fmi3GetVersionTYPE = unsafe extern "C" fn() -> *const c_char;
    pub type fmi3SetDebugLoggingTYPE =
        unsafe extern "C" fn(fmi3Instance, fmi3Boolean, usize, *const fmi3String) -> fmi3StatusInt;
    pub type fmi3InstantiateModelExchangeTYPE = unsafe extern "C" fn(
        fmi3String,
        fmi3String,
        fmi3String,
        fmi3Boolean,
        fmi3Boolean,
        fmi3InstanceEnvironment,
        fmi3LogMessageCallbackInt,
    ) -> fmi3Instance;
    pub type fmi3InstantiateCoSimulationTYPE = unsafe extern "C" fn(
        fmi3String,
        fmi3String,
        fmi3String,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        Vrs,
        usize,
        fmi3InstanceEnvironment,
        fmi3LogMessageCallbackInt,
        fmi3IntermediateUpdateCallback,
    ) -> fmi3Instance;
    pub type fmi3FreeInstanceTYPE = unsafe extern "C" fn(fmi3Instance);
    pub type fmi3EnterInitializationModeTYPE = unsafe extern "C" fn(
        fmi3Instance,
        fmi3Boolean,
        f64,
        f64,
        fmi3Boolean,
        f64,
    ) -> fmi3StatusInt;
    pub type fmi3ExitInitializationModeTYPE = unsafe extern "C" fn(fmi3Instance) -> fmi3StatusInt;
    pub type fmi3TerminateTYPE = unsafe extern "C" fn(fmi3Instance) -> fmi3StatusInt;
    pub type fmi3GetFloat64TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut f64, usize) -> fmi3StatusInt;
    pub type fmi3GetInt32TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut i32, usize) -> fmi3StatusInt;
    pub type fmi3GetInt64TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut i64, usize) -> fmi3StatusInt;
    pub type fmi3GetBooleanTYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut fmi3Boolean, usize) -> fmi3StatusInt;
    pub type fmi3GetStringTYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut fmi3String, usize) -> fmi3StatusInt;
    pub type fmi3SetFloat64TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const f64, usize) -> fmi3StatusInt;
    pub type fmi3SetInt32TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const i32, usize) -> fmi3StatusInt;
    pub type fmi3SetInt64TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const i64, usize) -> fmi3StatusInt;
    pub type fmi3SetBooleanTYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const fmi3Boolean, usize) -> fmi3StatusInt;
    pub type fmi3GetUInt64TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut u64, usize) -> fmi3StatusInt;
    pub type fmi3SetUInt64TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const u64, usize) -> fmi3StatusInt;
    pub type fmi3GetFloat32TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut f32, usize) -> fmi3StatusInt;
    pub type fmi3SetFloat32TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const f32, usize) -> fmi3StatusInt;
    pub type fmi3GetInt8TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut i8, usize) -> fmi3StatusInt;
    pub type fmi3SetInt8TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const i8, usize) -> fmi3StatusInt;
    pub type fmi3GetUInt8TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut u8, usize) -> fmi3StatusInt;
    pub type fmi3SetUInt8TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const u8, usize) -> fmi3StatusInt;
    pub type fmi3GetInt16TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut i16, usize) -> fmi3StatusInt;
    pub type fmi3SetInt16TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const i16, usize) -> fmi3StatusInt;
    pub type fmi3GetUInt16TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut u16, usize) -> fmi3StatusInt;
    pub type fmi3SetUInt16TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const u16, usize) -> fmi3StatusInt;
    pub type fmi3GetUInt32TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *mut u32, usize) -> fmi3StatusInt;
    pub type fmi3SetUInt32TYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const u32, usize) -> fmi3StatusInt;
    /// `fmi3GetBinary`: sizes and pointers to the FMU's bytes, one each per value.
    pub type fmi3GetBinaryTYPE = unsafe extern "C" fn(
        fmi3Instance,
        Vrs,
        usize,
        *mut usize,
        *mut *const fmi3Byte,
        usize,
    ) -> fmi3StatusInt;
    pub type fmi3SetBinaryTYPE = unsafe extern "C" fn(
        fmi3Instance,
        Vrs,
        usize,
        *const usize,
        *const *const fmi3Byte,
        usize,
    ) -> fmi3StatusInt;
    pub type fmi3EnterConfigurationModeTYPE = unsafe extern "C" fn(fmi3Instance) -> fmi3StatusInt;
    pub type fmi3ExitConfigurationModeTYPE = unsafe extern "C" fn(fmi3Instance) -> fmi3StatusInt;
    pub type fmi3SetStringTYPE =
        unsafe extern "C" fn(fmi3Instance, Vrs, usize, *const fmi3String, usize) -> fmi3StatusInt;
    /// FMU states (§2.2.10): get (into a new or a given state), set, free.
    pub type fmi3GetFMUStateTYPE =
        unsafe extern "C" fn(fmi3Instance, *mut fmi3FMUState) -> fmi3StatusInt;
    pub type fmi3SetFMUStateTYPE =
        unsafe extern "C" fn(fmi3Instance, fmi3FMUState) -> fmi3StatusInt;
    pub type fmi3FreeFMUStateTYPE =
        unsafe extern "C" fn(fmi3Instance, *mut fmi3FMUState) -> fmi3StatusInt;
    /// `fmi3GetDirectionalDerivative` (§2.2.11): the unknowns and their
    /// count, the knowns and theirs, the seed and its length, the
    /// sensitivities and their length.
    pub type fmi3GetDirectionalDerivativeTYPE = unsafe extern "C" fn(
        fmi3Instance,
        Vrs,
        usize,
        Vrs,
        usize,
        *const f64,
        usize,
        *mut f64,
        usize,
    ) -> fmi3StatusInt;
    /// `fmi3GetOutputDerivatives` (§2.2.12): values references, their
    /// count, the orders, the values and their count.
    pub type fmi3GetOutputDerivativesTYPE = unsafe extern "C" fn(
        fmi3Instance,
        Vrs,
        usize,
        *const i32,
        *mut f64,
        usize,
    ) -> fmi3StatusInt;
    pub type fmi3DoStepTYPE = unsafe extern "C" fn(
        fmi3Instance,
        f64,
        f64,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut f64,
    ) -> fmi3StatusInt;
    pub type fmi3EnterEventModeTYPE = unsafe extern "C" fn(fmi3Instance) -> fmi3StatusInt;
    pub type fmi3UpdateDiscreteStatesTYPE = unsafe extern "C" fn(
        fmi3Instance,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut f64,
    ) -> fmi3StatusInt;
    pub type fmi3EnterContinuousTimeModeTYPE = unsafe extern "C" fn(fmi3Instance) -> fmi3StatusInt;
    pub type fmi3CompletedIntegratorStepTYPE = unsafe extern "C" fn(
        fmi3Instance,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
    ) -> fmi3StatusInt;
    pub type fmi3SetTimeTYPE = unsafe extern "C" fn(fmi3Instance, f64) -> fmi3StatusInt;
    pub type fmi3SetContinuousStatesTYPE =
        unsafe extern "C" fn(fmi3Instance, *const f64, usize) -> fmi3StatusInt;
    /// Also `fmi3GetContinuousStatesTYPE`, `fmi3GetEventIndicatorsTYPE` and
    /// `fmi3GetNominalsOfContinuousStatesTYPE`: the same signature.
    pub type fmi3GetContinuousStateDerivativesTYPE =
        unsafe extern "C" fn(fmi3Instance, *mut f64, usize) -> fmi3StatusInt;
    pub type fmi3GetNumberOfContinuousStatesTYPE =
        unsafe extern "C" fn(fmi3Instance, *mut usize) -> fmi3StatusInt;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The structs have the layout of the C headers on this platform (LP64:
    /// five pointers; five `int` and a `double`).
    #[test]
    fn struct_layouts_match_the_headers() {
        use std::mem::{offset_of, size_of};
        assert_eq!(
            size_of::<fmi2CallbackFunctions>(),
            5 * size_of::<*const c_void>()
        );
        assert_eq!(
            offset_of!(fmi2CallbackFunctions, component_environment),
            4 * size_of::<*const c_void>()
        );
        assert_eq!(size_of::<fmi2EventInfo>(), 24 + 8);
        assert_eq!(offset_of!(fmi2EventInfo, next_event_time), 24);
        assert_eq!(size_of::<fmi2Status>(), size_of::<c_int>());
    }

    #[test]
    fn statuses_from_raw_integers() {
        for s in [
            fmi2Status::OK,
            fmi2Status::Warning,
            fmi2Status::Discard,
            fmi2Status::Error,
            fmi2Status::Fatal,
            fmi2Status::Pending,
        ] {
            assert_eq!(fmi2Status::from_int(s as c_int), Some(s));
        }
        assert_eq!(fmi2Status::from_int(6), None);
        assert_eq!(fmi2Status::from_int(-1), None);
    }
}
