//! The one declaration of each FMU variable. From a model's table of
//! [`Var`]s come its `modelDescription.xml` (see `fmi2::xml`, `fmi3::xml`), the value
//! reference dispatch of every get/set call, the start values applied at
//! instantiation and reset, and the generated documentation.
//!
//! Over 700 lines on purpose: one cohesive thing, the table's declarations with
//! the checks and lookups made from them (value-reference dispatch, arrays,
//! states), which all read the same private indices.

use std::collections::HashMap;

use model_description::{BaseType, Causality, Initial, Variability};

/// How the layer reads a Real: a field of the model, or element `i` of an
/// array the model holds (the NN weights: one accessor for all of them).
#[derive(Clone, Copy)]
pub enum RealGet<M> {
    Field(fn(&M) -> f64),
    Element(fn(&M, usize) -> f64, usize),
}

/// How the layer writes a Real (see [`RealGet`]).
#[derive(Clone, Copy)]
pub enum RealSet<M> {
    Field(fn(&mut M, f64)),
    Element(fn(&mut M, usize, f64), usize),
}

impl<M> RealGet<M> {
    #[inline]
    pub fn read(&self, m: &M) -> f64 {
        match *self {
            RealGet::Field(f) => f(m),
            RealGet::Element(f, i) => f(m, i),
        }
    }
}

impl<M> RealSet<M> {
    #[inline]
    pub fn write(&self, m: &mut M, x: f64) {
        match *self {
            RealSet::Field(f) => f(m, x),
            RealSet::Element(f, i) => f(m, i, x),
        }
    }
}

/// How the layer reads and writes a variable of the model `M`.
pub enum Access<M> {
    Real {
        get: RealGet<M>,
        set: Option<RealSet<M>>,
        start: Option<f64>,
    },
    Integer {
        get: fn(&M) -> i32,
        set: Option<fn(&mut M, i32)>,
        start: Option<i32>,
    },
    Boolean {
        get: fn(&M) -> bool,
        set: Option<fn(&mut M, bool)>,
        start: Option<bool>,
    },
    String {
        get: for<'a> fn(&'a M) -> &'a str,
        set: Option<fn(&mut M, &str)>,
        start: Option<&'static str>,
    },
}

/// An enumeration type (FMI 2.0 `<SimpleType><Enumeration>`, FMI 3.0
/// `<EnumerationType>`): named items with their integer values. A variable
/// of this type is read and written as an Integer.
#[derive(Debug)]
pub struct EnumType {
    pub name: &'static str,
    pub description: &'static str,
    /// (name, value, description)
    pub items: &'static [(&'static str, i32, &'static str)],
}

impl EnumType {
    /// The item of a value.
    pub fn item(&self, value: i32) -> Option<&'static str> {
        self.items.iter().find(|i| i.1 == value).map(|i| i.0)
    }
}

/// The name by which a dependency list names the independent variable: an
/// output or derivative that changes with time itself (a trajectory, a
/// profile) lists it. FMI 3.0 declares it (the independent variable's value
/// reference); FMI 2.0 has no such known and leaves it out.
pub const TIME: &str = "time";

/// The FMI 3.0 value reference of the independent variable `time` (no
/// table variable may use it; checked when the description is written).
pub const TIME_VR: u32 = 9_999;

/// One scalar variable: everything FMI 2.0 says about it, plus its accessors.
pub struct Var<M> {
    pub name: &'static str,
    pub value_reference: u32,
    pub description: &'static str,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub unit: Option<&'static str>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// For outputs and state derivatives: the knowns (inputs and
    /// continuous states, by name) this variable depends on directly.
    /// `None` means "may depend on every known" (no `dependencies`
    /// attribute).
    pub depends_on: Option<Vec<&'static str>>,
    /// Real only: the nominal value (scales a state in an importer's error norm).
    pub nominal: Option<f64>,
    /// A continuous state of Model Exchange: how `fmi2SetContinuousStates`
    /// writes it (the variable itself stays unsettable through fmi2SetReal).
    pub state: Option<RealSet<M>>,
    /// This variable is the time derivative of the named continuous state.
    pub derivative_of: Option<&'static str>,
    /// In Model Exchange only the start value is accepted: the description's
    /// fixed number of states depends on it (e.g. `n_hidden`).
    pub fixed_in_model_exchange: bool,
    /// Integer only: the enumeration type the value is an item of.
    pub enumeration: Option<&'static EnumType>,
    /// Integer parameter that sizes an array ([`ArrayVar`]): an FMI 3.0
    /// `UInt64` structural parameter (set in Configuration Mode); in FMI 2.0
    /// a parameter fixed in Model Exchange (see [`Var::structural`]).
    pub structural: bool,
    /// Declared in the FMI 3.0 description only (the FMI 2.0 functions do
    /// not know it).
    pub fmi3_only: bool,
    /// A Model Exchange event indicator (a local continuous Real that the
    /// model also returns from [`crate::FmuModel::event_indicators`], in
    /// table order): FMI 2.0 counts them, FMI 3.0 lists them by value
    /// reference in its ModelStructure.
    pub event_indicator: bool,
    /// A scalar element of the [`ArrayVar`] with this index (FMI 2.0 only:
    /// FMI 3.0 declares the array itself).
    pub element_of: Option<usize>,
    /// A Real output's first time derivative, read after
    /// [`crate::FmuModel::update_output_rates`] (`fmi2GetRealOutputDerivatives`,
    /// `fmi3GetOutputDerivatives`; `maxOutputDerivativeOrder="1"`).
    pub output_rate: Option<fn(&M) -> f64>,
    /// A Real input's first time derivative, written by
    /// `fmi2SetRealInputDerivatives` and reset to zero after every step
    /// (`canInterpolateInputs="true"`).
    pub input_rate: Option<fn(&mut M, f64)>,
    pub access: Access<M>,
}

impl<M> Var<M> {
    fn with(name: &'static str, value_reference: u32, access: Access<M>) -> Self {
        Var {
            name,
            value_reference,
            description: "",
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: None,
            unit: None,
            min: None,
            max: None,
            depends_on: None,
            nominal: None,
            state: None,
            derivative_of: None,
            fixed_in_model_exchange: false,
            enumeration: None,
            structural: false,
            fmi3_only: false,
            event_indicator: false,
            element_of: None,
            output_rate: None,
            input_rate: None,
            access,
        }
    }

    /// A Real variable read by `get`.
    pub fn real(name: &'static str, value_reference: u32, get: fn(&M) -> f64) -> Self {
        Self::with(
            name,
            value_reference,
            Access::Real {
                get: RealGet::Field(get),
                set: None,
                start: None,
            },
        )
    }

    /// A Real variable that is element `i` of an array the model holds.
    pub fn real_element(
        name: &'static str,
        value_reference: u32,
        get: fn(&M, usize) -> f64,
        i: usize,
    ) -> Self {
        Self::with(
            name,
            value_reference,
            Access::Real {
                get: RealGet::Element(get, i),
                set: None,
                start: None,
            },
        )
    }

    /// An Integer variable read by `get` (variability `discrete` unless made a parameter).
    pub fn integer(name: &'static str, value_reference: u32, get: fn(&M) -> i32) -> Self {
        let mut v = Self::with(
            name,
            value_reference,
            Access::Integer {
                get,
                set: None,
                start: None,
            },
        );
        v.variability = Variability::Discrete;
        v
    }

    /// A Boolean variable read by `get`.
    pub fn boolean(name: &'static str, value_reference: u32, get: fn(&M) -> bool) -> Self {
        let mut v = Self::with(
            name,
            value_reference,
            Access::Boolean {
                get,
                set: None,
                start: None,
            },
        );
        v.variability = Variability::Discrete;
        v
    }

    /// A String variable read by `get`.
    pub fn string(
        name: &'static str,
        value_reference: u32,
        get: for<'a> fn(&'a M) -> &'a str,
    ) -> Self {
        let mut v = Self::with(
            name,
            value_reference,
            Access::String {
                get,
                set: None,
                start: None,
            },
        );
        v.variability = Variability::Discrete;
        v
    }

    /// The base type of the variable.
    pub fn base_type(&self) -> BaseType {
        match self.access {
            Access::Real { .. } => BaseType::Real,
            Access::Integer { .. } => BaseType::Integer,
            Access::Boolean { .. } => BaseType::Boolean,
            Access::String { .. } => BaseType::String,
        }
    }

    /// Whether the importer may set this variable at all.
    pub fn is_settable(&self) -> bool {
        match &self.access {
            Access::Real { set, .. } => set.is_some(),
            Access::Integer { set, .. } => set.is_some(),
            Access::Boolean { set, .. } => set.is_some(),
            Access::String { set, .. } => set.is_some(),
        }
    }

    /// Human-readable start value, for the documentation.
    pub fn start_text(&self) -> Option<String> {
        match &self.access {
            Access::Real { start, .. } => start.map(|s| s.to_string()),
            Access::Integer { start, .. } => start.map(|s| match self.enumeration {
                Some(e) => format!("{s} ({})", e.item(s).unwrap_or("?")),
                None => s.to_string(),
            }),
            Access::Boolean { start, .. } => start.map(|s| s.to_string()),
            Access::String { start, .. } => start.map(|s| format!("{s:?}")),
        }
    }

    /// Set the start value (through the setter) on a fresh model.
    pub(crate) fn apply_start(&self, model: &mut M) {
        match &self.access {
            Access::Real {
                set: Some(set),
                start: Some(s),
                ..
            } => set.write(model, *s),
            // An integer that already reads as its start (one derived from
            // another, like the controller's n_sigma from n_hidden) is not
            // set: a set would count as the importer's own choice.
            Access::Integer {
                set: Some(set),
                start: Some(s),
                get,
            } if get(model) != *s => set(model, *s),
            Access::Boolean {
                set: Some(set),
                start: Some(s),
                ..
            } => set(model, *s),
            Access::String {
                set: Some(set),
                start: Some(s),
                ..
            } => set(model, s),
            _ => {}
        }
    }

    /// A Model Exchange event indicator (see [`Var::event_indicator`]'s
    /// field): a local continuous Real whose dependencies are `depends_on`.
    pub fn event_indicator(mut self, depends_on: &[&'static str]) -> Self {
        assert!(
            matches!(self.access, Access::Real { .. }) && self.causality == Causality::Local,
            "{}: an event indicator is a local Real",
            self.name
        );
        self.event_indicator = true;
        self.depends_on = Some(depends_on.to_vec());
        self
    }

    /// The documentation line.
    pub fn describe(mut self, text: &'static str) -> Self {
        self.description = text;
        self
    }

    /// The unit (must be one `description_common::base_unit` knows).
    pub fn unit(mut self, unit: &'static str) -> Self {
        self.unit = Some(unit);
        self
    }

    /// Inclusive lower bound; a set below it is refused.
    pub fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }

    /// Inclusive upper bound; a set above it is refused.
    pub fn max(mut self, max: f64) -> Self {
        self.max = Some(max);
        self
    }

    /// An output (initial `calculated`) whose direct dependencies on inputs
    /// and continuous states are the named ones ([`TIME`] among them when it
    /// changes with time itself); `&[]` declares "depends on
    /// no known" (no direct feedthrough, and not on the states either).
    pub fn output(mut self, depends_on: &[&'static str]) -> Self {
        self.causality = Causality::Output;
        self.initial = Some(Initial::Calculated);
        self.depends_on = Some(depends_on.to_vec());
        self
    }

    /// An output that may depend on every input and state (no
    /// `dependencies` attribute).
    pub fn output_of_all(mut self) -> Self {
        self.causality = Causality::Output;
        self.initial = Some(Initial::Calculated);
        self.depends_on = None;
        self
    }

    /// Replace the declared direct dependencies (names of inputs and states).
    pub fn depends_on(mut self, names: Vec<&'static str>) -> Self {
        self.depends_on = Some(names);
        self
    }

    /// A continuous state (Model Exchange), written by
    /// `fmi2SetContinuousStates` through `set`. Its initial value is
    /// calculated from the parameters unless the variable says otherwise.
    pub fn state(mut self, set: fn(&mut M, f64)) -> Self {
        self.state = Some(RealSet::Field(set));
        self.initial.get_or_insert(Initial::Calculated);
        self
    }

    /// A continuous state that is element `i` of an array (see [`Var::real_element`]).
    pub fn state_element(mut self, set: fn(&mut M, usize, f64), i: usize) -> Self {
        self.state = Some(RealSet::Element(set, i));
        self.initial.get_or_insert(Initial::Calculated);
        self
    }

    /// The time derivative of the continuous state `state` (by name).
    pub fn derivative_of(mut self, state: &'static str) -> Self {
        self.derivative_of = Some(state);
        self.initial.get_or_insert(Initial::Calculated);
        self
    }

    /// The nominal value of a Real.
    pub fn nominal(mut self, nominal: f64) -> Self {
        self.nominal = Some(nominal);
        self
    }

    /// An Integer whose values are the items of `ty` (min and max from them).
    /// FMI 2.0 declares it an Integer (libcosim ignores FMI 2.0 Enumeration
    /// variables altogether, libcosim#246, which would silently drop a
    /// scenario's `law`); the items appear in its description and on the
    /// documentation page.
    pub fn enumeration(mut self, ty: &'static EnumType) -> Self {
        assert!(
            matches!(self.access, Access::Integer { .. }),
            "{}: only an Integer can be an enumeration",
            self.name
        );
        self.enumeration = Some(ty);
        let values = ty.items.iter().map(|i| f64::from(i.1));
        self.min = values.clone().reduce(f64::min);
        self.max = values.reduce(f64::max);
        self
    }

    /// A Real output with a first time derivative, read by `rate` (see
    /// [`Var::output_rate`]).
    pub fn rate(mut self, rate: fn(&M) -> f64) -> Self {
        assert!(
            matches!(self.access, Access::Real { .. }) && self.causality == Causality::Output,
            "{}: only a Real output has an output derivative",
            self.name
        );
        self.output_rate = Some(rate);
        self
    }

    /// A Real input that the model interpolates over a step with the time
    /// derivative `rate` writes (see [`Var::input_rate`]).
    pub fn interpolated(mut self, rate: fn(&mut M, f64)) -> Self {
        assert!(
            matches!(self.access, Access::Real { .. }) && self.causality == Causality::Input,
            "{}: only a Real input is interpolated",
            self.name
        );
        self.input_rate = Some(rate);
        self
    }

    /// Only the start value may be set in Model Exchange (see the field).
    pub fn fixed_in_model_exchange(mut self) -> Self {
        self.fixed_in_model_exchange = true;
        self
    }

    /// A structural parameter: an Integer parameter that sizes an
    /// [`ArrayVar`]. FMI 3.0 declares it a `UInt64` with causality
    /// `structuralParameter`, settable only in Configuration Mode, so the
    /// number of continuous states follows it in Model Exchange too; FMI 2.0
    /// declares a fixed number of states, so there it is an ordinary
    /// parameter that Model Exchange keeps at its start value.
    pub fn structural(mut self) -> Self {
        assert!(
            matches!(self.access, Access::Integer { set: Some(_), .. })
                && self.causality == Causality::Parameter
                && self.enumeration.is_none(),
            "{}: only an Integer parameter can be structural",
            self.name
        );
        assert!(
            self.min.is_some_and(|m| m >= 0.0),
            "{}: a structural parameter (an FMI 3.0 UInt64) needs min >= 0",
            self.name
        );
        self.structural = true;
        self.fixed_in_model_exchange = true;
        self
    }

    /// Only in the FMI 3.0 description (e.g. a second array size FMI 2.0
    /// has no use for).
    pub fn fmi3_only(mut self) -> Self {
        self.fmi3_only = true;
        self
    }

    /// Whether `fmi2GetReal` of this variable needs the derivatives computed.
    pub fn is_derivative(&self) -> bool {
        self.derivative_of.is_some()
    }

    fn settable(mut self, causality: Causality, variability: Variability) -> Self {
        self.causality = causality;
        if !matches!(self.access, Access::Real { .. }) && variability == Variability::Continuous {
            self.variability = Variability::Discrete;
        } else {
            self.variability = variability;
        }
        self
    }
}

/// Typed constructors for settable variables, one per base type, so that the
/// setter's and start value's types follow from the getter's.
pub trait Settable<M, T> {
    /// An input with the given setter and start value.
    fn input(self, set: fn(&mut M, T), start: T) -> Self;
    /// A fixed parameter (settable before `fmi2ExitInitializationMode`).
    fn parameter(self, set: fn(&mut M, T), start: T) -> Self;
}

macro_rules! settable_impl {
    ($t:ty, $variant:ident, $wrap:expr) => {
        impl<M> Settable<M, $t> for Var<M> {
            fn input(self, set: fn(&mut M, $t), start: $t) -> Self {
                self.settable(Causality::Input, Variability::Continuous)
                    .put(|a| match a {
                        Access::$variant {
                            set: s, start: st, ..
                        } => {
                            *s = Some($wrap(set));
                            *st = Some(start);
                            true
                        }
                        _ => false,
                    })
            }
            fn parameter(self, set: fn(&mut M, $t), start: $t) -> Self {
                let mut v = self.settable(Causality::Parameter, Variability::Fixed);
                v.initial = Some(Initial::Exact);
                v.put(|a| match a {
                    Access::$variant {
                        set: s, start: st, ..
                    } => {
                        *s = Some($wrap(set));
                        *st = Some(start);
                        true
                    }
                    _ => false,
                })
            }
        }
    };
}

settable_impl!(f64, Real, RealSet::Field);
settable_impl!(i32, Integer, std::convert::identity);
settable_impl!(bool, Boolean, std::convert::identity);

impl<M> Var<M> {
    fn put(mut self, f: impl FnOnce(&mut Access<M>) -> bool) -> Self {
        assert!(
            f(&mut self.access),
            "variable {}: setter type does not match the getter's",
            self.name
        );
        self
    }

    /// A fixed String parameter.
    pub fn string_parameter(self, set: fn(&mut M, &str), start: &'static str) -> Self {
        let mut v = self.settable(Causality::Parameter, Variability::Fixed);
        v.initial = Some(Initial::Exact);
        v.put(|a| match a {
            Access::String {
                set: s, start: st, ..
            } => {
                *s = Some(set);
                *st = Some(start);
                true
            }
            _ => false,
        })
    }

    /// Make a parameter tunable (settable between steps too).
    pub fn tunable(mut self) -> Self {
        assert_eq!(
            self.causality,
            Causality::Parameter,
            "{}: only parameters are tunable",
            self.name
        );
        self.variability = Variability::Tunable;
        self
    }
}

/// The size of one dimension of an [`ArrayVar`]: fixed, or the value of a
/// structural parameter (by name).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    Fixed(usize),
    Of(&'static str),
}

/// A matrix of continuous states with its derivative matrix (FMI 3.0 §2.4.7.5
/// arrays): declared once, FMI 3.0 describes it as two `<Float64>` arrays
/// whose `<Dimension>`s refer to the structural parameters, FMI 2.0 as
/// scalar elements `name[r,c]` and `der(name[r,c])` for the start values of
/// those parameters (1-based indices, row by row). The state vector holds
/// the elements row by row.
pub struct ArrayVar<M> {
    /// E.g. `W_hat`.
    pub name: &'static str,
    /// FMI 3.0 value reference of the state array (`der(name)` has this + 1).
    pub value_reference: u32,
    pub description: &'static str,
    pub derivative_description: &'static str,
    /// Rows, columns.
    pub dims: [Dim; 2],
    /// FMI 2.0 value reference of element (0, 0); element (i, j) has
    /// `fmi2_base + i·cols + j`, its derivative `fmi2_derivative_offset` more.
    pub fmi2_base: u32,
    pub fmi2_derivative_offset: u32,
    /// Said of every FMI 2.0 element, after its position.
    pub element_note: &'static str,
    /// The model's key of element (i, j), stable across sizes.
    pub key: fn(usize, usize) -> usize,
    pub get: fn(&M, usize) -> f64,
    pub set: fn(&mut M, usize, f64),
    pub rate: fn(&M, usize) -> f64,
    pub nominal: f64,
}

impl<M> ArrayVar<M> {
    /// The FMI 2.0 scalar elements (states and derivatives) for a
    /// `rows` × `cols` matrix.
    fn fmi2_elements(&self, k: usize, rows: usize, cols: usize) -> Vec<Var<M>> {
        let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
        let mut vars = Vec::with_capacity(2 * rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                let vr = self.fmi2_base + (i * cols + j) as u32;
                let at = (self.key)(i, j);
                let (r, c) = (i + 1, j + 1);
                let name = leak(format!("{}[{r},{c}]", self.name));
                let mut state = Var::real_element(name, vr, self.get, at)
                    .state_element(self.set, at)
                    .nominal(self.nominal)
                    .describe(leak(format!(
                        "{}, element [{r},{c}]{}",
                        self.description, self.element_note
                    )));
                state.element_of = Some(k);
                let mut der = Var::real_element(
                    leak(format!("der({name})")),
                    vr + self.fmi2_derivative_offset,
                    self.rate,
                    at,
                )
                .derivative_of(name)
                .describe(leak(format!(
                    "{}, element [{r},{c}]",
                    self.derivative_description
                )));
                der.element_of = Some(k);
                vars.push(state);
                vars.push(der);
            }
        }
        vars
    }
}

/// A dimension with its structural parameter resolved to a table index.
#[derive(Debug, Clone, Copy)]
pub(crate) enum DimIndex {
    Fixed(usize),
    Var(usize),
}

/// A part of the Model Exchange state vector.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Segment {
    /// (index of the state variable, index of its derivative).
    Scalar(usize, usize),
    /// An [`ArrayVar`], by index, row by row.
    Array(usize),
}

/// Static facts about a model that are not per variable.
pub struct ModelInfo {
    pub model_name: &'static str,
    pub model_identifier: &'static str,
    pub description: &'static str,
    pub author: &'static str,
    pub version: &'static str,
    pub start_time: f64,
    pub stop_time: f64,
    pub step_size: f64,
}

/// The variable table of a model, with the value-reference index.
pub struct ModelTable<M> {
    pub info: ModelInfo,
    pub vars: Vec<Var<M>>,
    /// Value reference → index into `vars`, resolved by position (no
    /// hashing on the get/set path that every master's step loop calls).
    by_vr: VrIndex,
    /// The same for the variables each FMI version's description declares
    /// (FMI 2.0: no FMI 3.0-only variables; FMI 3.0: no FMI 2.0 array
    /// elements), so an instance resolves a value reference in one look-up.
    by_vr_fmi2: VrIndex,
    by_vr_fmi3: VrIndex,
    /// The GUID, made on first use (see `identity`, which fills it).
    pub(crate) guid: std::sync::OnceLock<String>,
    /// A number derived from the GUID that tags this model's instances, so
    /// that a handle of another model (or of another build) is refused.
    pub(crate) tag: std::sync::OnceLock<u64>,
    /// The continuous states of Model Exchange, in the order of the state
    /// vector: (index of the state variable, index of its derivative).
    pub(crate) states: Vec<(usize, usize)>,
    /// The state and derivative arrays (FMI 3.0 arrays, FMI 2.0 elements).
    pub arrays: Vec<ArrayVar<M>>,
    /// Their dimensions, resolved.
    pub(crate) array_dims: Vec<[DimIndex; 2]>,
    /// The state vector at run time: scalar states, then the arrays (for
    /// FMI 2.0 the same order as `states`).
    pub(crate) segments: Vec<Segment>,
    /// The number of event indicators (`numberOfEventIndicators`).
    pub(crate) event_indicators: usize,
    /// The interpolated inputs' rate setters (reset after every step).
    pub(crate) input_rates: Vec<fn(&mut M, f64)>,
    /// The FMI 3.0 instantiation token, made once (it hashes the whole
    /// FMI 3.0 description; every fmi3Instantiate* compares with it).
    pub(crate) token3: std::sync::OnceLock<String>,
    /// The model computes directional derivatives (`FmuModel::tangent`):
    /// both descriptions declare them and the functions give them.
    pub directional_derivatives: bool,
}

/// Value reference → variable index: a dense array when the value
/// references are small numbers (ours are 0…n), else a sorted list.
enum VrIndex {
    Dense(Vec<u32>),
    Sorted(Vec<(u32, u32)>),
}

impl VrIndex {
    const NONE: u32 = u32::MAX;
    /// Dense up to this many slots (value references are 32-bit numbers an
    /// exporter chooses; ours are dense from 0).
    const DENSE_LIMIT: u32 = 1 << 16;

    /// From each variable's value reference, `None` for a variable left out.
    fn new(vrs: impl Iterator<Item = Option<u32>> + Clone) -> VrIndex {
        let max = vrs.clone().flatten().max().unwrap_or(0);
        if max < Self::DENSE_LIMIT {
            let mut dense = vec![Self::NONE; max as usize + 1];
            for (i, vr) in vrs.enumerate() {
                if let Some(vr) = vr {
                    dense[vr as usize] = i as u32;
                }
            }
            VrIndex::Dense(dense)
        } else {
            let mut sorted: Vec<(u32, u32)> = vrs
                .enumerate()
                .filter_map(|(i, v)| v.map(|v| (v, i as u32)))
                .collect();
            sorted.sort_unstable();
            VrIndex::Sorted(sorted)
        }
    }

    #[inline]
    fn get(&self, vr: u32) -> Option<usize> {
        match self {
            VrIndex::Dense(d) => d
                .get(vr as usize)
                .filter(|&&i| i != Self::NONE)
                .map(|&i| i as usize),
            VrIndex::Sorted(s) => s
                .binary_search_by_key(&vr, |&(v, _)| v)
                .ok()
                .map(|k| s[k].1 as usize),
        }
    }
}

impl<M> ModelTable<M> {
    /// Check the declaration (unique names and value references, known
    /// dependency names that are inputs, start values for everything
    /// settable, start inside [min, max]) and index it. A bad table is a bug
    /// in the model crate, caught by its unit tests, hence the panic.
    pub fn new(info: ModelInfo, vars: Vec<Var<M>>) -> Self {
        Self::with_arrays(info, vars, Vec::new())
    }

    /// A table with state arrays: their FMI 2.0 elements are appended to
    /// `vars` (see [`ArrayVar`]).
    pub fn with_arrays(info: ModelInfo, mut vars: Vec<Var<M>>, arrays: Vec<ArrayVar<M>>) -> Self {
        let resolve = |vars: &[Var<M>], d: Dim| match d {
            Dim::Fixed(n) => DimIndex::Fixed(n),
            Dim::Of(name) => {
                let i = vars
                    .iter()
                    .position(|v| v.name == name)
                    .unwrap_or_else(|| panic!("array dimension of unknown variable {name}"));
                assert!(
                    vars[i].structural,
                    "{name} sizes an array: declare it structural"
                );
                DimIndex::Var(i)
            }
        };
        let array_dims: Vec<[DimIndex; 2]> = arrays
            .iter()
            .map(|a| [resolve(&vars, a.dims[0]), resolve(&vars, a.dims[1])])
            .collect();
        for (k, a) in arrays.iter().enumerate() {
            let start = |d: DimIndex| match d {
                DimIndex::Fixed(n) => n,
                DimIndex::Var(i) => match vars[i].access {
                    Access::Integer { start: Some(s), .. } => s as usize,
                    _ => unreachable!("structural parameters are Integers with a start"),
                },
            };
            let (rows, cols) = (start(array_dims[k][0]), start(array_dims[k][1]));
            vars.extend(a.fmi2_elements(k, rows, cols));
        }
        let mut vrs = std::collections::HashSet::new();
        let mut names = HashMap::new();
        for (i, v) in vars.iter().enumerate() {
            assert!(
                vrs.insert(v.value_reference),
                "duplicate value reference {} ({})",
                v.value_reference,
                v.name
            );
            assert!(
                names.insert(v.name, i).is_none(),
                "duplicate variable name {}",
                v.name
            );
            assert!(
                !v.description.is_empty(),
                "variable {} has no description",
                v.name
            );
        }
        // canInterpolateInputs and maxOutputDerivativeOrder speak of every
        // Real input and output: a model gives rates to all or to none.
        let reals = |c: Causality| {
            vars.iter()
                .filter(move |v| v.causality == c && matches!(v.access, Access::Real { .. }))
        };
        let rated = reals(Causality::Input)
            .filter(|v| v.input_rate.is_some())
            .count();
        assert!(
            rated == 0 || rated == reals(Causality::Input).count(),
            "either every Real input is interpolated or none"
        );
        let rated = reals(Causality::Output)
            .filter(|v| v.output_rate.is_some())
            .count();
        assert!(
            rated == 0 || rated == reals(Causality::Output).count(),
            "either every Real output has a rate or none"
        );
        // The state vector: state variables in table order, each with the
        // one variable declared as its derivative.
        let mut states = Vec::new();
        for (i, v) in vars.iter().enumerate() {
            if v.state.is_some() {
                assert!(
                    matches!(v.access, Access::Real { .. })
                        && v.variability == Variability::Continuous,
                    "state {} must be a continuous Real",
                    v.name
                );
                let ders: Vec<usize> = vars
                    .iter()
                    .enumerate()
                    .filter(|(_, d)| d.derivative_of == Some(v.name))
                    .map(|(j, _)| j)
                    .collect();
                assert_eq!(
                    ders.len(),
                    1,
                    "state {} needs exactly one derivative",
                    v.name
                );
                states.push((i, ders[0]));
            }
        }
        // An output that is a continuous state depends on itself (the
        // state is its known): derived here, not declared by every model.
        for v in &mut vars {
            if v.state.is_some() && v.causality == Causality::Output {
                if let Some(deps) = &mut v.depends_on {
                    if !deps.contains(&v.name) {
                        deps.insert(0, v.name);
                    }
                }
            }
        }
        for v in &vars {
            if let Some(s) = v.derivative_of {
                let j = *names
                    .get(s)
                    .unwrap_or_else(|| panic!("{} is the derivative of unknown {s}", v.name));
                assert!(vars[j].state.is_some(), "{}: {s} is not a state", v.name);
            }
            if let Some(deps) = &v.depends_on {
                for d in deps {
                    if arrays.iter().any(|a| a.name == *d) || *d == TIME {
                        continue; // a state array (all its elements), or time
                    }
                    let j = *names
                        .get(d)
                        .unwrap_or_else(|| panic!("{} depends on unknown variable {d}", v.name));
                    assert!(
                        vars[j].causality == Causality::Input || vars[j].state.is_some(),
                        "{} depends on {d}, which is neither an input nor a state",
                        v.name
                    );
                }
            }
            if matches!(v.causality, Causality::Input | Causality::Parameter) {
                assert!(v.start_text().is_some(), "{} needs a start value", v.name);
            }
            if let Access::Real { start: Some(s), .. } = v.access {
                assert!(v.min.is_none_or(|m| s >= m), "{}: start below min", v.name);
                assert!(v.max.is_none_or(|m| s <= m), "{}: start above max", v.name);
            }
            if let Access::Integer { start: Some(s), .. } = v.access {
                assert!(
                    v.min.is_none_or(|m| f64::from(s) >= m),
                    "{}: start below min",
                    v.name
                );
                assert!(
                    v.max.is_none_or(|m| f64::from(s) <= m),
                    "{}: start above max",
                    v.name
                );
            }
        }
        let mut segments: Vec<Segment> = states
            .iter()
            .filter(|&&(s, _)| vars[s].element_of.is_none())
            .map(|&(s, d)| Segment::Scalar(s, d))
            .collect();
        segments.extend((0..arrays.len()).map(Segment::Array));
        for a in &arrays {
            assert!(
                vars.iter().all(|v| v.value_reference != a.value_reference
                    && v.value_reference != a.value_reference + 1),
                "array {}: value reference {} or {} is taken",
                a.name,
                a.value_reference,
                a.value_reference + 1
            );
        }
        let by_vr = VrIndex::new(vars.iter().map(|v| Some(v.value_reference)));
        let by_vr_fmi2 = VrIndex::new(
            vars.iter()
                .map(|v| (!v.fmi3_only).then_some(v.value_reference)),
        );
        let by_vr_fmi3 = VrIndex::new(
            vars.iter()
                .map(|v| v.element_of.is_none().then_some(v.value_reference)),
        );
        let mut table = ModelTable {
            info,
            vars,
            by_vr,
            by_vr_fmi2,
            by_vr_fmi3,
            guid: std::sync::OnceLock::new(),
            tag: std::sync::OnceLock::new(),
            states,
            arrays,
            array_dims,
            segments,
            event_indicators: 0,
            input_rates: Vec::new(),
            token3: std::sync::OnceLock::new(),
            directional_derivatives: false,
        };
        table.input_rates = table.vars.iter().filter_map(|v| v.input_rate).collect();
        table.event_indicators = table.vars.iter().filter(|v| v.event_indicator).count();
        table
    }

    /// Declare that the model computes directional derivatives
    /// (`FmuModel::tangent`), for every output and state derivative with
    /// respect to the inputs and states it depends on.
    pub fn with_directional_derivatives(mut self) -> Self {
        self.directional_derivatives = true;
        self
    }

    /// The number of continuous states.
    pub fn state_count(&self) -> usize {
        self.states.len()
    }

    /// Whether variable `i` is an InitialUnknown (FMI 2.0 §2.2.8, FMI 3.0
    /// §2.4.8): a calculated parameter, or an output, state or derivative
    /// with initial approx/calculated. Its dependencies on parameters are not
    /// declared (it may depend on all knowns).
    pub(crate) fn is_initial_unknown(&self, i: usize) -> bool {
        let v = &self.vars[i];
        let in_state_vector = self.states.iter().any(|&(s, d)| s == i || d == i);
        v.causality == Causality::CalculatedParameter
            || ((v.causality == Causality::Output || in_state_vector)
                && matches!(v.initial, Some(Initial::Approx | Initial::Calculated)))
    }

    /// The FMI 2.0 derivative element of array `k`: its declaration (the
    /// dependencies) is the FMI 3.0 derivative array's.
    pub(crate) fn array_derivative_element(&self, k: usize) -> &Var<M> {
        self.vars
            .iter()
            .find(|v| v.element_of == Some(k) && v.is_derivative())
            .expect("an array has elements")
    }

    /// `canInterpolateInputs` (FMI 2.0 §4.3.1): the Real inputs take first
    /// time derivatives ([`Var::interpolated`]).
    pub fn interpolates_inputs(&self) -> bool {
        !self.input_rates.is_empty()
    }

    /// `maxOutputDerivativeOrder`: 1 when the Real outputs have rates
    /// ([`Var::rate`]), else 0.
    pub fn output_derivative_order(&self) -> u32 {
        u32::from(self.vars.iter().any(|v| v.output_rate.is_some()))
    }

    /// Whether the model has structural parameters (FMI 3.0 Configuration Mode).
    pub fn has_structural(&self) -> bool {
        self.vars.iter().any(|v| v.structural)
    }

    /// The FMI 2.0 knowns a dependency name stands for: the variable, or
    /// every state element of the named array.
    pub(crate) fn known_indices(&self, name: &str) -> Vec<usize> {
        if name == TIME {
            // FMI 2.0 lists no independent variable: time is implicit.
            return vec![];
        }
        match self.arrays.iter().position(|a| a.name == name) {
            Some(k) => (0..self.vars.len())
                .filter(|&i| self.vars[i].element_of == Some(k) && self.vars[i].state.is_some())
                .collect(),
            None => vec![self.index_of(name).expect("checked in ModelTable")],
        }
    }

    /// The FMI 3.0 value reference a dependency name stands for: the
    /// variable's, or its array's.
    pub fn known_vr3(&self, name: &str) -> u32 {
        if name == TIME {
            return TIME_VR;
        }
        if let Some(a) = self.arrays.iter().find(|a| a.name == name) {
            return a.value_reference;
        }
        let v = self.by_name(name).expect("checked in ModelTable");
        match v.element_of {
            Some(k) => self.arrays[k].value_reference,
            None => v.value_reference,
        }
    }

    /// The array an FMI 3.0 value reference names: (index, derivative?).
    pub fn array_by_vr3(&self, vr: u32) -> Option<(usize, bool)> {
        self.arrays.iter().enumerate().find_map(|(k, a)| {
            (vr == a.value_reference)
                .then_some((k, false))
                .or((vr == a.value_reference + 1).then_some((k, true)))
        })
    }

    /// The current (rows, columns) of array `k` in `model`.
    pub(crate) fn array_shape(&self, k: usize, model: &M) -> (usize, usize) {
        let size = |d: DimIndex| match d {
            DimIndex::Fixed(n) => n,
            DimIndex::Var(i) => match self.vars[i].access {
                Access::Integer { get, .. } => usize::try_from(get(model)).unwrap_or(0),
                _ => unreachable!("structural parameters are Integers"),
            },
        };
        (size(self.array_dims[k][0]), size(self.array_dims[k][1]))
    }

    /// The number of continuous states of `model` as sized now (equal to
    /// [`ModelTable::state_count`] while the structural parameters keep
    /// their start values, as FMI 2.0 Model Exchange requires).
    pub fn runtime_state_count(&self, model: &M) -> usize {
        self.segments
            .iter()
            .map(|s| match *s {
                Segment::Scalar(..) => 1,
                Segment::Array(k) => {
                    let (r, c) = self.array_shape(k, model);
                    r * c
                }
            })
            .sum()
    }

    /// The number of event indicators.
    pub fn event_indicator_count(&self) -> usize {
        self.event_indicators
    }

    /// (state variable, derivative variable) in state-vector order.
    pub fn state_pairs(&self) -> impl Iterator<Item = (&Var<M>, &Var<M>)> {
        self.states
            .iter()
            .map(|&(s, d)| (&self.vars[s], &self.vars[d]))
    }

    /// The position of the named variable in the table.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.vars.iter().position(|v| v.name == name)
    }

    /// The variable with that value reference.
    pub fn by_value_reference(&self, vr: u32) -> Option<&Var<M>> {
        self.by_vr.get(vr).map(|i| &self.vars[i])
    }

    /// The variable with that value reference in the FMI 2.0 or the FMI 3.0
    /// description.
    #[inline]
    pub fn in_version(&self, vr: u32, fmi3: bool) -> Option<&Var<M>> {
        let index = if fmi3 {
            &self.by_vr_fmi3
        } else {
            &self.by_vr_fmi2
        };
        index.get(vr).map(|i| &self.vars[i])
    }

    /// The variable with that name.
    pub fn by_name(&self, name: &str) -> Option<&Var<M>> {
        self.vars.iter().find(|v| v.name == name)
    }

    /// A model with every start value applied.
    pub fn apply_starts(&self, model: &mut M) {
        for v in &self.vars {
            v.apply_start(model);
        }
    }
}
