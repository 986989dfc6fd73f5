//! What a model implements to become an FMU: plain Rust, no FFI.

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::ffi::fmi2Status;
use crate::logger::{Category, Logger};
use crate::table::ModelTable;

/// A failure of the model's own computation, reported as `fmi2Error` with
/// this message. The model promises its state is unchanged when it returns one.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError(pub String);

impl<T: Into<String>> From<T> for ModelError {
    fn from(s: T) -> Self {
        ModelError(s.into())
    }
}

/// The interface an instance was instantiated for (`fmuType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum Interface {
    /// The importer integrates the continuous states (FMI 2.0 §3).
    ModelExchange,
    /// The FMU advances itself in `fmi2DoStep` (FMI 2.0 §4).
    CoSimulation,
}

impl Interface {
    /// The standard's name for it.
    pub fn name(self) -> &'static str {
        match self {
            Interface::ModelExchange => "Model Exchange",
            Interface::CoSimulation => "Co-Simulation",
        }
    }
}

/// What `fmi2NewDiscreteStates` reports back (FMI 2.0 §3.2.2, `fmi2EventInfo`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EventUpdate {
    /// Another round of the event iteration is needed.
    pub new_discrete_states_needed: bool,
    /// The model asks the importer to end the simulation.
    pub terminate_simulation: bool,
    /// The continuous states jumped (the importer must re-read them).
    pub values_of_continuous_states_changed: bool,
    /// The nominal values of the states changed.
    pub nominals_of_continuous_states_changed: bool,
}

/// The kinds of unknown a directional-derivative call asks for
/// ([`FmuModel::tangent`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wanted {
    /// Some output.
    pub outputs: bool,
    /// Some state derivative (Model Exchange).
    pub derivatives: bool,
}

/// What a model sees of its instance while it computes: the interface and
/// logging.
pub struct Context<'a> {
    pub(crate) logger: &'a Logger,
    pub(crate) interface: Interface,
}

impl Context<'_> {
    /// The interface the instance runs under.
    pub fn interface(&self) -> Interface {
        self.interface
    }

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

/// A model for both interfaces. `Clone` gives the FMU state snapshots, serde
/// the portable serialization; everything else is computation. The Model
/// Exchange methods have defaults for a model without states or events; the
/// states themselves are declared in the table ([`crate::Var::state`]).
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

    /// Bring every output rate ([`crate::Var::rate`]) up to date with the
    /// current state, inputs and input rates; the layer calls it before
    /// output derivatives are read.
    fn update_output_rates(&mut self, _ctx: &Context, _time: f64) -> Result<(), ModelError> {
        Err("this model has no output derivatives".into())
    }

    /// Directional derivatives (`fmi2GetDirectionalDerivative`,
    /// `fmi3GetDirectionalDerivative`), where the table declares them
    /// ([`ModelTable::with_directional_derivatives`]): `seed` is a copy of
    /// `self` (made at an earlier call, so only these fields are current)
    /// whose continuous states (Model Exchange) and Real inputs hold the
    /// seed of the knowns, written by the table's setters, zero where the
    /// call seeds nothing. Read only those from it; write into it, where
    /// the table's getters read them, the derivative in that direction of
    /// every output and (Model Exchange) every state derivative `wanted`
    /// at `time` and `self`'s states and inputs. `self`'s outputs and derivatives are up to date. Exact
    /// derivatives of the equations, not differences: an importer's Newton
    /// iteration and linearization rely on them.
    /// `wanted` says which kinds of unknown the call asked for: a model may
    /// skip the others (their fields are then not read).
    fn tangent(
        &self,
        _ctx: &Context,
        _time: f64,
        _seed: &mut Self,
        _wanted: Wanted,
    ) -> Result<(), ModelError> {
        Err("this model has no directional derivatives".into())
    }

    /// Model Exchange: bring every derivative variable up to date with the
    /// current time, states and inputs; the layer calls it before a
    /// derivative is read when anything changed since.
    fn update_derivatives(&mut self, _ctx: &Context, _time: f64) {}

    /// Model Exchange: the event indicators z(t, x, u), one per declared
    /// indicator variable ([`crate::Var::event_indicator`]), in table order.
    fn event_indicators(&mut self, _ctx: &Context, _time: f64, _z: &mut [f64]) {}

    /// Model Exchange: the next time event strictly after `time`, if any.
    fn next_time_event(&self, _time: f64) -> Option<f64> {
        None
    }

    /// Model Exchange: the discrete update at an event at `time`
    /// (`fmi2NewDiscreteStates`, also once after initialization).
    fn event_update(&mut self, _ctx: &Context, _time: f64) -> Result<EventUpdate, ModelError> {
        Ok(EventUpdate::default())
    }

    /// FMI 3.0 `fmi3ExitConfigurationMode`: check the structural parameters
    /// just set, together (on error the instance stays in Configuration
    /// Mode).
    fn exit_configuration(&mut self, _ctx: &Context) -> Result<(), ModelError> {
        Ok(())
    }

    /// Check a deserialized state for consistency (e.g. matrix sizes).
    fn check_restored(&self) -> Result<(), ModelError> {
        Ok(())
    }
}
