//! The planner's unit tests.
use super::*;

/// A model description with inputs `u*`, outputs `y*` and the given
/// dependencies (`None` = attribute absent).
pub(crate) fn md(inputs: &[&str], outputs: &[(&str, Option<&[&str]>)]) -> ModelDescription {
    let mut xml = String::from(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\">\
         <CoSimulation modelIdentifier=\"m\"/><ModelVariables>",
    );
    let mut vr = 0;
    for i in inputs {
        xml += &format!("<ScalarVariable name=\"{i}\" valueReference=\"{vr}\" causality=\"input\"><Real start=\"0\"/></ScalarVariable>");
        vr += 1;
    }
    for (o, _) in outputs {
        xml += &format!("<ScalarVariable name=\"{o}\" valueReference=\"{vr}\" causality=\"output\"><Real/></ScalarVariable>");
        vr += 1;
    }
    xml += "</ModelVariables><ModelStructure><Outputs>";
    for (k, (_, deps)) in outputs.iter().enumerate() {
        let idx = inputs.len() + k + 1;
        match deps {
            None => xml += &format!("<Unknown index=\"{idx}\"/>"),
            Some(d) => {
                let list: Vec<String> = d
                    .iter()
                    .map(|n| (inputs.iter().position(|i| i == n).unwrap() + 1).to_string())
                    .collect();
                xml += &format!(
                    "<Unknown index=\"{idx}\" dependencies=\"{}\"/>",
                    list.join(" ")
                );
            }
        }
    }
    xml += "</Outputs></ModelStructure></fmiModelDescription>";
    model_description::from_xml(&xml).unwrap()
}

pub(crate) fn conn(mds: &[(&str, &ModelDescription)], from: &str, to: &str) -> Connection {
    let find = |s: &str| {
        let (i, v) = s.split_once('.').unwrap();
        let inst = mds.iter().position(|(n, _)| *n == i).unwrap();
        VarRef {
            inst,
            var: mds[inst]
                .1
                .variables()
                .iter()
                .position(|x| x.name == v)
                .unwrap(),
        }
    };
    Connection {
        from: find(from),
        to: find(to),
        transform: None,
    }
}

/// Plan instances of these (name, description) pairs, feedthrough as declared.
pub(crate) fn instances<'a>(mds: &[(&'a str, &'a ModelDescription)]) -> Vec<PlanInstance<'a>> {
    mds.iter()
        .map(|&(name, md)| PlanInstance {
            name,
            md,
            feedthrough: None,
        })
        .collect()
}

fn describe(p: &Plan, inst: &[&str]) -> Vec<String> {
    p.actions
        .iter()
        .map(|a| {
            format!(
                "{:?} {} {:?}",
                a.kind,
                inst[a.inst],
                a.slots
                    .iter()
                    .map(|&s| p.slots[s].name.clone())
                    .collect::<Vec<_>>()
            )
        })
        .collect()
}

#[test]
fn plant_without_feedthrough_feeds_first_and_torques_are_set_last() {
    // Declared second, evaluated first: the plant has no feedthrough.
    let ctrl = md(&["x"], &[("tau", Some(&["x"])), ("norm", Some(&[]))]);
    let plant = md(&["tau"], &[("x", Some(&[]))]);
    let mds = [("ctrl", &ctrl), ("plant", &plant)];
    let inst = instances(&mds);
    let c = [
        conn(&mds, "plant.x", "ctrl.x"),
        conn(&mds, "ctrl.tau", "plant.tau"),
    ];
    let p = plan(&inst, &c).unwrap();
    assert_eq!(
        describe(&p, &["ctrl", "plant"]),
        vec![
            "Get plant [\"plant.x\"]",
            "Set ctrl [\"plant.x\"]",
            "Get ctrl [\"ctrl.tau\", \"ctrl.norm\"]",
            "Set plant [\"ctrl.tau\"]",
        ]
    );
}

/// The paper's loop in miniature with an output of each side that feeds
/// nothing (ctrl.norm, plant.spare).
fn ctrl_plant_with_spares() -> Plan {
    let ctrl = md(&["x"], &[("tau", Some(&["x"])), ("norm", Some(&[]))]);
    let plant = md(&["tau"], &[("x", Some(&[])), ("spare", Some(&[]))]);
    let mds = [("ctrl", &ctrl), ("plant", &plant)];
    let c = [
        conn(&mds, "plant.x", "ctrl.x"),
        conn(&mds, "ctrl.tau", "plant.tau"),
    ];
    plan(&instances(&mds), &c).unwrap()
}

/// Outputs nobody reads (not connected, not recorded) are not read;
/// recording one keeps its read.
#[test]
fn unused_outputs_are_not_read() {
    let mut p = ctrl_plant_with_spares();
    let mut q = p.clone();
    p.drop_unused_reads(&[]);
    assert_eq!(
        describe(&p, &["ctrl", "plant"]),
        vec![
            "Get plant [\"plant.x\"]",
            "Set ctrl [\"plant.x\"]",
            "Get ctrl [\"ctrl.tau\"]",
            "Set plant [\"ctrl.tau\"]",
        ]
    );
    let norm = q.slot("ctrl.norm").unwrap();
    q.drop_unused_reads(&[norm]);
    assert_eq!(
        describe(&q, &["ctrl", "plant"])[2],
        "Get ctrl [\"ctrl.tau\", \"ctrl.norm\"]"
    );
    let vrs: Vec<u32> = q.actions[2].vrs.clone();
    assert_eq!(vrs.len(), 2, "values and slots stay paired");
}

/// A Get of a coupling output and a recorded-only one is split in its
/// place: the coupling part first, the record-only part (read at rows
/// only) right after it; a loop's block moves with the actions before it.
#[test]
fn record_only_reads_are_split_off_in_place() {
    let mut p = ctrl_plant_with_spares();
    let norm = p.slot("ctrl.norm").unwrap();
    let spare = p.slot("plant.spare").unwrap();
    p.drop_unused_reads(&[norm, spare]);
    p.split_record_reads();
    assert_eq!(
        describe(&p, &["ctrl", "plant"]),
        vec![
            "Get plant [\"plant.x\"]",
            "Get plant [\"plant.spare\"]",
            "Set ctrl [\"plant.x\"]",
            "Get ctrl [\"ctrl.tau\"]",
            "Get ctrl [\"ctrl.norm\"]",
            "Set plant [\"ctrl.tau\"]",
        ]
    );
    let only: Vec<bool> = p.actions.iter().map(|a| a.record_only).collect();
    assert_eq!(only, [false, true, false, false, true, false]);
    // A loop: its members are never record-only, and its block keeps its
    // actions.
    let g = md(&["u"], &[("y", Some(&["u"])), ("z", Some(&[]))]);
    let mds = [("g1", &g), ("g2", &g)];
    let inst = instances(&mds);
    let c = [conn(&mds, "g1.y", "g2.u"), conn(&mds, "g2.y", "g1.u")];
    let mut p = plan(&inst, &c).unwrap();
    let z = p.slot("g1.z").unwrap();
    p.drop_unused_reads(&[z]);
    let block: Vec<String> = {
        let b = &p.loops[0];
        describe(&p, &["g1", "g2"])[b.start..b.end].to_vec()
    };
    p.split_record_reads();
    let b = &p.loops[0];
    assert_eq!(describe(&p, &["g1", "g2"])[b.start..b.end].to_vec(), block);
    assert!(p.actions.iter().any(|a| a.record_only && a.slots == [z]));
}

/// Two feedthrough outputs feeding each other: one block, torn at one of
/// them, after a read of the torn output (the first guess); the block's
/// actions repeat each input's Set.
#[test]
fn an_algebraic_loop_is_a_block_torn_at_one_output() {
    let a = md(&["u"], &[("y", None)]);
    let b = md(&["u"], &[("y", Some(&["u"]))]);
    let mds = [("a", &a), ("b", &b)];
    let inst = instances(&mds);
    let c = [conn(&mds, "a.y", "b.u"), conn(&mds, "b.y", "a.u")];
    let p = plan(&inst, &c).unwrap();
    assert_eq!(p.loops.len(), 1);
    let l = &p.loops[0];
    assert_eq!(p.describe_loop(l), "a.y, b.y (torn at a.y)");
    assert!(l.real);
    assert_eq!(
        describe(&p, &["a", "b"]),
        [
            "Get a [\"a.y\"]",
            "Set b [\"a.y\"]",
            "Get b [\"b.y\"]",
            "Set a [\"b.y\"]",
            "Get a [\"a.y\"]",
        ]
    );
    assert_eq!((l.start, l.end), (1, 5));
    // Dropping reads keeps the block where its actions are.
    let mut q = p.clone();
    q.drop_unused_reads(&[]);
    assert_eq!((q.loops[0].start, q.loops[0].end), (1, 5));
}

/// Two instances that feed each other through different variables
/// without a variable-level loop: the instance graph is cyclic, so the
/// plan interleaves per variable.
#[test]
fn interleaved_plan_when_only_instances_form_a_cycle() {
    let a = md(&["u1", "u2"], &[("y1", Some(&[])), ("y2", Some(&["u2"]))]);
    let b = md(&["v"], &[("z", Some(&["v"]))]);
    let mds = [("a", &a), ("b", &b)];
    let inst = instances(&mds);
    let c = [conn(&mds, "a.y1", "b.v"), conn(&mds, "b.z", "a.u2")];
    let p = plan(&inst, &c).unwrap();
    assert_eq!(
        describe(&p, &["a", "b"]),
        vec![
            "Get a [\"a.y1\"]",
            "Set b [\"a.y1\"]",
            "Get b [\"b.z\"]",
            "Set a [\"b.z\"]",
            "Get a [\"a.y2\"]",
        ]
    );
}
