//! The plant's variables (docs/model.md §10): the one declaration from which the
//! model description, the get/set dispatch and the documentation come.
//! Value references: inputs 0–99, outputs 100–199, parameters 200–299.

use std::sync::LazyLock;

use fmi_export::{EnumType, ModelTable, Settable, Var, TIME};

use crate::PlantFmu;

type V = Var<PlantFmu>;

/// `slip_profile` (docs/model.md §4).
static SLIP_PROFILE: EnumType = EnumType {
    name: "SlipProfile",
    description: "Wheel slip profile (docs/model.md §4)",
    items: &[
        (
            "none",
            0,
            "No profile slip (external slip inputs still add)",
        ),
        (
            "paper",
            1,
            "The paper's slip velocities, on for t > slip_onset",
        ),
    ],
};

/// `disturbance_profile` (docs/model.md §4).
static DISTURBANCE_PROFILE: EnumType = EnumType {
    name: "DisturbanceProfile",
    description: "Torque disturbance profile (docs/model.md §4)",
    items: &[
        (
            "none",
            0,
            "No profile disturbance (external inputs still add)",
        ),
        ("paper", 1, "The paper's bounded disturbance tau_d(t)"),
    ],
};

/// What the pose rates depend on (docs/model.md §2): heading, wheel speeds,
/// the external slip velocities, and time (the slip profile, §4).
const POSE_RATE: &[&str] = &[
    TIME,
    "theta",
    "dphi_R",
    "dphi_L",
    "ext_slip_R",
    "ext_slip_L",
    "ext_slip_lat",
];
/// The yaw rate: wheel speeds and longitudinal slip (profile and external).
const YAW_RATE: &[&str] = &[TIME, "dphi_R", "dphi_L", "ext_slip_R", "ext_slip_L"];
/// The wheel accelerations (docs/model.md §3): wheel speeds, every torque,
/// every external slip velocity (not the heading), and time (the slip and
/// disturbance profiles, §4).
const WHEEL_ACCEL: &[&str] = &[
    TIME,
    "dphi_R",
    "dphi_L",
    "tau_R",
    "tau_L",
    "ext_slip_R",
    "ext_slip_L",
    "ext_slip_lat",
    "ext_tau_d_R",
    "ext_tau_d_L",
];

pub static TABLE: LazyLock<ModelTable<PlantFmu>> = LazyLock::new(|| {
    ModelTable::new(
        fmu_common::model_info(
            "wmr_plant",
            "Two-wheeled differential-drive robot with longitudinal and lateral \
             wheel slip, bounded torque disturbance (docs/model.md §1-4)",
        ),
        [
            vec![
            // Inputs (docs/model.md §10).
            V::real("tau_R", 0, |m| m.input.tau[0])
                .input(|m, v| m.input.tau[0] = v, 0.0)
                .interpolated(|m, v| m.input_rate.tau[0] = v)
                .unit("N.m")
                .describe("Drive torque of the right wheel"),
            V::real("tau_L", 1, |m| m.input.tau[1])
                .input(|m, v| m.input.tau[1] = v, 0.0)
                .interpolated(|m, v| m.input_rate.tau[1] = v)
                .unit("N.m")
                .describe("Drive torque of the left wheel"),
            V::real("ext_slip_R", 2, |m| m.input.ext_slip[0])
                .input(|m, v| m.input.ext_slip[0] = v, 0.0)
                .interpolated(|m, v| m.input_rate.ext_slip[0] = v)
                .unit("m/s")
                .describe("External longitudinal slip velocity of the right wheel, added to the profile"),
            V::real("ext_slip_L", 3, |m| m.input.ext_slip[1])
                .input(|m, v| m.input.ext_slip[1] = v, 0.0)
                .interpolated(|m, v| m.input_rate.ext_slip[1] = v)
                .unit("m/s")
                .describe("External longitudinal slip velocity of the left wheel, added to the profile"),
            V::real("ext_slip_lat", 4, |m| m.input.ext_slip[2])
                .input(|m, v| m.input.ext_slip[2] = v, 0.0)
                .interpolated(|m, v| m.input_rate.ext_slip[2] = v)
                .unit("m/s")
                .describe("External lateral slip velocity along the axle, added to the profile"),
            V::real("ext_tau_d_R", 5, |m| m.input.ext_tau_d[0])
                .input(|m, v| m.input.ext_tau_d[0] = v, 0.0)
                .interpolated(|m, v| m.input_rate.ext_tau_d[0] = v)
                .unit("N.m")
                .describe("External disturbance torque on the right wheel, added to the profile"),
            V::real("ext_tau_d_L", 6, |m| m.input.ext_tau_d[1])
                .input(|m, v| m.input.ext_tau_d[1] = v, 0.0)
                .interpolated(|m, v| m.input_rate.ext_tau_d[1] = v)
                .unit("N.m")
                .describe("External disturbance torque on the left wheel, added to the profile"),
            // Outputs (docs/model.md §10); none depends on the torques. The
            // five states of Model Exchange are outputs too (docs/model.md §12).
            V::real("x_M", 100, |m| m.out.x_m)
                .output(&[])
                .rate(|m| m.rates.x_m)
                .state(|m, v| m.state[0] = v)
                .nominal(1.0)
                .unit("m")
                .describe("x of the axle midpoint M (world frame)"),
            V::real("y_M", 101, |m| m.out.y_m)
                .output(&[])
                .rate(|m| m.rates.y_m)
                .state(|m, v| m.state[1] = v)
                .nominal(1.0)
                .unit("m")
                .describe("y of the axle midpoint M (world frame)"),
            V::real("theta", 102, |m| m.out.theta)
                .output(&[])
                .rate(|m| m.rates.theta)
                .state(|m, v| m.state[2] = v)
                .nominal(1.0)
                .unit("rad")
                .describe("Heading of the platform"),
            V::real("dx_M", 103, |m| m.out.dx_m)
                .output(POSE_RATE)
                .rate(|m| m.rates.dx_m)
                .unit("m/s")
                .describe("Velocity of M along x, including slip"),
            V::real("dy_M", 104, |m| m.out.dy_m)
                .output(POSE_RATE)
                .rate(|m| m.rates.dy_m)
                .unit("m/s")
                .describe("Velocity of M along y, including slip"),
            V::real("dtheta", 105, |m| m.out.dtheta)
                .output(YAW_RATE)
                .rate(|m| m.rates.dtheta)
                .unit("rad/s")
                .describe("Yaw rate, including slip"),
            V::real("dphi_R", 106, |m| m.out.dphi_r)
                .output(&[])
                .rate(|m| m.rates.dphi_r)
                .state(|m, v| m.state[3] = v)
                .nominal(10.0)
                .unit("rad/s")
                .describe("Angular velocity of the right wheel"),
            V::real("dphi_L", 107, |m| m.out.dphi_l)
                .output(&[])
                .rate(|m| m.rates.dphi_l)
                .state(|m, v| m.state[4] = v)
                .nominal(10.0)
                .unit("rad/s")
                .describe("Angular velocity of the left wheel"),
            V::real("x_P", 108, |m| m.out.x_p)
                .output(&["x_M", "theta"])
                .rate(|m| m.rates.x_p)
                .unit("m")
                .describe("x of the tracked point P, a distance C ahead of M"),
            V::real("y_P", 109, |m| m.out.y_p)
                .output(&["y_M", "theta"])
                .rate(|m| m.rates.y_p)
                .unit("m")
                .describe("y of the tracked point P, a distance C ahead of M"),
            V::real("slip_R", 110, |m| m.out.slip_r)
                .output(&[TIME, "ext_slip_R"])
                .rate(|m| m.rates.slip_r)
                .unit("m/s")
                .describe("Current longitudinal slip velocity of the right wheel (profile + external)"),
            V::real("slip_L", 111, |m| m.out.slip_l)
                .output(&[TIME, "ext_slip_L"])
                .rate(|m| m.rates.slip_l)
                .unit("m/s")
                .describe("Current longitudinal slip velocity of the left wheel (profile + external)"),
            V::real("slip_lat", 112, |m| m.out.slip_lat)
                .output(&[TIME, "ext_slip_lat"])
                .rate(|m| m.rates.slip_lat)
                .unit("m/s")
                .describe("Current lateral slip velocity (profile + external)"),
            // State derivatives of Model Exchange (docs/model.md §2-3, §12).
            V::real("der(x_M)", 120, |m| m.der[0])
                .derivative_of("x_M")
                .depends_on(POSE_RATE.to_vec())
                .unit("m/s")
                .describe("Time derivative of x_M (Model Exchange; equals dx_M)"),
            V::real("der(y_M)", 121, |m| m.der[1])
                .derivative_of("y_M")
                .depends_on(POSE_RATE.to_vec())
                .unit("m/s")
                .describe("Time derivative of y_M (Model Exchange; equals dy_M)"),
            V::real("der(theta)", 122, |m| m.der[2])
                .derivative_of("theta")
                .depends_on(YAW_RATE.to_vec())
                .unit("rad/s")
                .describe("Time derivative of theta (Model Exchange; equals dtheta)"),
            V::real("der(dphi_R)", 123, |m| m.der[3])
                .derivative_of("dphi_R")
                .depends_on(WHEEL_ACCEL.to_vec())
                .unit("rad/s2")
                .describe("Angular acceleration of the right wheel (docs/model.md §3)"),
            V::real("der(dphi_L)", 124, |m| m.der[4])
                .derivative_of("dphi_L")
                .depends_on(WHEEL_ACCEL.to_vec())
                .unit("rad/s2")
                .describe("Angular acceleration of the left wheel (docs/model.md §3)"),
            // Initial condition (docs/model.md §4).
            V::real("x_P0", 210, |m| m.initial.x_p0)
                .parameter(|m, v| m.initial.x_p0 = v, 0.5)
                .unit("m")
                .describe("Initial x of P; M starts at P0 - C (cos theta0, sin theta0)"),
            V::real("y_P0", 211, |m| m.initial.y_p0)
                .parameter(|m, v| m.initial.y_p0 = v, 0.0)
                .unit("m")
                .describe("Initial y of P"),
            V::real("theta0", 212, |m| m.initial.theta0)
                .parameter(|m, v| m.initial.theta0 = v, 0.1)
                .unit("rad")
                .describe("Initial heading"),
            V::real("dphi_R0", 213, |m| m.initial.dphi_r0)
                .parameter(|m, v| m.initial.dphi_r0 = v, 0.0)
                .unit("rad/s")
                .describe("Initial angular velocity of the right wheel"),
            V::real("dphi_L0", 214, |m| m.initial.dphi_l0)
                .parameter(|m, v| m.initial.dphi_l0 = v, 0.0)
                .unit("rad/s")
                .describe("Initial angular velocity of the left wheel"),
            // Scenario profiles (docs/model.md §4).
            V::integer("slip_profile", 220, |m| m.slip.kind)
                .parameter(|m, v| m.slip.kind = v, 1)
                .enumeration(&SLIP_PROFILE)
                .describe("Slip profile: 0 = none, 1 = the paper's (on for t > slip_onset)"),
            V::real("slip_onset", 221, |m| m.slip.onset)
                .parameter(|m, v| m.slip.onset = v, 2.0)
                .unit("s")
                .describe("The slip profile is on for t > slip_onset"),
            V::integer("disturbance_profile", 222, |m| m.disturbance.kind)
                .parameter(|m, v| m.disturbance.kind = v, 1)
                .enumeration(&DISTURBANCE_PROFILE)
                .describe("Disturbance profile: 0 = none, 1 = the paper's tau_d(t)"),
            V::real("slip_scale", 223, |m| m.slip.scale)
                .parameter(|m, v| m.slip.scale = v, 1.0)
                .describe("Multiplies the profile's slip velocities and accelerations"),
            V::real("disturbance_scale", 224, |m| m.disturbance.scale)
                .parameter(|m, v| m.disturbance.scale = v, 1.0)
                .describe("Multiplies the profile's disturbance torque"),
            // Sensor noise (beyond the paper; default off).
            V::real("noise_pos", 231, |m| m.noise_pos)
                .parameter(|m, v| m.noise_pos = v, 0.0)
                .min(0.0)
                .describe("Std dev of Gaussian noise on the measured x_M, y_M [m] and theta [rad]; one sample per communication step"),
            V::real("noise_rate", 232, |m| m.noise_rate)
                .parameter(|m, v| m.noise_rate = v, 0.0)
                .min(0.0)
                .describe("Std dev of Gaussian noise on dx_M, dy_M [m/s], dtheta, dphi_R, dphi_L [rad/s]"),
            V::integer("noise_seed", 233, |m| m.noise_seed)
                .parameter(|m, v| m.noise_seed = v, 1)
                .min(0.0)
                .describe("Seed of the ChaCha8 noise stream"),
            // Solver setting (docs/model.md §10).
            V::real("solver_step", 230, |m| m.solver_step)
                .parameter(|m, v| m.solver_step = v, 1e-4)
                .unit("s")
                .min(1e-9)
                .max(1.0)
                .describe("Largest internal RK4 substep; each communication step is split into equal substeps"),
            ],
            fmu_common::robot_parameters(200, ""),
        ]
        .into_iter()
        .flatten()
        .collect(),
    )
    .with_directional_derivatives()
});
