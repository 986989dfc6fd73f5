//! Compiles the variadic FMI logger shim (csrc/logger.c): FMI 2.0 loggers
//! are printf-style variadic functions, which stable Rust cannot define.

fn main() {
    println!("cargo:rerun-if-changed=csrc/logger.c");
    cc::Build::new()
        .file("csrc/logger.c")
        .warnings(true)
        .compile("harness_logger");
}
