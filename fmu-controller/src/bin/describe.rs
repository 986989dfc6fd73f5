//! Writes `modelDescription.xml` and `documentation/index.html` of
//! `wmr_controller` into the folder given as the only argument (used by
//! `cargo xtask fmu`).

fn main() {
    fmu_common::describe_main::<wmr_controller::ControllerFmu>();
}
