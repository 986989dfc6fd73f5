//! The one declaration of each FMU variable. From a model's table of
//! [`Var`]s come its `modelDescription.xml` (see `describe`), the value
//! reference dispatch of every get/set call, the start values applied at
//! instantiation and reset, and the generated documentation.

use std::collections::HashMap;

use model_description::{BaseType, Causality, Initial, Variability};

/// How the layer reads and writes a variable of the model `M`.
pub enum Access<M> {
    Real {
        get: fn(&M) -> f64,
        set: Option<fn(&mut M, f64)>,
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
    /// For outputs: the inputs this output depends on directly (names).
    /// `None` means "may depend on every input" (no `dependencies` attribute).
    pub depends_on: Option<&'static [&'static str]>,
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
            access,
        }
    }

    /// A Real variable read by `get`.
    pub fn real(name: &'static str, value_reference: u32, get: fn(&M) -> f64) -> Self {
        Self::with(
            name,
            value_reference,
            Access::Real {
                get,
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
            Access::Integer { start, .. } => start.map(|s| s.to_string()),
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
            } => set(model, *s),
            Access::Integer {
                set: Some(set),
                start: Some(s),
                ..
            } => set(model, *s),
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

    /// The documentation line.
    pub fn describe(mut self, text: &'static str) -> Self {
        self.description = text;
        self
    }

    /// The unit (must be one `describe::unit_definition` knows).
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
    /// are the named ones; `&[]` declares "no direct feedthrough".
    pub fn output(mut self, depends_on: &'static [&'static str]) -> Self {
        self.causality = Causality::Output;
        self.initial = Some(Initial::Calculated);
        self.depends_on = Some(depends_on);
        self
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
    ($t:ty, $variant:ident) => {
        impl<M> Settable<M, $t> for Var<M> {
            fn input(self, set: fn(&mut M, $t), start: $t) -> Self {
                self.settable(Causality::Input, Variability::Continuous)
                    .put(|a| match a {
                        Access::$variant {
                            set: s, start: st, ..
                        } => {
                            *s = Some(set);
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
                        *s = Some(set);
                        *st = Some(start);
                        true
                    }
                    _ => false,
                })
            }
        }
    };
}

settable_impl!(f64, Real);
settable_impl!(i32, Integer);
settable_impl!(bool, Boolean);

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
    pub(crate) guid: String,
    /// A number derived from the GUID that tags this model's instances, so
    /// that a handle of another model (or of another build) is refused.
    pub(crate) tag: u64,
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

    fn new(vrs: impl Iterator<Item = u32> + Clone) -> VrIndex {
        let max = vrs.clone().max().unwrap_or(0);
        if max < Self::DENSE_LIMIT {
            let mut dense = vec![Self::NONE; max as usize + 1];
            for (i, vr) in vrs.enumerate() {
                dense[vr as usize] = i as u32;
            }
            VrIndex::Dense(dense)
        } else {
            let mut sorted: Vec<(u32, u32)> = vrs.enumerate().map(|(i, v)| (v, i as u32)).collect();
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
        for v in &vars {
            if let Some(deps) = v.depends_on {
                for d in deps {
                    let j = *names
                        .get(d)
                        .unwrap_or_else(|| panic!("{} depends on unknown variable {d}", v.name));
                    assert_eq!(
                        vars[j].causality,
                        Causality::Input,
                        "{} depends on {d}, which is not an input",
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
        let by_vr = VrIndex::new(vars.iter().map(|v| v.value_reference));
        let mut table = ModelTable {
            info,
            vars,
            by_vr,
            guid: String::new(),
            tag: 0,
        };
        table.guid = crate::describe::guid_of(&table);
        table.tag = crate::snapshot::fnv1a(table.guid.as_bytes());
        table
    }

    /// The variable with that value reference.
    pub fn by_value_reference(&self, vr: u32) -> Option<&Var<M>> {
        self.by_vr.get(vr).map(|i| &self.vars[i])
    }

    /// The variable with that name.
    pub fn by_name(&self, name: &str) -> Option<&Var<M>> {
        self.vars.iter().find(|v| v.name == name)
    }

    /// The GUID derived from the model description's content.
    pub fn guid(&self) -> &str {
        &self.guid
    }

    /// A model with every start value applied.
    pub fn apply_starts(&self, model: &mut M) {
        for v in &self.vars {
            v.apply_start(model);
        }
    }
}
