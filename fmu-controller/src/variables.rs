//! The controller's variables (docs/model.md §10): the one declaration from
//! which the model description, the get/set dispatch and the documentation
//! come. Value references: inputs 0–99, outputs 100–199, parameters 200–299.

use std::sync::LazyLock;

use fmi_export::{ArrayVar, Dim, EnumType, ModelTable, Settable, Var, TIME};

use crate::{ControllerFmu, ME_N_HIDDEN, V_STRIDE};

type V = Var<ControllerFmu>;

/// `law` (docs/model.md §7, §8).
static LAW: EnumType = EnumType {
    name: "Law",
    description: "Control law",
    items: &[
        (
            "neuralNetwork",
            0,
            "The NN adaptive law with e-modified tuning (docs/model.md §7)",
        ),
        (
            "feedbackLinearization",
            1,
            "The feedback-linearization baseline (docs/model.md §8)",
        ),
    ],
};

/// `trajectory` (docs/model.md §5).
static TRAJECTORY: EnumType = EnumType {
    name: "Trajectory",
    description: "Desired trajectory of P",
    items: &[
        ("line", 0, "The line of Example 1"),
        ("circle", 1, "The circle of Example 2"),
        ("external", 2, "The *_D_in inputs"),
    ],
};

/// The NN weights as continuous states (docs/model.md §12): Ŵ
/// ((n_hidden + 1) × 2, its rows sized by `n_sigma` = n_hidden + 1, as an
/// FMI 3.0 dimension must be a structural parameter itself) and V̂
/// (5 × n_hidden), row by row, the order of the initial draw. FMI 2.0
/// declares their elements for `n_hidden` = [`ME_N_HIDDEN`]; an element
/// keeps its key for any size (see [`V_STRIDE`]).
fn weight_arrays() -> Vec<ArrayVar<ControllerFmu>> {
    const NOTE: &str = ", a continuous state in Model Exchange; NaN when the network \
                        (n_hidden, Co-Simulation only in FMI 2.0) has no such element";
    vec![
        ArrayVar {
            name: "W_hat",
            value_reference: 3000,
            description: "NN output-layer weights W (docs/model.md §7)",
            derivative_description: "Tuning law dW/dt (docs/model.md §7; zero for law 1)",
            dims: [Dim::Of("n_sigma"), Dim::Fixed(2)],
            fmi2_base: 1000,
            fmi2_derivative_offset: 1000,
            element_note: NOTE,
            key: |i, j| i * 2 + j,
            get: ControllerFmu::w_element,
            set: ControllerFmu::set_w_element,
            rate: ControllerFmu::w_rate,
            nominal: 1.0,
        },
        ArrayVar {
            name: "V_hat",
            value_reference: 3002,
            description: "NN hidden-layer weights V (docs/model.md §7)",
            derivative_description: "Tuning law dV/dt (docs/model.md §7; zero for law 1)",
            dims: [Dim::Fixed(5), Dim::Of("n_hidden")],
            fmi2_base: 1100,
            fmi2_derivative_offset: 1000,
            element_note: NOTE,
            key: |i, j| i * V_STRIDE + j,
            get: ControllerFmu::v_element,
            set: ControllerFmu::set_v_element,
            rate: ControllerFmu::v_rate,
            nominal: 1.0,
        },
    ]
}

/// What ζ and e depend on: the pose and the desired position (external, or
/// the built-in trajectory's at the current time).
const POSITION: &[&str] = &[TIME, "x_M", "y_M", "theta", "x_D_in", "y_D_in"];
/// What φ = ζ̇ + Λ e depends on: pose, pose rates, desired position and
/// velocity (and so time).
const PHI: &[&str] = &[
    TIME, "x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "x_D_in", "y_D_in", "dx_D_in", "dy_D_in",
];

fn measurement(name: &'static str, vr: u32, unit: &'static str, what: &'static str) -> V {
    type Get = fn(&ControllerFmu) -> f64;
    type Set = fn(&mut ControllerFmu, f64);
    /// The field's value, its setter and its rate's setter.
    macro_rules! field {
        ($f:ident) => {
            (
                (|m| m.measurement.$f) as Get,
                (|m, v| m.measurement.$f = v) as Set,
                (|m, v| m.measurement_rate.$f = v) as Set,
            )
        };
    }
    let (get, set, rate) = match name {
        "x_M" => field!(x_m),
        "y_M" => field!(y_m),
        "theta" => field!(theta),
        "dx_M" => field!(dx_m),
        "dy_M" => field!(dy_m),
        "dtheta" => field!(dtheta),
        "dphi_R" => field!(dphi_r),
        "dphi_L" => field!(dphi_l),
        _ => unreachable!("not a measurement: {name}"),
    };
    V::real(name, vr, get)
        .input(set, 0.0)
        .interpolated(rate)
        .unit(unit)
        .describe(what)
}

pub static TABLE: LazyLock<ModelTable<ControllerFmu>> = LazyLock::new(|| {
    ModelTable::with_arrays(
        fmu_common::model_info(
            "wmr_controller",
            "Three-layer NN adaptive tracking controller with e-modified weight tuning, and \
             the feedback-linearization baseline, for a slipping two-wheeled robot (docs/model.md §5-9)",
        ),
        [
            vec![
                // Measurement inputs (docs/model.md §6, §10).
                measurement("x_M", 0, "m", "Measured x of the axle midpoint M"),
                measurement("y_M", 1, "m", "Measured y of the axle midpoint M"),
                measurement("theta", 2, "rad", "Measured heading"),
                measurement("dx_M", 3, "m/s", "Measured velocity of M along x"),
                measurement("dy_M", 4, "m/s", "Measured velocity of M along y"),
                measurement("dtheta", 5, "rad/s", "Measured yaw rate"),
                measurement("dphi_R", 6, "rad/s", "Measured right wheel speed (encoder)"),
                measurement("dphi_L", 7, "rad/s", "Measured left wheel speed (encoder)"),
                // External trajectory (docs/model.md §5, trajectory = 2).
                V::real("x_D_in", 8, |m| m.external.p[0])
                    .input(|m, v| m.external.p[0] = v, 0.0)
                    .interpolated(|m, v| m.external_rate.p[0] = v)
                    .unit("m")
                    .describe("Desired x of P (used when trajectory = 2)"),
                V::real("y_D_in", 9, |m| m.external.p[1])
                    .input(|m, v| m.external.p[1] = v, 0.0)
                    .interpolated(|m, v| m.external_rate.p[1] = v)
                    .unit("m")
                    .describe("Desired y of P (used when trajectory = 2)"),
                V::real("dx_D_in", 10, |m| m.external.dp[0])
                    .input(|m, v| m.external.dp[0] = v, 0.0)
                    .interpolated(|m, v| m.external_rate.dp[0] = v)
                    .unit("m/s")
                    .describe("Desired velocity of P along x (trajectory = 2)"),
                V::real("dy_D_in", 11, |m| m.external.dp[1])
                    .input(|m, v| m.external.dp[1] = v, 0.0)
                    .interpolated(|m, v| m.external_rate.dp[1] = v)
                    .unit("m/s")
                    .describe("Desired velocity of P along y (trajectory = 2)"),
                V::real("ddx_D_in", 12, |m| m.external.ddp[0])
                    .input(|m, v| m.external.ddp[0] = v, 0.0)
                    .interpolated(|m, v| m.external_rate.ddp[0] = v)
                    .unit("m/s2")
                    .describe("Desired acceleration of P along x (trajectory = 2)"),
                V::real("ddy_D_in", 13, |m| m.external.ddp[1])
                    .input(|m, v| m.external.ddp[1] = v, 0.0)
                    .interpolated(|m, v| m.external_rate.ddp[1] = v)
                    .unit("m/s2")
                    .describe("Desired acceleration of P along y (trajectory = 2)"),
                // Outputs (docs/model.md §10).
                V::real("tau_R", 100, |m| m.out.reals.tau[0])
                    .output_of_all()
                    .rate(|m| m.out_rate.reals.tau[0])
                    .unit("N.m")
                    .describe("Torque command for the right wheel (after the tau_max clip)"),
                V::real("tau_L", 101, |m| m.out.reals.tau[1])
                    .output_of_all()
                    .rate(|m| m.out_rate.reals.tau[1])
                    .unit("N.m")
                    .describe("Torque command for the left wheel (after the tau_max clip)"),
                V::real("x_D", 102, |m| m.out.reals.target[0])
                    .output(&[TIME, "x_D_in"])
                    .rate(|m| m.out_rate.reals.target[0])
                    .unit("m")
                    .describe("Desired x of P now"),
                V::real("y_D", 103, |m| m.out.reals.target[1])
                    .output(&[TIME, "y_D_in"])
                    .rate(|m| m.out_rate.reals.target[1])
                    .unit("m")
                    .describe("Desired y of P now"),
                V::real("e_1", 104, |m| m.out.reals.e[0])
                    .output(POSITION)
                    .rate(|m| m.out_rate.reals.e[0])
                    .unit("m")
                    .describe("Tracking error e = zeta - [C, 0], body x component (docs/model.md §6)"),
                V::real("e_2", 105, |m| m.out.reals.e[1])
                    .output(POSITION)
                    .rate(|m| m.out_rate.reals.e[1])
                    .unit("m")
                    .describe("Tracking error e, body y component"),
                V::real("phi_1", 106, |m| m.out.reals.phi[0])
                    .output(PHI)
                    .rate(|m| m.out_rate.reals.phi[0])
                    .unit("m/s")
                    .describe("Filtered error phi = de/dt + Lambda e, first component"),
                V::real("phi_2", 107, |m| m.out.reals.phi[1])
                    .output(PHI)
                    .rate(|m| m.out_rate.reals.phi[1])
                    .unit("m/s")
                    .describe("Filtered error phi, second component"),
                V::real("pos_error", 108, |m| m.out.reals.pos_error)
                    .output(POSITION)
                    .rate(|m| m.out_rate.reals.pos_error)
                    .unit("m")
                    .describe("Distance between P (from the measured pose) and the desired point D"),
                V::real("W_norm", 109, |m| m.weight_norm(false))
                    .output(&["W_hat"])
                    .rate(|m| m.out_rate.w_norm)
                    .depends_on(vec!["W_hat"])
                    .describe("Frobenius norm of the output-layer weights W"),
                V::real("V_norm", 110, |m| m.weight_norm(true))
                    .output(&["V_hat"])
                    .rate(|m| m.out_rate.v_norm)
                    .depends_on(vec!["V_hat"])
                    .describe("Frobenius norm of the hidden-layer weights V"),
                V::real("W_1_1", 111, |m| m.out.reals.w[0])
                    .output(&["W_hat[1,1]"])
                    .rate(|m| m.out_rate.reals.w[0])
                    .depends_on(vec!["W_hat[1,1]"])
                    .describe("Output-layer weight W[1,1] (bias row, first output)"),
                V::real("W_2_1", 112, |m| m.out.reals.w[1])
                    .output(&["W_hat[2,1]"])
                    .rate(|m| m.out_rate.reals.w[1])
                    .depends_on(vec!["W_hat[2,1]"])
                    .describe("Output-layer weight W[2,1] (first hidden unit, first output)"),
                V::real("W_1_2", 113, |m| m.out.reals.w[2])
                    .output(&["W_hat[1,2]"])
                    .rate(|m| m.out_rate.reals.w[2])
                    .depends_on(vec!["W_hat[1,2]"])
                    .describe("Output-layer weight W[1,2] (bias row, second output)"),
                V::real("W_2_2", 114, |m| m.out.reals.w[3])
                    .output(&["W_hat[2,2]"])
                    .rate(|m| m.out_rate.reals.w[3])
                    .depends_on(vec!["W_hat[2,2]"])
                    .describe("Output-layer weight W[2,2] (first hidden unit, second output)"),
                V::real("V_1_1", 115, |m| m.out.reals.v[0])
                    .output(&["V_hat[1,1]"])
                    .rate(|m| m.out_rate.reals.v[0])
                    .depends_on(vec!["V_hat[1,1]"])
                    .describe("Hidden-layer weight V[1,1] (bias input, first hidden unit)"),
                V::real("V_2_1", 116, |m| m.out.reals.v[1])
                    .output(&["V_hat[2,1]"])
                    .rate(|m| m.out_rate.reals.v[1])
                    .depends_on(vec!["V_hat[2,1]"])
                    .describe("Hidden-layer weight V[2,1] (dphi_R input, first hidden unit)"),
                V::real("V_4_1", 117, |m| m.out.reals.v[2])
                    .output(&["V_hat[4,1]"])
                    .rate(|m| m.out_rate.reals.v[2])
                    .depends_on(vec!["V_hat[4,1]"])
                    .describe("Hidden-layer weight V[4,1] (kappa_1 input, first hidden unit)"),
                V::real("V_5_1", 118, |m| m.out.reals.v[3])
                    .output(&["V_hat[5,1]"])
                    .rate(|m| m.out_rate.reals.v[3])
                    .depends_on(vec!["V_hat[5,1]"])
                    .describe("Hidden-layer weight V[5,1] (kappa_2 input, first hidden unit)"),
                // The guard's event indicators (Model Exchange, docs/model.md §6, §12).
                V::real("zeta1", 120, |m| m.out.zeta1)
                    .event_indicator(POSITION)
                    .unit("m")
                    .describe("zeta1, the target's distance ahead of the axle (docs/model.md §6): the event indicator where the guard of h flips its sign"),
                V::real("zeta1_above_min", 121, |m| m.out.zeta1 - m.zeta1_min)
                    .event_indicator(POSITION)
                    .unit("m")
                    .describe("zeta1 - zeta1_min: the event indicator where h_clamped changes (zeta1 > 0)"),
                V::real("zeta1_below_min", 122, |m| m.out.zeta1 + m.zeta1_min)
                    .event_indicator(POSITION)
                    .unit("m")
                    .describe("zeta1 + zeta1_min: the event indicator where h_clamped changes (zeta1 < 0)"),
                V::boolean("h_clamped", 119, |m| m.out.h_clamped)
                    .output(POSITION)
                    .describe("True while the zeta1 guard of h is active (docs/model.md §6)"),
                // Law and trajectory (docs/model.md §5, §7, §8).
                V::integer("law", 210, |m| m.law)
                    .parameter(|m, v| m.law = v, 0)
                    .enumeration(&LAW)
                    .describe("Control law: 0 = NN adaptive (docs/model.md §7), 1 = feedback linearization (§8)"),
                V::integer("trajectory", 211, |m| m.trajectory)
                    .parameter(|m, v| m.trajectory = v, 0)
                    .enumeration(&TRAJECTORY)
                    .describe("Desired trajectory: 0 = line (Example 1), 1 = circle (Example 2), 2 = external inputs"),
                V::real("K1", 212, |m| m.gains.k[0])
                    .parameter(|m, v| m.gains.k[0] = v, 6.0)
                    .unit("1/s")
                    .min(0.0)
                    .describe("Gain K = diag(K1, K2): decay rate of phi"),
                V::real("K2", 213, |m| m.gains.k[1])
                    .parameter(|m, v| m.gains.k[1] = v, 6.0)
                    .unit("1/s")
                    .min(0.0)
                    .describe("Gain K, second component"),
                V::real("Lambda1", 214, |m| m.gains.lambda[0])
                    .parameter(|m, v| m.gains.lambda[0] = v, 2.0)
                    .unit("1/s")
                    .min(0.0)
                    .describe("Gain Lambda = diag(Lambda1, Lambda2) of phi = de/dt + Lambda e"),
                V::real("Lambda2", 215, |m| m.gains.lambda[1])
                    .parameter(|m, v| m.gains.lambda[1] = v, 2.0)
                    .unit("1/s")
                    .min(0.0)
                    .describe("Gain Lambda, second component"),
                V::integer("n_hidden", 216, |m| m.n_hidden)
                    .parameter(ControllerFmu::set_n_hidden, ME_N_HIDDEN as i32)
                    .min(1.0)
                    .max(1000.0)
                    .structural()
                    .describe("Number of hidden sigmoid units N2 (sizes W and V; fixed before initialization ends; FMI 2.0 Model Exchange keeps 10, the size of the declared states; FMI 3.0: a structural parameter, set in Configuration Mode, in Model Exchange too)"),
                V::integer("n_sigma", 227, |m| m.n_sigma())
                    .parameter(ControllerFmu::set_n_sigma, ME_N_HIDDEN as i32 + 1)
                    .min(2.0)
                    .max(1001.0)
                    .structural()
                    .fmi3_only()
                    .describe("Length of sigma_hat = n_hidden + 1, the rows of W_hat (FMI 3.0 sizes an array by a structural parameter only); follows n_hidden unless set; a value set must equal n_hidden + 1 when Configuration Mode ends"),
                V::real("H1", 217, |m| m.gains.h1)
                    .parameter(|m, v| m.gains.h1 = v, 10.0)
                    .min(0.0)
                    .describe("Learning rate of the output-layer weights W"),
                V::real("H2", 218, |m| m.gains.h2)
                    .parameter(|m, v| m.gains.h2 = v, 10.0)
                    .min(0.0)
                    .describe("Learning rate of the hidden-layer weights V"),
                V::real("alpha", 219, |m| m.gains.alpha)
                    .parameter(|m, v| m.gains.alpha = v, 0.5)
                    .min(0.0)
                    .describe("e-modification gain of the weight tuning"),
                V::real("M_hat_scale", 220, |m| m.m_hat_scale)
                    .parameter(|m, v| m.m_hat_scale = v, 0.7)
                    .min(0.0)
                    .describe("The controller's inertia model: M_hat = M_hat_scale * M (and B_hat for law 1)"),
                V::real("w_init_min", 221, |m| m.w_init_min)
                    .parameter(|m, v| { m.w_init_min = v; m.drop_initial_weights() }, 0.0)
                    .describe("Lower bound of the uniform initial weights"),
                V::real("w_init_max", 222, |m| m.w_init_max)
                    .parameter(|m, v| { m.w_init_max = v; m.drop_initial_weights() }, 1.0)
                    .describe("Upper bound of the uniform initial weights (equal bounds: constant weights)"),
                V::integer("seed", 223, |m| m.seed)
                    .parameter(|m, v| { m.seed = v; m.drop_initial_weights() }, 1)
                    .min(0.0)
                    .describe("Seed of the ChaCha8 generator of the initial weights"),
                V::real("zeta1_min", 224, |m| m.zeta1_min)
                    .parameter(|m, v| m.zeta1_min = v, 0.05)
                    .unit("m")
                    .min(1e-9)
                    .describe("Floor of |zeta1| inside h, against its singularity (docs/model.md §6)"),
                V::real("tau_max", 225, |m| m.tau_max)
                    .parameter(|m, v| m.tau_max = v, 0.0)
                    .unit("N.m")
                    .min(0.0)
                    .describe("Torque limit applied after the law; 0 = no limit (docs/model.md §9)"),
                V::real("ctrl_substep", 226, |m| m.ctrl_substep)
                    .parameter(|m, v| m.ctrl_substep = v, 1e-4)
                    .unit("s")
                    .min(1e-9)
                    .max(1.0)
                    .describe("Largest RK4 substep of the weight integration inside a step (docs/model.md §7)"),
                V::real("line_x0", 230, |m| m.line.x0)
                    .parameter(|m, v| m.line.x0 = v, 3.0)
                    .unit("m")
                    .describe("Line trajectory: x_D = line_x0 + line_vx t"),
                V::real("line_y0", 231, |m| m.line.y0)
                    .parameter(|m, v| m.line.y0 = v, -2.0)
                    .unit("m")
                    .describe("Line trajectory: y_D = line_y0 + line_vy t"),
                V::real("line_vx", 232, |m| m.line.vx)
                    .parameter(|m, v| m.line.vx = v, 0.75)
                    .unit("m/s")
                    .describe("Line trajectory velocity along x"),
                V::real("line_vy", 233, |m| m.line.vy)
                    .parameter(|m, v| m.line.vy = v, 0.5)
                    .unit("m/s")
                    .describe("Line trajectory velocity along y"),
                V::real("circle_cx", 240, |m| m.circle.cx)
                    .parameter(|m, v| m.circle.cx = v, 5.0)
                    .unit("m")
                    .describe("Circle trajectory: x_D = circle_cx - circle_R cos(circle_w t)"),
                V::real("circle_cy", 241, |m| m.circle.cy)
                    .parameter(|m, v| m.circle.cy = v, 2.0)
                    .unit("m")
                    .describe("Circle trajectory: y_D = circle_cy + circle_R sin(circle_w t)"),
                V::real("circle_R", 242, |m| m.circle.radius)
                    .parameter(|m, v| m.circle.radius = v, 3.0)
                    .unit("m")
                    .describe("Circle trajectory radius"),
                V::real("circle_w", 243, |m| m.circle.w)
                    .parameter(|m, v| m.circle.w = v, 0.25)
                    .unit("rad/s")
                    .describe("Circle trajectory angular rate"),
            ],
            fmu_common::robot_parameters(200, ", in the controller's own model of the robot"),
        ]
        .into_iter()
        .flatten()
        .collect(),
        weight_arrays(),
    )
    .with_directional_derivatives()
});
