//! Regression: instance and FMU-state tags were the
//! same for both FMUs, so the controller's fmi2DoStep on a plant component
//! read plant memory as controller fields, and the controller's
//! fmi2SetFMUstate with a plant state panicked inside `clone_from` of a
//! garbage `Vec`. Both packaged libraries are loaded into this one process
//! and handed each other's pointers.

use crate::support;

use std::ffi::CString;
use std::ptr::null_mut;

use cosim_engine::archive::FmuArchive;

// The prototypes of fmi2FunctionTypes.h, as the master declares them.
use fmi_ctypes::fmi2::{
    fmi2DoStepTYPE as DoStep, fmi2EnterInitializationModeTYPE as OneArg,
    fmi2FreeFMUstateTYPE as FreeState, fmi2FreeInstanceTYPE as Free,
    fmi2GetFMUstateTYPE as GetState, fmi2InstantiateTYPE as Instantiate,
    fmi2SetFMUstateTYPE as SetState,
};
use fmi_ctypes::fmi2Component as Component;

struct Lib {
    _archive: FmuArchive,
    lib: libloading::Library,
    guid: CString,
}

impl Lib {
    fn open(id: &str) -> Lib {
        let archive = FmuArchive::open(&support::our_fmu(id)).unwrap();
        let so = archive.dir.join(format!("binaries/linux64/{id}.so"));
        // SAFETY: our own FMU library; its initializers are Rust's.
        let lib = unsafe { libloading::Library::new(&so) }.unwrap();
        let guid = CString::new(archive.description.guid.clone()).unwrap();
        Lib {
            _archive: archive,
            lib,
            guid,
        }
    }

    fn sym<T: Copy>(&self, name: &str) -> T {
        // SAFETY: the type matches the FMI 2.0 prototype of `name`.
        unsafe { *self.lib.get::<T>(name.as_bytes()).unwrap() }
    }

    /// An initialized instance (no logger: messages are dropped).
    fn initialized(&self) -> Component {
        let inst: Instantiate = self.sym("fmi2Instantiate");
        let enter: OneArg = self.sym("fmi2EnterInitializationMode");
        let exit: OneArg = self.sym("fmi2ExitInitializationMode");
        // SAFETY: valid C strings; a NULL callbacks pointer is accepted.
        unsafe {
            let c = inst(
                c"x".as_ptr(),
                1,
                self.guid.as_ptr(),
                c"".as_ptr(),
                std::ptr::null(),
                0,
                0,
            );
            assert!(!c.is_null());
            assert_eq!(enter(c), 0);
            assert_eq!(exit(c), 0);
            c
        }
    }
}

#[test]
fn handles_and_states_of_the_other_model_are_refused() {
    let plant = Lib::open("wmr_plant");
    let ctrl = Lib::open("wmr_controller");
    let (p, c) = (plant.initialized(), ctrl.initialized());
    let ctrl_step: DoStep = ctrl.sym("fmi2DoStep");
    let plant_step: DoStep = plant.sym("fmi2DoStep");
    let plant_get_state: GetState = plant.sym("fmi2GetFMUstate");
    let ctrl_set_state: SetState = ctrl.sym("fmi2SetFMUstate");
    let plant_free_state: FreeState = plant.sym("fmi2FreeFMUstate");
    // SAFETY: every pointer passed is a live object of one of the two
    // libraries; refusing the foreign ones is what is tested.
    unsafe {
        // Each model's step works on its own instance ...
        assert_eq!(plant_step(p, 0.0, 1e-3, 1), 0);
        assert_eq!(ctrl_step(c, 0.0, 1e-3, 1), 0);
        // ... and refuses the other model's (fmi2Error = 3).
        assert_eq!(ctrl_step(p, 1e-3, 1e-3, 1), 3);
        assert_eq!(plant_step(c, 1e-3, 1e-3, 1), 3);
        let mut state = null_mut();
        assert_eq!(plant_get_state(p, &mut state), 0);
        assert!(!state.is_null());
        assert_eq!(ctrl_set_state(c, state), 3);
        // Both instances still work.
        assert_eq!(plant_step(p, 1e-3, 1e-3, 1), 0);
        assert_eq!(ctrl_step(c, 1e-3, 1e-3, 1), 0);
        assert_eq!(plant_free_state(p, &mut state), 0);
        let plant_free: Free = plant.sym("fmi2FreeInstance");
        let ctrl_free: Free = ctrl.sym("fmi2FreeInstance");
        // Freeing with the other library's function is ignored.
        ctrl_free(p);
        plant_free(c);
        assert_eq!(plant_step(p, 2e-3, 1e-3, 1), 0);
        plant_free(p);
        ctrl_free(c);
    }
}
