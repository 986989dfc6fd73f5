//! Values the way users write them, on our FMUs of both FMI versions: an
//! Enumeration by its item's name or number, an Integer as an integral
//! float; what is refused names the items.

use crate::support;

use cosim_engine::{Overrides, Results, Scenario};
use support::*;

/// Example 1 for one second with these `--set` values, on the FMUs of that
/// FMI version.
fn example1(fmi: u32, set: &[&str]) -> Scenario {
    let ov = Overrides {
        stop_time: Some(1.0),
        set: set.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    };
    let mut s = example_with("example1-nn", &ov);
    if fmi == 3 {
        for (spec, path) in s.instances.iter().zip(s.fmu_paths.iter_mut()) {
            let id = if spec.name == "plant" {
                "wmr_plant"
            } else {
                "wmr_controller"
            };
            *path = our_fmu(&format!("fmi3/{id}"));
        }
    }
    s
}

fn run(fmi: u32, set: &[&str]) -> Result<Results, String> {
    let dir = tempfile::tempdir().unwrap();
    run_in(dir.path(), example1(fmi, set))
}

/// FMI 3.0 declares the controller's modes as Enumerations; FMI 2.0 keeps
/// them Integers (libcosim ignores FMI 2.0 Enumerations, see the README),
/// so there the number is the way, written as users write it.
#[test]
fn an_enumeration_is_set_by_its_item_name_or_number() {
    let by_number = run(3, &["controller.law=1"]).unwrap();
    let nn = run(3, &["controller.law=neuralNetwork"]).unwrap();
    for set in ["controller.law=feedbackLinearization", "controller.law=1.0"] {
        let r = run(3, &[set]).unwrap();
        assert_eq!(r.names, by_number.names, "{set}");
        assert_eq!(r.columns, by_number.columns, "{set}: not the same run");
    }
    // The names mean what they say: the laws differ.
    assert_ne!(nn.columns, by_number.columns);
    let two = run(2, &["controller.law=1"]).unwrap();
    assert_eq!(
        run(2, &["controller.law=1.0"]).unwrap().columns,
        two.columns
    );
    // Both versions run the same law from the same number (FMI 3.0 adds no
    // columns of its own to this record).
    assert_eq!(two.columns.len(), by_number.columns.len());
}

#[test]
fn a_value_that_is_no_item_is_refused_with_the_items() {
    for (set, why) in [
        ("controller.law=feedback", "names no item of its type"),
        ("controller.law=7", "is no item of its type"),
        ("controller.law=0.5", "is not a whole 32-bit number"),
        ("controller.trajectory=ellipse", "names no item of its type"),
    ] {
        let Err(e) = run(3, &[set]) else {
            panic!("{set}: accepted");
        };
        assert!(e.contains(why), "{set}: {e}");
        let items = if set.contains("law") {
            "its items are neuralNetwork = 0, feedbackLinearization = 1"
        } else {
            "its items are line = 0, circle = 1, external = 2"
        };
        if !set.ends_with("0.5") {
            assert!(e.contains(items), "{set}: {e}");
        }
    }
    // FMI 2.0's Integer takes no name.
    let Err(e) = run(2, &["controller.law=feedbackLinearization"]) else {
        panic!("a name for an Integer was accepted");
    };
    assert!(e.contains("does not fit its type Integer"), "{e}");
}

/// An item given by name travels through SSP as its value (SSP's Integer
/// parameter, what other tools read) and runs the same.
#[test]
fn an_item_name_is_exported_to_ssp_as_its_value() {
    let dir = tempfile::tempdir().unwrap();
    let s = example1(3, &["controller.law=feedbackLinearization"]);
    let (archives, conns) = cosim_engine::system::resolved_connections(&s).unwrap();
    let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
    let ssp = dir.path().join("named.ssp");
    cosim_engine::scenario::ssp::write_archive(&ssp, &s, &mds, &conns).unwrap();
    let mut back = Scenario::load(&ssp, &Overrides::default()).unwrap();
    let law = &back
        .instances
        .iter()
        .find(|i| i.name == "controller")
        .unwrap()
        .parameters["law"];
    assert_eq!(*law, cosim_engine::Value::Int(1));
    back.record_interval = None;
    let direct = run_in(dir.path(), s).unwrap();
    assert_eq!(run_in(dir.path(), back).unwrap().columns, direct.columns);
}
