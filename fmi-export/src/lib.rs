//! The FMI 2.0 and FMI 3.0 C boundaries — Co-Simulation and Model Exchange,
//! both versions from one binary — written once for every FMU of this
//! project: `api` (FMI 2.0) and `api3` (FMI 3.0) on what they share
//! (`shared`), over the same [`Instance`], `describe` and `describe3` writing both description
//! dialects from the same [`ModelTable`].
//!
//! A model is plain Rust implementing [`FmuModel`] with a [`ModelTable`]
//! that declares each variable once. [`export_fmu!`] emits every function of
//! `fmi2Functions.h` that an FMU with both interfaces exports; each one checks its
//! arguments and the state machine, runs under `catch_unwind` (a panic
//! becomes `fmi2Fatal` plus a log line) and logs every error it returns
//! through the importer's logger. [`describe`] writes the model description
//! and the documentation from the same table.

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod api;
pub mod api3;
pub mod describe;
pub mod describe3;
/// The C types of both FMI versions (the `fmi-ctypes` crate, shared with
/// the importer).
pub use fmi_ctypes as ffi;
mod handle;
mod identity;
mod instance;
pub mod logger;
mod model;
pub mod phase;
#[doc(hidden)]
pub mod shared;
mod snapshot;
mod variables;

pub use instance::{Instance, TIME_TOLERANCE};
pub use model::{Context, EventUpdate, FmuModel, Interface, ModelError};
pub use model_description;
pub use phase::Phase;
pub use snapshot::{FORMAT_VERSION as STATE_FORMAT_VERSION, MAGIC as STATE_MAGIC_BYTES};
pub use variables::{
    Access, ArrayVar, Dim, EnumType, ModelInfo, ModelTable, RealGet, RealSet, Settable, Var, TIME,
    TIME_VR,
};

/// Write `modelDescription.xml` and `documentation/index.html` of the model
/// into `dir` (the entry point of each FMU crate's `describe` binary).
pub fn write_description<M: FmuModel>(dir: &std::path::Path) -> std::io::Result<()> {
    write_description_with::<M>(dir, "")
}

/// Write the FMI 3.0 `modelDescription.xml` of the model into `dir`, from
/// the same table (and the same documentation page beside it).
pub fn write_description3_with<M: FmuModel>(
    dir: &std::path::Path,
    model_html: &str,
) -> std::io::Result<()> {
    let table = M::table();
    std::fs::create_dir_all(dir.join("documentation"))?;
    std::fs::write(
        dir.join("modelDescription.xml"),
        describe3::model_description3_xml(table),
    )?;
    std::fs::write(
        dir.join("documentation/index.html"),
        describe::documentation_html_with(table, model_html),
    )?;
    Ok(())
}

/// [`write_description`] with the model's own documentation (HTML) on the
/// documentation page.
pub fn write_description_with<M: FmuModel>(
    dir: &std::path::Path,
    model_html: &str,
) -> std::io::Result<()> {
    let table = M::table();
    std::fs::create_dir_all(dir.join("documentation"))?;
    std::fs::write(
        dir.join("modelDescription.xml"),
        describe::model_description_xml(table),
    )?;
    std::fs::write(
        dir.join("documentation/index.html"),
        describe::documentation_html_with(table, model_html),
    )?;
    Ok(())
}

/// Emit the `extern "C"` FMI 2.0 API (Co-Simulation and Model Exchange)
/// for one model type.
/// Invoke it exactly once, in the FMU's cdylib crate.
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        mod fmi_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use super::*;
            use std::ffi::{c_char, c_int};
            use $crate::api;
            use $crate::ffi::*;
            type M = $model;

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                api::get_types_platform()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                api::get_version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: usize,
                cats: *const fmi2String,
            ) -> fmi2Status {
                api::set_debug_logging::<M>(c, on, n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: fmi2String,
                fmu_type: c_int,
                guid: fmi2String,
                resources: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging_on: fmi2Boolean,
            ) -> fmi2Component {
                api::instantiate::<M>(
                    name, fmu_type, guid, resources, functions, visible, logging_on,
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                $crate::shared::free_instance::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                tol_defined: fmi2Boolean,
                tol: fmi2Real,
                start: fmi2Real,
                stop_defined: fmi2Boolean,
                stop: fmi2Real,
            ) -> fmi2Status {
                api::setup_experiment::<M>(c, tol_defined, tol, start, stop_defined, stop)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                api::enter_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                api::exit_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                api::terminate::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                api::reset::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                value: *mut fmi2Real,
            ) -> fmi2Status {
                api::get_real::<M>(c, vr, n, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                value: *mut fmi2Integer,
            ) -> fmi2Status {
                api::get_integer::<M>(c, vr, n, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                value: *mut fmi2Boolean,
            ) -> fmi2Status {
                api::get_boolean::<M>(c, vr, n, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                value: *mut fmi2String,
            ) -> fmi2Status {
                api::get_string::<M>(c, vr, n, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                value: *const fmi2Real,
            ) -> fmi2Status {
                api::set_real::<M>(c, vr, n, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                value: *const fmi2Integer,
            ) -> fmi2Status {
                api::set_integer::<M>(c, vr, n, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                value: *const fmi2Boolean,
            ) -> fmi2Status {
                api::set_boolean::<M>(c, vr, n, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                value: *const fmi2String,
            ) -> fmi2Status {
                api::set_string::<M>(c, vr, n, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: fmi2Component,
                state: *mut fmi2FMUstate,
            ) -> fmi2Status {
                api::get_fmu_state::<M>(c, state)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: fmi2Component,
                state: fmi2FMUstate,
            ) -> fmi2Status {
                api::set_fmu_state::<M>(c, state)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: fmi2Component,
                state: *mut fmi2FMUstate,
            ) -> fmi2Status {
                api::free_fmu_state::<M>(c, state)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                state: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                api::serialized_fmu_state_size::<M>(c, state, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                state: fmi2FMUstate,
                bytes: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                api::serialize_fmu_state::<M>(c, state, bytes, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                bytes: *const fmi2Byte,
                size: usize,
                state: *mut fmi2FMUstate,
            ) -> fmi2Status {
                api::deserialize_fmu_state::<M>(c, bytes, size, state)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                _unknown: *const fmi2ValueReference,
                _n_unknown: usize,
                _known: *const fmi2ValueReference,
                _n_known: usize,
                _dv_known: *const fmi2Real,
                _dv_unknown: *mut fmi2Real,
            ) -> fmi2Status {
                api::get_directional_derivative::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _value: *const fmi2Real,
            ) -> fmi2Status {
                api::set_real_input_derivatives::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _value: *mut fmi2Real,
            ) -> fmi2Status {
                api::get_real_output_derivatives::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                t: fmi2Real,
                h: fmi2Real,
                no_set_prior: fmi2Boolean,
            ) -> fmi2Status {
                api::do_step::<M>(c, t, h, no_set_prior)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, t: fmi2Real) -> fmi2Status {
                api::set_time::<M>(c, t)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetContinuousStates(
                c: fmi2Component,
                x: *const fmi2Real,
                nx: usize,
            ) -> fmi2Status {
                api::set_continuous_states::<M>(c, x, nx)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDerivatives(
                c: fmi2Component,
                dx: *mut fmi2Real,
                nx: usize,
            ) -> fmi2Status {
                api::get_derivatives::<M>(c, dx, nx)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetEventIndicators(
                c: fmi2Component,
                z: *mut fmi2Real,
                ni: usize,
            ) -> fmi2Status {
                api::get_event_indicators::<M>(c, z, ni)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetContinuousStates(
                c: fmi2Component,
                x: *mut fmi2Real,
                nx: usize,
            ) -> fmi2Status {
                api::get_continuous_states::<M>(c, x, nx)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
                c: fmi2Component,
                x: *mut fmi2Real,
                nx: usize,
            ) -> fmi2Status {
                api::get_nominals_of_continuous_states::<M>(c, x, nx)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
                api::enter_event_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(
                c: fmi2Component,
                info: *mut fmi2EventInfo,
            ) -> fmi2Status {
                api::new_discrete_states::<M>(c, info)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
                api::enter_continuous_time_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
                c: fmi2Component,
                no_prior: fmi2Boolean,
                enter_event_mode: *mut fmi2Boolean,
                terminate: *mut fmi2Boolean,
            ) -> fmi2Status {
                api::completed_integrator_step::<M>(c, no_prior, enter_event_mode, terminate)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                api::cancel_step::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                kind: c_int,
                value: *mut fmi2Status,
            ) -> fmi2Status {
                api::get_status::<M>(c, kind, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                kind: c_int,
                value: *mut fmi2Real,
            ) -> fmi2Status {
                api::get_real_status::<M>(c, kind, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                kind: c_int,
                value: *mut fmi2Integer,
            ) -> fmi2Status {
                api::get_integer_status::<M>(c, kind, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                kind: c_int,
                value: *mut fmi2Boolean,
            ) -> fmi2Status {
                api::get_boolean_status::<M>(c, kind, value)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                kind: c_int,
                value: *mut fmi2String,
            ) -> fmi2Status {
                api::get_string_status::<M>(c, kind, value)
            }
        }
        pub use fmi_exports::*;
    };
}

/// Emit the `extern "C"` FMI 3.0 API (Model Exchange and Co-Simulation) for
/// one model type, beside the FMI 2.0 one of [`export_fmu!`]: the same
/// binary serves the FMI 2.0 and the FMI 3.0 FMU. Invoke it once, in the
/// FMU's cdylib crate.
#[macro_export]
macro_rules! export_fmu3 {
    ($model:ty) => {
        mod fmi3_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]
            use super::*;
            use std::ffi::{c_char, c_int};
            use $crate::ffi::*;
            use $crate::api3;
            type M = $model;
            type Vr = *const fmi3ValueReference;

            #[no_mangle]
            pub extern "C" fn fmi3GetVersion() -> *const c_char {
                api3::get_version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                c: fmi3Instance,
                on: fmi3Boolean,
                n: usize,
                cats: *const fmi3String,
            ) -> fmi3Status {
                $crate::shared::set_debug_logging_as::<M>("fmi3SetDebugLogging", c, c_int::from(on != 0), n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                name: fmi3String,
                token: fmi3String,
                resources: fmi3String,
                visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                env: fmi3InstanceEnvironment,
                log: fmi3LogMessageCallback,
            ) -> fmi3Instance {
                api3::instantiate_model_exchange::<M>(name, token, resources, visible, logging_on, env, log)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: fmi3String,
                token: fmi3String,
                resources: fmi3String,
                visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                event_mode_used: fmi3Boolean,
                early_return_allowed: fmi3Boolean,
                required: Vr,
                n_required: usize,
                env: fmi3InstanceEnvironment,
                log: fmi3LogMessageCallback,
                intermediate: fmi3IntermediateUpdateCallback,
            ) -> fmi3Instance {
                api3::instantiate_co_simulation::<M>(
                    name, token, resources, visible, logging_on, event_mode_used,
                    early_return_allowed, required, n_required, env, log, intermediate,
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                name: fmi3String,
                _token: fmi3String,
                _resources: fmi3String,
                _visible: fmi3Boolean,
                _logging_on: fmi3Boolean,
                env: fmi3InstanceEnvironment,
                log: fmi3LogMessageCallback,
                _clock_update: fmi3ClockUpdateCallback,
                _lock: fmi3LockPreemptionCallback,
                _unlock: fmi3LockPreemptionCallback,
            ) -> fmi3Instance {
                api3::instantiate_scheduled_execution::<M>(name, env, log)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeInstance(c: fmi3Instance) {
                $crate::shared::free_instance::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(
                c: fmi3Instance,
                tol_defined: fmi3Boolean,
                tol: f64,
                start: f64,
                stop_defined: fmi3Boolean,
                stop: f64,
            ) -> fmi3Status {
                api3::enter_initialization_mode::<M>(c, tol_defined, tol, start, stop_defined, stop)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(c: fmi3Instance) -> fmi3Status {
                $crate::shared::exit_initialization_mode_as::<M>("fmi3ExitInitializationMode", c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterEventMode(c: fmi3Instance) -> fmi3Status {
                $crate::shared::enter_event_mode_as::<M>("fmi3EnterEventMode", c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Terminate(c: fmi3Instance) -> fmi3Status {
                $crate::shared::terminate_as::<M>("fmi3Terminate", c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Reset(c: fmi3Instance) -> fmi3Status {
                $crate::shared::reset_as::<M>("fmi3Reset", c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFloat64(c: fmi3Instance, vr: Vr, n: usize, v: *mut f64, nv: usize) -> fmi3Status {
                api3::get_float64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat64(c: fmi3Instance, vr: Vr, n: usize, v: *const f64, nv: usize) -> fmi3Status {
                api3::set_float64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt32(c: fmi3Instance, vr: Vr, n: usize, v: *mut i32, nv: usize) -> fmi3Status {
                api3::get_int32::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt32(c: fmi3Instance, vr: Vr, n: usize, v: *const i32, nv: usize) -> fmi3Status {
                api3::set_int32::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt64(c: fmi3Instance, vr: Vr, n: usize, v: *mut i64, nv: usize) -> fmi3Status {
                api3::get_int64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt64(c: fmi3Instance, vr: Vr, n: usize, v: *const i64, nv: usize) -> fmi3Status {
                api3::set_int64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBoolean(c: fmi3Instance, vr: Vr, n: usize, v: *mut fmi3Boolean, nv: usize) -> fmi3Status {
                api3::get_boolean::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBoolean(c: fmi3Instance, vr: Vr, n: usize, v: *const fmi3Boolean, nv: usize) -> fmi3Status {
                api3::set_boolean::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetString(c: fmi3Instance, vr: Vr, n: usize, v: *mut fmi3String, nv: usize) -> fmi3Status {
                api3::get_string::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetString(c: fmi3Instance, vr: Vr, n: usize, v: *const fmi3String, nv: usize) -> fmi3Status {
                api3::set_string::<M>(c, vr, n, v, nv)
            }
            // The types this model has no variables of.
            $crate::fmi3_no_such_type!(M, fmi3GetFloat32, *mut f32);
            $crate::fmi3_no_such_type!(M, fmi3SetFloat32, *const f32);
            $crate::fmi3_no_such_type!(M, fmi3GetInt8, *mut i8);
            $crate::fmi3_no_such_type!(M, fmi3SetInt8, *const i8);
            $crate::fmi3_no_such_type!(M, fmi3GetUInt8, *mut u8);
            $crate::fmi3_no_such_type!(M, fmi3SetUInt8, *const u8);
            $crate::fmi3_no_such_type!(M, fmi3GetInt16, *mut i16);
            $crate::fmi3_no_such_type!(M, fmi3SetInt16, *const i16);
            $crate::fmi3_no_such_type!(M, fmi3GetUInt16, *mut u16);
            $crate::fmi3_no_such_type!(M, fmi3SetUInt16, *const u16);
            $crate::fmi3_no_such_type!(M, fmi3GetUInt32, *mut u32);
            $crate::fmi3_no_such_type!(M, fmi3SetUInt32, *const u32);
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt64(c: fmi3Instance, vr: Vr, n: usize, v: *mut u64, nv: usize) -> fmi3Status {
                api3::get_uint64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt64(c: fmi3Instance, vr: Vr, n: usize, v: *const u64, nv: usize) -> fmi3Status {
                api3::set_uint64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBinary(c: fmi3Instance, vr: Vr, n: usize, _sizes: *mut usize, _v: *mut *const u8, _nv: usize) -> fmi3Status {
                api3::no_such_type::<M>(c, "fmi3GetBinary", vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBinary(c: fmi3Instance, vr: Vr, n: usize, _sizes: *const usize, _v: *const *const u8, _nv: usize) -> fmi3Status {
                api3::no_such_type::<M>(c, "fmi3SetBinary", vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetClock(c: fmi3Instance, vr: Vr, n: usize, _v: *mut fmi3Boolean) -> fmi3Status {
                api3::no_such_type::<M>(c, "fmi3GetClock", vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetClock(c: fmi3Instance, vr: Vr, n: usize, _v: *const fmi3Boolean) -> fmi3Status {
                api3::no_such_type::<M>(c, "fmi3SetClock", vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(c: fmi3Instance, vr: fmi3ValueReference, n: *mut usize) -> fmi3Status {
                api3::get_number_of_variable_dependencies::<M>(c, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(
                c: fmi3Instance,
                dependent: fmi3ValueReference,
                e1: *mut usize,
                independents: *mut fmi3ValueReference,
                e2: *mut usize,
                kinds: *mut c_int,
                n: usize,
            ) -> fmi3Status {
                api3::get_variable_dependencies::<M>(c, dependent, e1, independents, e2, kinds, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFMUState(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
                $crate::shared::get_fmu_state_as::<M>("fmi3GetFMUState", c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFMUState(c: fmi3Instance, s: fmi3FMUState) -> fmi3Status {
                $crate::shared::set_fmu_state_as::<M>("fmi3SetFMUState", c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeFMUState(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
                $crate::shared::free_fmu_state_as::<M>("fmi3FreeFMUState", c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(c: fmi3Instance, s: fmi3FMUState, size: *mut usize) -> fmi3Status {
                $crate::shared::serialized_fmu_state_size_as::<M>("fmi3SerializedFMUStateSize", c, s, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializeFMUState(c: fmi3Instance, s: fmi3FMUState, bytes: *mut fmi3Byte, size: usize) -> fmi3Status {
                $crate::shared::serialize_fmu_state_as::<M>("fmi3SerializeFMUState", c, s, bytes.cast(), size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(c: fmi3Instance, bytes: *const fmi3Byte, size: usize, s: *mut fmi3FMUState) -> fmi3Status {
                $crate::shared::deserialize_fmu_state_as::<M>("fmi3DeserializeFMUState", c, bytes.cast(), size, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(c: fmi3Instance, _u: Vr, _nu: usize, _k: Vr, _nk: usize, _s: *const f64, _ns: usize, _out: *mut f64, _no: usize) -> fmi3Status {
                api3::unsupported::<M>(c, "fmi3GetDirectionalDerivative", "not supported (providesDirectionalDerivatives=\"false\")")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(c: fmi3Instance, _u: Vr, _nu: usize, _k: Vr, _nk: usize, _s: *const f64, _ns: usize, _out: *mut f64, _no: usize) -> fmi3Status {
                api3::unsupported::<M>(c, "fmi3GetAdjointDerivative", "not supported (providesAdjointDerivatives=\"false\")")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: fmi3Instance) -> fmi3Status {
                api3::enter_configuration_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: fmi3Instance) -> fmi3Status {
                api3::exit_configuration_mode::<M>(c)
            }
            $crate::fmi3_no_clocks!(M, fmi3GetIntervalDecimal, *mut f64, *mut c_int);
            $crate::fmi3_no_clocks!(M, fmi3GetIntervalFraction, *mut u64, *mut u64, *mut c_int);
            $crate::fmi3_no_clocks!(M, fmi3GetShiftDecimal, *mut f64);
            $crate::fmi3_no_clocks!(M, fmi3GetShiftFraction, *mut u64, *mut u64);
            $crate::fmi3_no_clocks!(M, fmi3SetIntervalDecimal, *const f64);
            $crate::fmi3_no_clocks!(M, fmi3SetIntervalFraction, *const u64, *const u64);
            $crate::fmi3_no_clocks!(M, fmi3SetShiftDecimal, *const f64);
            $crate::fmi3_no_clocks!(M, fmi3SetShiftFraction, *const u64, *const u64);
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: fmi3Instance) -> fmi3Status {
                api3::unsupported::<M>(c, "fmi3EvaluateDiscreteStates", "not supported (providesEvaluateDiscreteStates=\"false\")")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
                c: fmi3Instance,
                needs_update: *mut fmi3Boolean,
                terminate: *mut fmi3Boolean,
                nominals: *mut fmi3Boolean,
                values: *mut fmi3Boolean,
                next_defined: *mut fmi3Boolean,
                next: *mut f64,
            ) -> fmi3Status {
                api3::update_discrete_states::<M>(c, needs_update, terminate, nominals, values, next_defined, next)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: fmi3Instance) -> fmi3Status {
                $crate::shared::enter_continuous_time_mode_as::<M>("fmi3EnterContinuousTimeMode", c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(c: fmi3Instance, no_prior: fmi3Boolean, enter: *mut fmi3Boolean, terminate: *mut fmi3Boolean) -> fmi3Status {
                api3::completed_integrator_step::<M>(c, no_prior, enter, terminate)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetTime(c: fmi3Instance, t: f64) -> fmi3Status {
                $crate::shared::set_time_as::<M>("fmi3SetTime", c, t)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetContinuousStates(c: fmi3Instance, x: *const f64, n: usize) -> fmi3Status {
                $crate::shared::set_continuous_states_as::<M>("fmi3SetContinuousStates", c, x, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(c: fmi3Instance, dx: *mut f64, n: usize) -> fmi3Status {
                api3::get_continuous_state_derivatives::<M>(c, dx, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetEventIndicators(c: fmi3Instance, z: *mut f64, n: usize) -> fmi3Status {
                api3::get_event_indicators::<M>(c, z, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetContinuousStates(c: fmi3Instance, x: *mut f64, n: usize) -> fmi3Status {
                api3::get_continuous_states::<M>(c, x, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(c: fmi3Instance, x: *mut f64, n: usize) -> fmi3Status {
                api3::get_nominals_of_continuous_states::<M>(c, x, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: fmi3Instance, n: *mut usize) -> fmi3Status {
                api3::get_count::<M>(c, "fmi3GetNumberOfEventIndicators", n, |_| <M as $crate::FmuModel>::table().event_indicator_count())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: fmi3Instance, n: *mut usize) -> fmi3Status {
                api3::get_count::<M>(c, "fmi3GetNumberOfContinuousStates", n, |i| i.state_count())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterStepMode(c: fmi3Instance) -> fmi3Status {
                api3::unsupported::<M>(c, "fmi3EnterStepMode", "not supported (hasEventMode=\"false\": the instance is in step mode after initialization)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(c: fmi3Instance, _vr: Vr, _n: usize, _o: *const i32, _v: *mut f64, _nv: usize) -> fmi3Status {
                api3::unsupported::<M>(c, "fmi3GetOutputDerivatives", "not supported (maxOutputDerivativeOrder=\"0\")")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DoStep(
                c: fmi3Instance,
                t: f64,
                h: f64,
                no_prior: fmi3Boolean,
                event: *mut fmi3Boolean,
                terminate: *mut fmi3Boolean,
                early: *mut fmi3Boolean,
                last: *mut f64,
            ) -> fmi3Status {
                api3::do_step::<M>(c, t, h, no_prior, event, terminate, early, last)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ActivateModelPartition(c: fmi3Instance, _clock: fmi3ValueReference, _t: f64) -> fmi3Status {
                api3::unsupported::<M>(c, "fmi3ActivateModelPartition", "Scheduled Execution is not supported")
            }
        }
        pub use fmi3_exports::*;
    };
}

/// A getter or setter of a variable type the model does not have.
#[doc(hidden)]
#[macro_export]
macro_rules! fmi3_no_such_type {
    ($m:ty, $name:ident, $values:ty) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: fmi3Instance,
            vr: *const fmi3ValueReference,
            n: usize,
            _v: $values,
            _nv: usize,
        ) -> fmi3Status {
            api3::no_such_type::<$m>(c, stringify!($name), vr, n)
        }
    };
}

/// A clock interval or shift function: this model has no clocks.
#[doc(hidden)]
#[macro_export]
macro_rules! fmi3_no_clocks {
    ($m:ty, $name:ident, $($arg:ty),+) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: fmi3Instance,
            _vr: *const fmi3ValueReference,
            _n: usize,
            $(_: $arg),+
        ) -> fmi3Status {
            api3::unsupported::<$m>(c, stringify!($name), "this FMU has no clocks")
        }
    };
}
