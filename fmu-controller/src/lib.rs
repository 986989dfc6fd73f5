//! `wmr_controller`: the tracking controller of docs/model.md §5–9 behind the
//! shared FMI 2.0 boundary (Co-Simulation and Model Exchange). Law 0 is the
//! NN adaptive law whose weights are continuous states — integrated inside
//! `fmi2DoStep` in Co-Simulation, by the importer in Model Exchange
//! (docs/model.md §12); law 1 the feedback-linearization baseline. The math
//! lives in `wmr-model`.

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

mod variables;

use fmi_export::{Context, EventUpdate, FmuModel, Interface, ModelError, ModelTable, Wanted};
use serde::{Deserialize, Serialize};
use wmr_model::controller::{
    Circle, Controller, ControllerConfig, Evaluation, Gains, Law, Line, Measurement, Target,
    Trajectory, Weights,
};
use wmr_model::nalgebra::{DMatrix, Vector2};
use wmr_model::params::RobotParams;

/// The `n_hidden` whose weights the FMI 2.0 description declares as Model
/// Exchange states (its start value; fixed in Model Exchange).
pub const ME_N_HIDDEN: usize = 10;

/// V̂ elements are addressed as row · V_STRIDE + column, so that a declared
/// element keeps its meaning for any `n_hidden` (Ŵ has two columns: 2i + j).
pub const V_STRIDE: usize = 1 << 16;

/// The controller FMU's complete state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ControllerFmu {
    /// 0 = NN adaptive, 1 = feedback linearization.
    law: i32,
    /// 0 = line, 1 = circle, 2 = external.
    trajectory: i32,
    gains: Gains,
    robot: RobotParams,
    line: Line,
    circle: Circle,
    m_hat_scale: f64,
    zeta1_min: f64,
    tau_max: f64,
    n_hidden: i32,
    /// `n_sigma` as set in FMI 3.0 Configuration Mode since `n_hidden`
    /// was last set (`None`: it follows n_hidden + 1).
    #[serde(default)]
    n_sigma_set: Option<i32>,
    w_init_min: f64,
    w_init_max: f64,
    seed: i32,
    /// Largest RK4 substep of the weight integration [s].
    ctrl_substep: f64,
    measurement: Measurement,
    /// The `*_D_in` inputs (used in external-trajectory mode).
    external: Target,
    /// The inputs' time derivatives for the next step (docs/model.md §13;
    /// set by fmi2SetRealInputDerivatives, zero after every step).
    #[serde(default)]
    measurement_rate: Measurement,
    #[serde(default)]
    external_rate: Target,
    /// The outputs' time derivatives, as of the last read of them.
    #[serde(default)]
    out_rate: OutRate,
    /// Built when initialization ends.
    controller: Option<Controller>,
    weights: Option<Weights>,
    /// Model Exchange: d(Ŵ, V̂)/dt at the current time, states and inputs
    /// (kept, so that each solver stage rewrites it in place).
    rates: Option<Weights>,
    /// The forward pass of the weight derivative: scratch, not state.
    #[serde(skip)]
    rate_fwd: wmr_model::controller::nn::Forward,
    out: Out,
    /// The ζ1-guard warning is logged once per instance.
    warned_clamp: bool,
    /// Model Exchange: `h_clamped` as of the last event (a discrete
    /// variable changes only at events, docs/model.md §12); `None` in
    /// Co-Simulation, where it is the guard's state of the moment.
    #[serde(default)]
    clamped_at_event: Option<bool>,
    /// Set only in a directional derivative's seed: the norms' derivatives
    /// ⟨A, δA⟩/‖A‖, which the `W_norm`, `V_norm` outputs then read (they
    /// are computed when read, and a seed's weights are the seeds).
    #[serde(skip)]
    norm_tangents: Option<[f64; 2]>,
}

/// The Real outputs of docs/model.md §10 the laws compute: their values
/// in [`Out`], their time derivatives in [`OutRate`] (§13).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
struct Reals {
    tau: [f64; 2],
    target: [f64; 2],
    e: [f64; 2],
    phi: [f64; 2],
    pos_error: f64,
    /// The weights shown as outputs (W_1_1 … V_5_1).
    w: [f64; 4],
    v: [f64; 4],
}

impl Reals {
    #[allow(clippy::too_many_arguments)]
    fn new(
        tau: &Vector2<f64>,
        target: &Vector2<f64>,
        e: &Vector2<f64>,
        phi: &Vector2<f64>,
        pos_error: f64,
        w: &DMatrix<f64>,
        v: &DMatrix<f64>,
    ) -> Reals {
        Reals {
            tau: [tau[0], tau[1]],
            target: [target[0], target[1]],
            e: [e[0], e[1]],
            phi: [phi[0], phi[1]],
            pos_error,
            w: [w[(0, 0)], w[(1, 0)], w[(0, 1)], w[(1, 1)]],
            v: [v[(0, 0)], v[(1, 0)], v[(3, 0)], v[(4, 0)]],
        }
    }
}

/// The time derivatives of the outputs (docs/model.md §13).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
struct OutRate {
    reals: Reals,
    w_norm: f64,
    v_norm: f64,
}

/// Outputs computed from the inputs just set and the current weights.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
struct Out {
    reals: Reals,
    h_clamped: bool,
    /// ζ1 (docs/model.md §6), watched by the guard's event indicators.
    zeta1: f64,
}

impl fmu_common::HasRobot for ControllerFmu {
    fn robot(&self) -> &RobotParams {
        &self.robot
    }
    fn robot_mut(&mut self) -> &mut RobotParams {
        &mut self.robot
    }
}

impl ControllerFmu {
    /// ‖Ŵ‖ or ‖V̂‖ of the current weights, computed when read (the
    /// outputs W_norm and V_norm: 72 squares a master that does not read
    /// them need not pay for at every step).
    fn weight_norm(&self, v: bool) -> f64 {
        if let Some(n) = self.norm_tangents {
            return n[usize::from(v)];
        }
        self.weights
            .as_ref()
            .map_or(0.0, |w| if v { w.v.norm() } else { w.w.norm() })
    }

    fn config(&self) -> Result<ControllerConfig, ModelError> {
        let law = match self.law {
            0 => Law::NeuralNetwork,
            1 => Law::FeedbackLinearization,
            other => return Err(format!("law = {other}; 0 (NN) or 1 (FL)").into()),
        };
        let trajectory = match self.trajectory {
            0 => Trajectory::Line(self.line),
            1 => Trajectory::Circle(self.circle),
            2 => Trajectory::External,
            other => return Err(format!("trajectory = {other}; 0, 1 or 2").into()),
        };
        Ok(ControllerConfig {
            law,
            trajectory,
            gains: self.gains,
            robot: self.robot,
            m_hat_scale: self.m_hat_scale,
            zeta1_min: self.zeta1_min,
            zeta1_side: None,
            tau_max: self.tau_max,
        })
    }

    fn initial_weights(&self) -> Result<Weights, ModelError> {
        if self.w_init_min > self.w_init_max {
            return Err(format!(
                "w_init_min = {} exceeds w_init_max = {}",
                self.w_init_min, self.w_init_max
            )
            .into());
        }
        let n = usize::try_from(self.n_hidden).map_err(|_| "n_hidden must be >= 1")?;
        Ok(Weights::init(
            n,
            self.w_init_min,
            self.w_init_max,
            self.seed as u64,
        ))
    }
}

/// d‖A‖ = ⟨A, δA⟩ / ‖A‖ (zero at A = 0, where the norm has no derivative).
fn norm_rate(a: &DMatrix<f64>, da: &DMatrix<f64>) -> f64 {
    let n = a.norm();
    if n > 0.0 {
        a.dot(da) / n
    } else {
        0.0
    }
}

/// Element access for the state variables (see [`V_STRIDE`]); NaN for an
/// element the current network does not have.
fn element(m: Option<&Weights>, of_w: bool, i: usize, j: usize) -> f64 {
    m.map(|w| if of_w { &w.w } else { &w.v })
        .and_then(|a| a.get((i, j)).copied())
        .unwrap_or(f64::NAN)
}

impl ControllerFmu {
    pub(crate) fn w_element(&self, k: usize) -> f64 {
        element(self.weights.as_ref(), true, k / 2, k % 2)
    }
    pub(crate) fn v_element(&self, k: usize) -> f64 {
        element(self.weights.as_ref(), false, k / V_STRIDE, k % V_STRIDE)
    }
    pub(crate) fn w_rate(&self, k: usize) -> f64 {
        element(self.rates.as_ref(), true, k / 2, k % 2)
    }
    pub(crate) fn v_rate(&self, k: usize) -> f64 {
        element(self.rates.as_ref(), false, k / V_STRIDE, k % V_STRIDE)
    }
    pub(crate) fn set_w_element(&mut self, k: usize, x: f64) {
        if let Some(w) = &mut self.weights {
            if let Some(e) = w.w.get_mut((k / 2, k % 2)) {
                *e = x;
            }
        }
    }
    /// The rows of Ŵ (FMI 3.0 `n_sigma`).
    pub(crate) fn n_sigma(&self) -> i32 {
        self.n_sigma_set.unwrap_or(self.n_hidden + 1)
    }
    /// `n_sigma` as the importer set it; checked against `n_hidden` when
    /// Configuration Mode ends (an inconsistent pair is refused there, not
    /// silently replaced).
    pub(crate) fn set_n_sigma(&mut self, v: i32) {
        self.n_sigma_set = Some(v);
        self.drop_initial_weights();
    }
    pub(crate) fn set_n_hidden(&mut self, v: i32) {
        self.n_hidden = v;
        self.drop_initial_weights();
    }
    /// A parameter that shapes the initial weights changed before
    /// initialization ended: the weights computed for an output read so
    /// far are of the old parameters, so they go (the next read, an FMU
    /// state or the end of initialization makes them afresh). Otherwise a
    /// snapshot would hold weights of another size than `n_hidden`, which
    /// its own deserialization refuses.
    pub(crate) fn drop_initial_weights(&mut self) {
        if self.controller.is_none() {
            self.weights = None;
            self.rates = None;
        }
    }
    pub(crate) fn set_v_element(&mut self, k: usize, x: f64) {
        if let Some(w) = &mut self.weights {
            if let Some(e) = w.v.get_mut((k / V_STRIDE, k % V_STRIDE)) {
                *e = x;
            }
        }
    }
}

impl ControllerFmu {
    /// ζ1 and its rate at `time` for the inputs held now (NaN before the
    /// law is configured consistently).
    fn zeta1_now(&self, time: f64) -> (f64, f64) {
        match &self.controller {
            Some(c) => c.config.zeta1(time, &self.measurement, &self.external),
            None => self.config().map_or((f64::NAN, f64::NAN), |c| {
                c.zeta1(time, &self.measurement, &self.external)
            }),
        }
    }
}

impl Out {
    fn of(ev: &Evaluation, weights: &Weights) -> Out {
        let ec = &ev.ec;
        Out {
            reals: Reals::new(
                &ev.tau,
                &ev.target.p,
                &ec.e,
                &ec.phi,
                ev.pos_error,
                &weights.w,
                &weights.v,
            ),
            h_clamped: ec.clamped,
            zeta1: ec.zeta[0],
        }
    }
}

impl FmuModel for ControllerFmu {
    fn table() -> &'static ModelTable<Self> {
        &variables::TABLE
    }

    fn blank() -> Self {
        ControllerFmu {
            law: 0,
            trajectory: 0,
            gains: Gains::default(),
            robot: RobotParams::default(),
            line: Line::default(),
            circle: Circle::default(),
            m_hat_scale: 0.7,
            zeta1_min: 0.05,
            tau_max: 0.0,
            n_hidden: 10,
            n_sigma_set: None,
            w_init_min: 0.0,
            w_init_max: 1.0,
            seed: 1,
            ctrl_substep: 1e-4,
            measurement: Measurement::default(),
            external: Target::default(),
            measurement_rate: Measurement::default(),
            external_rate: Target::default(),
            out_rate: OutRate::default(),
            controller: None,
            weights: None,
            rates: None,
            rate_fwd: Default::default(),
            out: Out::default(),
            warned_clamp: false,
            clamped_at_event: None,
            norm_tangents: None,
        }
    }

    fn exit_initialization(&mut self, ctx: &Context, _start: f64) -> Result<(), ModelError> {
        self.robot.check()?;
        // FMI 2.0 Model Exchange keeps n_hidden at ME_N_HIDDEN: the layer
        // refuses other values when set and in restored FMU states
        // (`Var::structural`).
        let mut config = self.config()?;
        if ctx.interface() == Interface::ModelExchange {
            // The guard's sign is held between events; the event iteration
            // that follows initialization sets it from ζ1 (event_update).
            config.zeta1_side = Some(1.0);
            self.clamped_at_event = Some(false);
        }
        let controller = Controller::new(config);
        let weights = self.initial_weights()?;
        ctx.debug(&format!(
            "initial weights: |W| = {}, |V| = {}",
            weights.w.norm(),
            weights.v.norm()
        ));
        self.controller = Some(controller);
        self.weights = Some(weights);
        Ok(())
    }

    fn update_outputs(&mut self, ctx: &Context, time: f64) {
        let (out, zeta1) = match (&mut self.controller, &self.weights) {
            (Some(c), Some(w)) => {
                let ev = c.evaluate(time, &self.measurement, &self.external, w);
                (Out::of(&ev, w), ev.ec.zeta[0])
            }
            _ => {
                // Initialization mode: outputs follow the parameters set so far.
                let (Ok(cfg), Ok(w)) = (self.config(), self.initial_weights()) else {
                    return;
                };
                let ev = Controller::new(cfg).evaluate(time, &self.measurement, &self.external, &w);
                let out = (Out::of(&ev, &w), ev.ec.zeta[0]);
                // The initial weights are calculated states: readable now.
                self.weights = Some(w);
                out
            }
        };
        let mut out = out;
        if let Some(c) = self.clamped_at_event {
            out.h_clamped = c;
        }
        if out.h_clamped && !self.warned_clamp {
            self.warned_clamp = true;
            ctx.warning(&format!(
                "t = {time}: zeta1 = {zeta1} is within zeta1_min = {} of the singularity of h \
                 (docs/model.md §6); h uses the clamped value (reported once; see output h_clamped)",
                self.zeta1_min
            ));
        }
        self.out = out;
    }

    /// d(Ŵ, V̂)/dt by the tuning law of docs/model.md §7 at the current
    /// time, measurement and weights; zero for law 1, which learns nothing.
    fn update_derivatives(&mut self, _ctx: &Context, time: f64) {
        let Some(w) = &self.weights else {
            self.rates = None;
            return;
        };
        let fresh;
        let controller = match &self.controller {
            Some(c) => c,
            None => match self.config() {
                Ok(cfg) => {
                    fresh = Controller::new(cfg);
                    &fresh
                }
                Err(_) => {
                    self.rates = None;
                    return;
                }
            },
        };
        // Reuse the last derivative's matrices when they have the shape.
        let rates = match &mut self.rates {
            Some(r) if r.w.shape() == w.w.shape() && r.v.shape() == w.v.shape() => r,
            slot => slot.insert(w.clone()),
        };
        match controller.config.law {
            Law::NeuralNetwork => controller.weight_rate_with(
                time,
                &self.measurement,
                &self.external,
                w,
                &mut self.rate_fwd,
                rates,
            ),
            Law::FeedbackLinearization => {
                rates.w.fill(0.0);
                rates.v.fill(0.0);
            }
        }
    }

    /// d/dt of every Real output (docs/model.md §13) from the inputs'
    /// rates and the weights' tuning-law rate at `time`.
    fn update_output_rates(&mut self, ctx: &Context, time: f64) -> Result<(), ModelError> {
        if self.controller.is_none() || self.weights.is_none() {
            return Err("output derivatives before initialization ended".into());
        }
        self.update_derivatives(ctx, time);
        let (Some(c), Some(w), Some(dw)) = (&self.controller, &self.weights, &self.rates) else {
            return Err("the weights' rates could not be computed".into());
        };
        let r = c.output_rates(
            time,
            &self.measurement,
            &self.measurement_rate,
            (&self.external, &self.external_rate),
            w,
            dw,
            &mut self.rate_fwd,
        );
        self.out_rate = OutRate {
            reals: Reals::new(&r.tau, &r.target, &r.e, &r.phi, r.pos_error, &dw.w, &dw.v),
            w_norm: norm_rate(&w.w, &dw.w),
            v_norm: norm_rate(&w.v, &dw.v),
        };
        Ok(())
    }

    /// The directional derivatives of docs/model.md §14
    /// ([`Controller::tangent`]): the seed's measurement, external target
    /// and weights in; its outputs, the norms' derivatives and the tuning
    /// law's derivative out, where the table's getters read them.
    fn tangent(
        &self,
        _ctx: &Context,
        time: f64,
        seed: &mut Self,
        wanted: Wanted,
    ) -> Result<(), ModelError> {
        let (Some(c), Some(w)) = (&self.controller, &self.weights) else {
            return Err("directional derivatives before initialization ended".into());
        };
        let dw = seed.weights.take().ok_or("the seed has no weights")?;
        let moving = (&self.measurement, &seed.measurement);
        let target = (&self.external, &seed.external);
        if wanted.outputs {
            // The seed's forward-pass buffers serve as scratch (sized once).
            let r = c.outputs_tangent(time, moving, target, w, &dw, &mut seed.rate_fwd);
            seed.out.reals = Reals::new(&r.tau, &r.target, &r.e, &r.phi, r.pos_error, &dw.w, &dw.v);
            seed.norm_tangents = Some([norm_rate(&w.w, &dw.w), norm_rate(&w.v, &dw.v)]);
        }
        if wanted.derivatives {
            let mut d_rate = match seed.rates.take() {
                Some(r) if r.w.shape() == w.w.shape() && r.v.shape() == w.v.shape() => r,
                _ => w.clone(),
            };
            c.rates_tangent(time, moving, target, w, &dw, &mut d_rate);
            seed.rates = Some(d_rate);
        }
        seed.weights = Some(dw);
        Ok(())
    }

    /// Model Exchange: where the ζ1 guard switches (docs/model.md §6, §12):
    /// ζ1 itself (the held sign flips where it crosses zero) and ζ1 ∓
    /// zeta1_min (where `h_clamped` changes). In Continuous-Time Mode the
    /// guarded ζ1 is side · max(|ζ1|, zeta1_min), continuous; its jump
    /// happens at the event.
    fn event_indicators(&mut self, _ctx: &Context, time: f64, z: &mut [f64]) {
        let (zeta1, _) = self.zeta1_now(time);
        z.copy_from_slice(&[zeta1, zeta1 - self.zeta1_min, zeta1 + self.zeta1_min]);
    }

    /// At an event (and once after initialization): the guard takes the
    /// sign of ζ1 and `h_clamped` its state now.
    fn event_update(&mut self, ctx: &Context, time: f64) -> Result<EventUpdate, ModelError> {
        if ctx.interface() != Interface::ModelExchange {
            return Ok(EventUpdate::default());
        }
        let (zeta1, rate) = self.zeta1_now(time);
        let held = self
            .controller
            .as_ref()
            .and_then(|c| c.config.zeta1_side)
            .unwrap_or(1.0);
        let side = wmr_model::controller::errors::guard_side(zeta1, rate, held);
        let clamped = zeta1.abs() < self.zeta1_min;
        if let Some(c) = &mut self.controller {
            if c.config.zeta1_side != Some(side) {
                ctx.event(&format!(
                    "t = {time}: zeta1 = {zeta1}: the guard of h takes sign {side}"
                ));
            }
            c.config.zeta1_side = Some(side);
        }
        self.clamped_at_event = Some(clamped);
        Ok(EventUpdate::default())
    }

    fn do_step(&mut self, _ctx: &Context, t: f64, h: f64) -> Result<(), ModelError> {
        let (Some(c), Some(w)) = (&mut self.controller, &mut self.weights) else {
            return Err("controller used before initialization".into());
        };
        wmr_model::integrate::check_substeps(h, self.ctrl_substep)?;
        if !c.advance_ramped(
            t,
            h,
            (&self.measurement, &self.measurement_rate),
            (&self.external, &self.external_rate),
            w,
            self.ctrl_substep,
        ) {
            return Err(ModelError(format!(
                "the NN weights became non-finite between t = {t} and {}; the last finite \
                 weights are kept (inputs: {:?})",
                t + h,
                self.measurement
            )));
        }
        Ok(())
    }

    /// FMI 3.0: `n_sigma` sizes Ŵ's rows and must be n_hidden + 1.
    fn exit_configuration(&mut self, _ctx: &Context) -> Result<(), ModelError> {
        if let Some(s) = self.n_sigma_set {
            if s != self.n_hidden + 1 {
                return Err(format!(
                    "n_sigma = {s} but n_hidden = {}: n_sigma (the rows of W_hat) must be \
                     n_hidden + 1 = {}; set n_hidden alone and n_sigma follows",
                    self.n_hidden,
                    self.n_hidden + 1
                )
                .into());
            }
        }
        self.n_sigma_set = None;
        Ok(())
    }

    fn check_restored(&self) -> Result<(), ModelError> {
        match &self.weights {
            Some(w) if !w.shapes_match() || w.n_hidden() != self.n_hidden as usize => {
                Err("weight matrices do not match n_hidden".into())
            }
            Some(w) if !w.is_finite() => Err("weights are not finite".into()),
            _ => Ok(()),
        }
    }
}

fmi_export::export_fmu!(ControllerFmu);
fmi_export::export_fmu3!(ControllerFmu);
