//! FMI 2.0: the exported functions' bodies ([`functions`]), the macro that
//! exports them ([`crate::export_fmu!`], in `exports.rs`) and the
//! description ([`xml`]). Nothing here is imported by [`crate::fmi3`].

mod exports;
pub mod functions;
pub mod xml;
