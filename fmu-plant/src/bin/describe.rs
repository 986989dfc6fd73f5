//! Writes `modelDescription.xml` and `documentation/index.html` of
//! `wmr_plant` into the folder given as the only argument (used by
//! `cargo xtask fmu`).

fn main() {
    let Some(dir) = std::env::args_os().nth(1) else {
        eprintln!("usage: wmr_plant-describe OUTPUT_DIR");
        std::process::exit(2);
    };
    if let Err(e) = fmi2_export::write_description::<wmr_plant::PlantFmu>(dir.as_ref()) {
        eprintln!(
            "wmr_plant-describe: cannot write to {}: {e}",
            dir.to_string_lossy()
        );
        std::process::exit(1);
    }
}
