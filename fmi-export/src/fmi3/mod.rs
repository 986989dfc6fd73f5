//! FMI 3.0: the exported functions' bodies ([`functions`]), the macros
//! that export them ([`crate::export_fmu3!`], in `exports.rs`) and the
//! description ([`xml`]). It shares with FMI 2.0 only what sits below
//! both (`shared`, the instance, the table), never `crate::fmi2`.

mod exports;
pub mod functions;
pub mod xml;
