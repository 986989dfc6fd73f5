//! The built-in scenarios: the paper's two examples with both laws,
//! embedded in the binary (the same files are in `harness/scenarios/` for
//! users to copy). Their FMUs are found on the FMU search path.

/// (name, TOML text).
pub const BUILTINS: &[(&str, &str)] = &[
    ("example1-nn", include_str!("../scenarios/example1-nn.toml")),
    ("example1-fl", include_str!("../scenarios/example1-fl.toml")),
    ("example2-nn", include_str!("../scenarios/example2-nn.toml")),
    ("example2-fl", include_str!("../scenarios/example2-fl.toml")),
];

/// The paper's loop in continuous time (both FMUs as Model Exchange, one
/// group), run by the main job beside the 1 ms co-simulation; the file in
/// `harness/scenarios/model-exchange/`.
pub const CONTINUOUS: &str = include_str!("../scenarios/model-exchange/example1-me.toml");

/// The TOML of a built-in scenario.
pub fn get(name: &str) -> Option<&'static str> {
    BUILTINS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The first description line of a built-in, for `list-builtins`.
pub fn summary(text: &str) -> String {
    text.lines()
        .find_map(|l| l.strip_prefix("description = "))
        .map(|d| d.trim_matches('"').to_string())
        .unwrap_or_default()
}
