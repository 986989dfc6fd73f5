//! Compiles the variadic FMI logger shim (csrc/logger.c).

fn main() {
    println!("cargo:rerun-if-changed=csrc/logger.c");
    cc::Build::new()
        .file("csrc/logger.c")
        .warnings(true)
        .compile("harness_logger");
}
