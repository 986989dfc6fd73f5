//! Free-running integration of a group no one outside it feeds
//! ([`Settings::free_until`]): the integrator steps past communication
//! points and the members are shown each point from its dense output; what
//! a step past a point ended in waits in the integration (`ahead`) until
//! the points reach it.

use std::cell::RefCell;

use diffsol::VectorHost;

use crate::error::RunError;

use super::{
    master_error, solver_failed, Advance, Bridge, BridgeSlot, EventKind, Group, Integration,
    Outcome, SegmentEnd, Settings,
};

impl Group {
    /// Free-running integration to communication point `t1`: segments end
    /// at time events and at the run's `stop` only; the first step past
    /// `t1` leaves the integrator ahead, the members are shown `t1` from
    /// the dense output, and what the step ended in (an event, or nothing)
    /// waits in `st.ahead` until the points reach it.
    /// fmi2CompletedIntegratorStep is called where the members are left at
    /// a point (each communication point, and before each event), not at
    /// the steps between them: the FMUs never see their time go back past
    /// a completed step (FMPy's CVode driver does the same). A step event
    /// there starts the integration afresh from that point.
    pub(super) fn advance_free(
        bridge: &RefCell<Bridge>,
        slot: &BridgeSlot,
        st: &mut Integration,
        settings: &Settings,
        t1: f64,
        stop: f64,
    ) -> Result<Advance, RunError> {
        loop {
            if let Some(pending) = st.ahead {
                if st.t > t1 {
                    Self::show(bridge, st, settings, t1)?;
                    return Self::complete_shown(bridge, st, settings);
                }
                bridge.borrow_mut().set_point(st.t, &st.y)?;
                if st.t == t1 && matches!(pending, Outcome::Event(_)) {
                    // An event on the point: the point sees its left limit.
                    st.shown.0 = st.t;
                    st.shown.1.copy_from_slice(&st.y);
                    return Ok(Advance::Reached);
                }
                st.ahead = None;
                if let Some(done) = Self::settle(bridge, st, settings, pending)? {
                    return Ok(done);
                }
                continue;
            }
            if st.t >= t1 {
                return Ok(Advance::Reached);
            }
            let time_event = st.next_time_event().filter(|&te| te < stop);
            let (end, t_stop) =
                Self::stretch(bridge, slot, st, settings, time_event, stop, Some(t1))?;
            let outcome = match end {
                SegmentEnd::Terminated(member) => Outcome::Terminated(member),
                SegmentEnd::Event(kind) => Outcome::Event(kind),
                SegmentEnd::Reached if time_event == Some(t_stop) => {
                    Outcome::Event(EventKind::Time)
                }
                SegmentEnd::Reached | SegmentEnd::Passed => Outcome::Continue,
            };
            // Past the point, or an event on it: the point is shown first
            // (at the point, the values before the event: its left limit).
            if st.t > t1 || (st.t == t1 && outcome != Outcome::Continue) {
                st.ahead = Some(outcome);
                if st.t > t1 {
                    Self::show(bridge, st, settings, t1)?;
                    return Self::complete_shown(bridge, st, settings);
                }
                st.shown.0 = st.t;
                st.shown.1.copy_from_slice(&st.y);
                return Ok(Advance::Reached);
            }
            if let Some(done) = Self::settle(bridge, st, settings, outcome)? {
                return Ok(done);
            }
        }
    }

    /// At the integration's own time (the members there): the step
    /// completed, then the event it ended in handled. What ends the
    /// advance, if anything does.
    fn settle(
        bridge: &RefCell<Bridge>,
        st: &mut Integration,
        settings: &Settings,
        outcome: Outcome,
    ) -> Result<Option<Advance>, RunError> {
        let t = st.t;
        let terminated = |member| Ok(Some(Advance::Terminated { member, time: t }));
        let kind = match outcome {
            Outcome::Terminated(member) => return terminated(member),
            Outcome::Event(kind) => kind,
            Outcome::Continue => EventKind::Step,
        };
        let (step_event, terminate) = bridge.borrow_mut().complete(t)?;
        if let Some(member) = terminate {
            return terminated(member);
        }
        if outcome == Outcome::Continue && !step_event {
            return Ok(None);
        }
        match Self::handle_event(bridge, st, settings, kind)? {
            Some(member) => terminated(member),
            None => Ok(None),
        }
    }

    /// At a communication point the members are shown while the
    /// integrator is ahead: the step up to it completed. A step event there
    /// takes the integration back to the point (what the integrator did
    /// after it is dropped) and is handled.
    fn complete_shown(
        bridge: &RefCell<Bridge>,
        st: &mut Integration,
        settings: &Settings,
    ) -> Result<Advance, RunError> {
        let t1 = st.shown.0;
        let (step_event, terminate) = bridge.borrow_mut().complete(t1)?;
        if !step_event && terminate.is_none() {
            return Ok(Advance::Reached);
        }
        st.ahead = None;
        st.t = t1;
        st.y.copy_from_slice(&st.shown.1);
        let terminate = match terminate {
            Some(member) => Some(member),
            None => Self::handle_event(bridge, st, settings, EventKind::Step)?,
        };
        Ok(
            terminate.map_or(Advance::Reached, |member| Advance::Terminated {
                member,
                time: t1,
            }),
        )
    }

    /// Put the members at communication point `t1`, which the integrator's
    /// last step passed, with the states from its dense output.
    fn show(
        bridge: &RefCell<Bridge>,
        st: &mut Integration,
        settings: &Settings,
        t1: f64,
    ) -> Result<(), RunError> {
        st.shown.0 = t1;
        match &st.engine {
            // A time moved by a rounding error without a step: the states
            // are the integration's.
            _ if st.t - t1 <= 16.0 * f64::EPSILON * t1.abs().max(1.0) => {
                st.shown.1.copy_from_slice(&st.y)
            }
            Some(engine) => {
                let mut v = match st.v.take() {
                    Some(v) => v,
                    None => engine.y().clone(),
                };
                let r = engine.interpolate(t1, &mut v);
                st.shown.1.copy_from_slice(v.as_slice());
                st.v = Some(v);
                r.map_err(|e| solver_failed(settings.method, t1, e))?;
            }
            None => {
                return Err(master_error(
                    "integrator",
                    t1,
                    format!("no integrator step reaches {t1} s to interpolate from"),
                ))
            }
        }
        bridge.borrow_mut().set_point(t1, &st.shown.1)
    }
}
