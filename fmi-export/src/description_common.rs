//! What both description writers share: the SI decomposition of the units
//! a variable may declare, and the provenance they write (how the binary
//! was built, when the description was generated).

use model_description as md;

/// The SI decomposition of every unit a variable may declare. A unit missing
/// here is a bug in the model table, caught by `describe`'s callers' tests.
pub fn base_unit(unit: &str) -> Option<md::BaseUnit> {
    let b = |kg, m, s, rad| md::BaseUnit {
        kg,
        m,
        s,
        rad,
        ..Default::default()
    };
    Some(match unit {
        "m" => b(0, 1, 0, 0),
        "s" => b(0, 0, 1, 0),
        "rad" => b(0, 0, 0, 1),
        "kg" => b(1, 0, 0, 0),
        "kg.m2" => b(1, 2, 0, 0),
        "N.m" => b(1, 2, -2, 0),
        "m/s" => b(0, 1, -1, 0),
        "m/s2" => b(0, 1, -2, 0),
        "rad/s" => b(0, 0, -1, 1),
        "rad/s2" => b(0, 0, -2, 1),
        "1/s" => b(0, 0, -1, 0),
        _ => return None,
    })
}

/// How the binary beside this description was built, as `xtask` tells the
/// describe program (`WMR_FMU_BUILD`), e.g. "x86_64-linux-gnu, glibc 2.17
/// symbol versions (linked by zig)"; a plain development build says so.
pub fn build_info() -> String {
    std::env::var("WMR_FMU_BUILD").unwrap_or_else(|_| "native development build".into())
}

/// The systems the binary loads on, for the documentation page.
pub(crate) fn loads_on() -> String {
    std::env::var("WMR_FMU_LOADS_ON").unwrap_or_else(|_| {
        "the machine it was built on (a native development build: it needs that \
         machine's glibc or newer)"
            .into()
    })
}

/// `generationDateAndTime`: `SOURCE_DATE_EPOCH` (seconds, for reproducible
/// builds) when set, else now; ISO 8601 in UTC.
pub fn generation_date_and_time() -> String {
    let when = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
        .map(|secs| std::time::UNIX_EPOCH + std::time::Duration::from_secs(secs))
        .unwrap_or_else(std::time::SystemTime::now);
    humantime::format_rfc3339_seconds(when).to_string()
}
