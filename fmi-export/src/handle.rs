//! What an importer holds as `fmi2Component`: a small header that is only
//! ever read through shared references (tag, busy flag, a logger for
//! refusals) in front of the [`Instance`], which is borrowed mutably only
//! while the busy flag is held — the borrow flag that makes re-entrant
//! calls (from the importer's logger callback, or from a second thread)
//! refusable instead of undefined behaviour.
//!
//! What is and is not caught about handles:
//!
//! - a NULL, misaligned, foreign (another model's, another build's) or
//!   freed-and-not-reused pointer: refused by the tag, which is read alone
//!   (8 bytes, after an alignment check) before anything else;
//! - a call while another call into the same instance is running (from the
//!   importer's logger callback, or from a second thread while the first
//!   call is inside): refused with a log line, `fmi2FreeInstance` deferred
//!   until that call returns;
//! - **not** caught: `fmi2FreeInstance` on one thread racing a call on
//!   another thread. The second thread may read the tag just before the
//!   free overwrites it and then use freed memory (a check-then-act race
//!   that only an indirection table with a lock on every call could close).
//!   The standard does not allow it either: an instance is used from one
//!   thread at a time (FMI 2.0 §2.1.5, FMI 3.0 §2.1.4), and not after it
//!   is freed;
//! - a pointer to memory that is not mapped at all: it crashes the process
//!   when its tag is read, as any C library would (there is no portable way
//!   to test a pointer for readability);
//! - a handle freed and its memory reused by a new instance of the *same*
//!   model: **not** caught — the new instance answers. The C API has no
//!   room for a generation counter without an indirection table, and
//!   importers must not use freed handles anyway (FMI 2.0 §2.1.5).
//!
//! FMU states are owned by the instance that made them and are recognised
//! by membership in its list (never by reading the pointer), so a stray,
//! freed or foreign state pointer is refused without touching its memory,
//! and states still outstanding at `fmi2FreeInstance` are freed with it.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use crate::ffi::{fmi2Component, fmi2Status};
use crate::instance::Instance;
use crate::logger::Logger;
use crate::model::FmuModel;

/// Salts that make the instance tag of a model differ from every other
/// model's (the table's tag is a hash of the GUID).
const INSTANCE_SALT: u64 = 0x574d_525f_464d_5532; // "WMR_FMU2"
const DEAD_TAG: u64 = 0xdead_dead_dead_dead;

/// The tag of live instances of model `M`.
pub(crate) fn instance_tag<M: FmuModel>() -> u64 {
    let t = M::table().tag() ^ INSTANCE_SALT;
    // Never the dead tag, whatever the GUID hashes to.
    if t == DEAD_TAG {
        !t
    } else {
        t
    }
}

/// `repr(C)` with the tag first: [`Handle::from_component`] reads the tag
/// alone before trusting a pointer.
#[repr(C)]
pub(crate) struct Handle<M: FmuModel> {
    tag: u64,
    busy: AtomicBool,
    free_requested: AtomicBool,
    /// The call that holds the busy flag, for the refusal message.
    running: Mutex<&'static str>,
    /// A copy of the instance's logger, usable while the instance is
    /// borrowed (warnings and errors are always on).
    alarm: Logger,
    inst: UnsafeCell<Instance<M>>,
}

/// [`Handle::enter`] refused the call: another call into the instance has
/// not returned (the refusal is logged).
pub(crate) struct Busy;

impl<M: FmuModel> Handle<M> {
    /// Box a new instance and return the pointer the importer will hold.
    pub(crate) fn create(inst: Instance<M>) -> fmi2Component {
        let alarm = inst.logger.clone();
        let h = Box::new(Handle {
            tag: instance_tag::<M>(),
            busy: AtomicBool::new(false),
            free_requested: AtomicBool::new(false),
            running: Mutex::new(""),
            alarm,
            inst: UnsafeCell::new(inst),
        });
        Box::into_raw(h).cast()
    }

    /// The handle behind a component pointer, if it is a live one of model `M`.
    ///
    /// # Safety
    /// `c` must be NULL or point to at least 8 readable bytes (a pointer the
    /// importer got from our `fmi2Instantiate`, or best effort anything
    /// else: the tag refuses it).
    pub(crate) unsafe fn from_component<'a>(c: fmi2Component) -> Option<&'a Handle<M>> {
        let p = c as *const Handle<M>;
        let ok = !p.is_null()
            && (p as usize).is_multiple_of(align_of::<Handle<M>>())
            // SAFETY: aligned and non-NULL; the caller promises 8 readable
            // bytes. Only the tag is read before the pointer is trusted.
            && unsafe { std::ptr::addr_of!((*p).tag).read() } == instance_tag::<M>();
        // SAFETY: the tag says this is a live handle of model `M`; handles
        // are only read through shared references (mutation goes through
        // atomics and the UnsafeCell under the busy flag).
        ok.then(|| unsafe { &*p })
    }

    /// Take the busy flag for `func`. The returned borrow is the only
    /// reference to the instance until [`Handle::leave`].
    ///
    /// # Safety
    /// `self` must be a live handle; the `&mut` must not outlive `leave`.
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn enter(&self, func: &'static str) -> Result<&mut Instance<M>, Busy> {
        if self.busy.swap(true, Ordering::Acquire) {
            let running = self
                .running
                .try_lock()
                .map(|r| *r)
                .unwrap_or("another call");
            self.alarm.log(
                fmi2Status::Error,
                &format!(
                    "{func}: refused: {running} of this instance has not returned yet (a call \
                     from inside a callback, or from a second thread at the same time)"
                ),
            );
            return Err(Busy);
        }
        if let Ok(mut r) = self.running.lock() {
            *r = func;
        }
        // SAFETY: the busy flag was free and is now ours: no other borrow of
        // the instance exists until `leave` clears it.
        Ok(unsafe { &mut *self.inst.get() })
    }

    /// Give the busy flag back; carry out a free that was requested meanwhile.
    /// Takes the raw pointer, not `&self`: the handle may be freed here, and
    /// no reference to it may be live (as an argument) while that happens.
    ///
    /// # Safety
    /// `c` is a live handle whose busy flag the caller took with `enter`,
    /// and the instance borrow from `enter` is no longer used. Nothing
    /// obtained from `c` may be used afterwards (it may have been freed).
    pub(crate) unsafe fn leave(c: fmi2Component) {
        // SAFETY: live handle (caller's contract); a shared borrow that ends
        // before any free.
        let free = unsafe { &*(c as *const Handle<M>) }
            .free_requested
            .load(Ordering::Acquire);
        if free {
            // SAFETY: we still hold the busy flag; nobody else can be inside.
            unsafe { Self::destroy(c) };
        } else {
            // SAFETY: as above.
            unsafe { &*(c as *const Handle<M>) }
                .busy
                .store(false, Ordering::Release);
        }
    }

    /// `fmi2FreeInstance`: free now, or after the running call returns when
    /// it is called from inside that call (deferred, with a log line).
    ///
    /// # Safety
    /// As for [`Handle::from_component`].
    pub(crate) unsafe fn free(c: fmi2Component) {
        // SAFETY: forwarded contract.
        let Some(h) = (unsafe { Self::from_component(c) }) else {
            return;
        };
        if h.busy.swap(true, Ordering::Acquire) {
            if !h.free_requested.swap(true, Ordering::AcqRel) {
                let running = h.running.try_lock().map(|r| *r).unwrap_or("another call");
                h.alarm.log(
                    fmi2Status::Warning,
                    &format!(
                        "fmi2FreeInstance: called while {running} of this instance is running; \
                         the instance is freed when that call returns"
                    ),
                );
            }
            return;
        }
        // SAFETY: the busy flag is ours.
        unsafe { Self::destroy(c) };
    }

    /// Mark dead, free the outstanding FMU states and the instance.
    ///
    /// # Safety
    /// The caller holds the busy flag of the live handle `c`; no reference
    /// into it is used afterwards.
    unsafe fn destroy(c: fmi2Component) {
        let p = c as *mut Handle<M>;
        // SAFETY: `p` is a live handle we hold exclusively (busy flag); the
        // tag is written before the memory is released so that a later call
        // with the stale pointer (while the memory is not yet reused) is
        // refused.
        unsafe {
            std::ptr::addr_of_mut!((*p).tag).write(DEAD_TAG);
            let boxed = Box::from_raw(p);
            let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
                let mut h = boxed;
                h.inst.get_mut().free_states();
                drop(h);
            }));
        }
    }
}
