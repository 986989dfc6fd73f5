//! [`export_fmu3!`](crate::export_fmu3): the `extern "C"` functions of
//! `fmi3Functions.h`, one each, over [`crate::fmi3::functions`].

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
            use $crate::fmi3::functions;
            type M = $model;
            type Vr = *const fmi3ValueReference;

            #[no_mangle]
            pub extern "C" fn fmi3GetVersion() -> *const c_char {
                functions::get_version()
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
                functions::instantiate_model_exchange::<M>(name, token, resources, visible, logging_on, env, log)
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
                functions::instantiate_co_simulation::<M>(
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
                functions::instantiate_scheduled_execution::<M>(name, env, log)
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
                functions::enter_initialization_mode::<M>(c, tol_defined, tol, start, stop_defined, stop)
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
                functions::get_float64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat64(c: fmi3Instance, vr: Vr, n: usize, v: *const f64, nv: usize) -> fmi3Status {
                functions::set_float64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt32(c: fmi3Instance, vr: Vr, n: usize, v: *mut i32, nv: usize) -> fmi3Status {
                functions::get_int32::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt32(c: fmi3Instance, vr: Vr, n: usize, v: *const i32, nv: usize) -> fmi3Status {
                functions::set_int32::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt64(c: fmi3Instance, vr: Vr, n: usize, v: *mut i64, nv: usize) -> fmi3Status {
                functions::get_int64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt64(c: fmi3Instance, vr: Vr, n: usize, v: *const i64, nv: usize) -> fmi3Status {
                functions::set_int64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBoolean(c: fmi3Instance, vr: Vr, n: usize, v: *mut fmi3Boolean, nv: usize) -> fmi3Status {
                functions::get_boolean::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBoolean(c: fmi3Instance, vr: Vr, n: usize, v: *const fmi3Boolean, nv: usize) -> fmi3Status {
                functions::set_boolean::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetString(c: fmi3Instance, vr: Vr, n: usize, v: *mut fmi3String, nv: usize) -> fmi3Status {
                functions::get_string::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetString(c: fmi3Instance, vr: Vr, n: usize, v: *const fmi3String, nv: usize) -> fmi3Status {
                functions::set_string::<M>(c, vr, n, v, nv)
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
                functions::get_uint64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt64(c: fmi3Instance, vr: Vr, n: usize, v: *const u64, nv: usize) -> fmi3Status {
                functions::set_uint64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBinary(c: fmi3Instance, vr: Vr, n: usize, _sizes: *mut usize, _v: *mut *const u8, _nv: usize) -> fmi3Status {
                functions::no_such_type::<M>(c, "fmi3GetBinary", vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBinary(c: fmi3Instance, vr: Vr, n: usize, _sizes: *const usize, _v: *const *const u8, _nv: usize) -> fmi3Status {
                functions::no_such_type::<M>(c, "fmi3SetBinary", vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetClock(c: fmi3Instance, vr: Vr, n: usize, _v: *mut fmi3Boolean) -> fmi3Status {
                functions::no_such_type::<M>(c, "fmi3GetClock", vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetClock(c: fmi3Instance, vr: Vr, n: usize, _v: *const fmi3Boolean) -> fmi3Status {
                functions::no_such_type::<M>(c, "fmi3SetClock", vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(c: fmi3Instance, vr: fmi3ValueReference, n: *mut usize) -> fmi3Status {
                functions::get_number_of_variable_dependencies::<M>(c, vr, n)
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
                functions::get_variable_dependencies::<M>(c, dependent, e1, independents, e2, kinds, n)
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
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(c: fmi3Instance, u: Vr, nu: usize, k: Vr, nk: usize, s: *const f64, ns: usize, out: *mut f64, no: usize) -> fmi3Status {
                functions::get_directional_derivative::<M>(c, (u, nu), (k, nk), (s, ns), (out, no))
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(c: fmi3Instance, _u: Vr, _nu: usize, _k: Vr, _nk: usize, _s: *const f64, _ns: usize, _out: *mut f64, _no: usize) -> fmi3Status {
                functions::unsupported::<M>(c, "fmi3GetAdjointDerivative", "not supported (providesAdjointDerivatives=\"false\")")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: fmi3Instance) -> fmi3Status {
                functions::enter_configuration_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: fmi3Instance) -> fmi3Status {
                functions::exit_configuration_mode::<M>(c)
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
                functions::unsupported::<M>(c, "fmi3EvaluateDiscreteStates", "not supported (providesEvaluateDiscreteStates=\"false\")")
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
                functions::update_discrete_states::<M>(c, needs_update, terminate, nominals, values, next_defined, next)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: fmi3Instance) -> fmi3Status {
                $crate::shared::enter_continuous_time_mode_as::<M>("fmi3EnterContinuousTimeMode", c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(c: fmi3Instance, no_prior: fmi3Boolean, enter: *mut fmi3Boolean, terminate: *mut fmi3Boolean) -> fmi3Status {
                functions::completed_integrator_step::<M>(c, no_prior, enter, terminate)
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
                functions::get_continuous_state_derivatives::<M>(c, dx, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetEventIndicators(c: fmi3Instance, z: *mut f64, n: usize) -> fmi3Status {
                functions::get_event_indicators::<M>(c, z, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetContinuousStates(c: fmi3Instance, x: *mut f64, n: usize) -> fmi3Status {
                functions::get_continuous_states::<M>(c, x, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(c: fmi3Instance, x: *mut f64, n: usize) -> fmi3Status {
                functions::get_nominals_of_continuous_states::<M>(c, x, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: fmi3Instance, n: *mut usize) -> fmi3Status {
                functions::get_count::<M>(c, "fmi3GetNumberOfEventIndicators", n, |_| <M as $crate::FmuModel>::table().event_indicator_count())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: fmi3Instance, n: *mut usize) -> fmi3Status {
                functions::get_count::<M>(c, "fmi3GetNumberOfContinuousStates", n, |i| i.state_count())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterStepMode(c: fmi3Instance) -> fmi3Status {
                functions::unsupported::<M>(c, "fmi3EnterStepMode", "not supported (hasEventMode=\"false\": the instance is in step mode after initialization)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(c: fmi3Instance, vr: Vr, n: usize, o: *const i32, v: *mut f64, nv: usize) -> fmi3Status {
                functions::get_output_derivatives::<M>(c, vr, n, o, v, nv)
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
                functions::do_step::<M>(c, t, h, no_prior, event, terminate, early, last)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ActivateModelPartition(c: fmi3Instance, _clock: fmi3ValueReference, _t: f64) -> fmi3Status {
                functions::unsupported::<M>(c, "fmi3ActivateModelPartition", "Scheduled Execution is not supported")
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
            functions::no_such_type::<$m>(c, stringify!($name), vr, n)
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
            functions::unsupported::<$m>(c, stringify!($name), "this FMU has no clocks")
        }
    };
}
