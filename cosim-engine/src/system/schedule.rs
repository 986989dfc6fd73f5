//! When each instance steps: multi-rate step multiples, checked against
//! the timeline and the FMUs (`step_multiple` in the scenario), and the
//! step of its own an instance takes at a base step (`run`'s loop).

use model_description::ModelDescription;

use crate::error::{fail, Result};
use crate::fmu::slave::Interface;
use crate::scenario::Scenario;
use crate::timeline::Timeline;

/// Each instance's step multiple (multi-rate; 1 unless the scenario says
/// otherwise), checked: a whole number ≥ 1, Co-Simulation only, and an
/// instance whose last step of its own is shorter (the run's steps are not
/// a multiple of it, or the run ends with a shorter step) must handle
/// variable communication steps.
pub(super) fn step_multiples(
    s: &Scenario,
    mds: &[&ModelDescription],
    interfaces: &[Interface],
    timeline: &Timeline,
) -> Result<Vec<u64>> {
    s.instances
        .iter()
        .zip(mds)
        .zip(interfaces)
        .map(|((i, md), f)| {
            let Some(m) = i.step_multiple else {
                return Ok(1);
            };
            if m == 0 {
                fail!(
                    Scenario,
                    "instance {}: step_multiple must be a whole number of base steps, at least 1",
                    i.name
                );
            }
            if *f == Interface::ModelExchange && m != 1 {
                fail!(
                    Scenario,
                    "instance {}: step_multiple applies to Co-Simulation instances; a Model \
                     Exchange instance is integrated by the master, not stepped",
                    i.name
                );
            }
            let uneven = !timeline.steps.is_multiple_of(m) || timeline.has_short_last_step();
            let variable = md
                .co_simulation
                .as_ref()
                .is_some_and(|c| c.can_handle_variable_communication_step_size);
            if m > 1 && uneven && !variable {
                fail!(
                    Scenario,
                    "instance {}: with step_multiple = {m} its last step is shorter ({} base \
                     steps are not a multiple of {m}), but it cannot handle variable \
                     communication steps",
                    i.name,
                    timeline.steps
                );
            }
            Ok(m)
        })
        .collect()
}

/// Multi-rate: an instance with step multiple `m` steps at base step `k`
/// (at `t`, the base step being `hk`) when k is a multiple of m, over m
/// base steps (to the stop time at the end); `None` in between.
pub(super) fn own_step(
    tl: &crate::timeline::Timeline,
    m: u64,
    k: u64,
    t: f64,
    hk: f64,
) -> Option<f64> {
    if !k.is_multiple_of(m) {
        None
    } else if m == 1 {
        Some(hk)
    } else if k + m <= tl.full {
        Some(tl.step * m as f64)
    } else {
        Some(tl.stop - t)
    }
}
