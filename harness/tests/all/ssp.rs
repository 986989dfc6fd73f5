//! SSP: scenarios exported as `.ssp` archives run the same as the scenario
//! itself; `.ssd` files shaped like other tools' are read and run.

use crate::support;

use cosim_engine::system::resolved_connections;
use cosim_engine::Results;
use cosim_engine::{Overrides, Scenario};
use support::*;

fn run(dir: &std::path::Path, s: Scenario) -> Results {
    run_in(dir, s).unwrap()
}

fn example(stop: f64) -> Scenario {
    let ov = Overrides {
        stop_time: Some(stop),
        set: vec!["controller.K1=5.5".into()],
        ..Default::default()
    };
    builtin_with("example1-nn", &ov)
}

/// The record interval and the metrics survive an SSP
/// round trip (they travel in this master's own annotation).
#[test]
fn record_interval_and_metrics_survive_the_ssp_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let s = builtin_with("example1-nn", &Overrides::default());
    assert_eq!(s.record_interval, Some(0.01));
    let (archives, conns) = resolved_connections(&s).unwrap();
    let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
    let ssp = dir.path().join("e.ssp");
    cosim_engine::scenario::ssp::write_archive(&ssp, &s, &mds, &conns).unwrap();
    let back = Scenario::load(&ssp, &Overrides::default()).unwrap();
    assert_eq!(back.record_interval, Some(0.01));
    assert_eq!(back.metrics, s.metrics);
    assert!(back.metrics.is_some());
}

#[test]
fn an_exported_ssp_runs_exactly_like_its_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let s = example(2.0);
    let direct = run(dir.path(), s.clone());
    let (archives, conns) = resolved_connections(&s).unwrap();
    let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
    assert_eq!(conns.len(), 10, "8 measurements + 2 torques");
    let ssp = dir.path().join("example.ssp");
    cosim_engine::scenario::ssp::write_archive(&ssp, &s, &mds, &conns).unwrap();
    let from_ssp = Scenario::load(&ssp, &Overrides::default()).unwrap();
    assert_eq!((from_ssp.stop_time, from_ssp.step), (2.0, 0.001));
    assert!(
        from_ssp.instances[1].parameters.contains_key("K1"),
        "parameter bindings kept"
    );
    let via_ssp = run(dir.path(), from_ssp);
    assert_eq!(direct.names, via_ssp.names);
    assert_eq!(direct.columns, via_ssp.columns, "bit-identical through SSP");

    // The unpacked .ssd reads the same.
    let unpacked = dir.path().join("unpacked");
    cosim_engine::archive::extract(&ssp, &unpacked).unwrap();
    let from_ssd =
        Scenario::load(&unpacked.join("SystemStructure.ssd"), &Overrides::default()).unwrap();
    assert_eq!(run(dir.path(), from_ssd).columns, direct.columns);
}

#[test]
fn an_ssd_written_by_another_tool_runs() {
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("resources");
    std::fs::create_dir_all(&res).unwrap();
    gain_fmu(&res, "gain", &Gain::default());
    let ssd = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
    name="chain" version="1.0">
  <ssd:System name="chain">
    <ssd:Elements>
      <ssd:Component name="a" type="application/x-fmu-sharedlibrary" source="resources/gain.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="a">
            <ssv:Parameters>
              <ssv:Parameter name="k"><ssv:Real value="0.5"/></ssv:Parameter>
              <ssv:Parameter name="u"><ssv:Real value="1.5"/></ssv:Parameter>
            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" type="application/x-fmu-sharedlibrary" source="resources/gain.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>
    </ssd:Connections>
    <ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations/></ssc:Annotation></ssd:Annotations>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.5"/>
</ssd:SystemStructureDescription>
"#;
    let path = dir.path().join("chain.ssd");
    std::fs::write(&path, ssd).unwrap();
    let err = Scenario::load(&path, &Overrides::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no fixed step") && err.contains("--step"),
        "{err}"
    );
    let s = Scenario::load(
        &path,
        &Overrides {
            step: Some(0.1),
            ..Default::default()
        },
    )
    .unwrap();
    let r = run(dir.path(), s);
    assert!(r.column("a.y").unwrap().iter().all(|&y| y == 0.75));
    assert!(r.column("b.y").unwrap().iter().all(|&y| y == 1.5));
    assert_eq!(r.time().len(), 6);
}

#[test]
fn export_ssp_and_run_it_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ssp = d.join("e2.ssp");
    let out = harness(
        &[
            "export-ssp",
            "--builtin",
            "example2-fl",
            "--out",
            ssp.to_str().unwrap(),
        ],
        d,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("2 components, 10 connections"));
    let o = d.join("run");
    let out = harness(
        &[
            "-q",
            "run",
            ssp.to_str().unwrap(),
            "--stop",
            "1",
            "--out",
            o.to_str().unwrap(),
            "--no-plots",
        ],
        d,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let r = Results::read(&o.join("results.csv")).unwrap();
    // The built-in's record interval (0.01 s) travels in the SSP.
    assert_eq!(r.time().len(), 101);
    std::fs::write(d.join("bad.ssp"), b"not a zip").unwrap();
    let out = harness(&["run", d.join("bad.ssp").to_str().unwrap()], d);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("not a valid zip archive"),
        "{}",
        stderr(&out)
    );
}

/// Regression: exporting a Model Exchange scenario wrote an SSP that ran
/// as 10 ms Co-Simulation without a word (final error 0.0059 instead of
/// 0.0065). Interface, integrator, tolerances, feedthrough assertions and
/// the recorded columns now travel in this master's annotation, and the
/// run from the SSP equals the run from the TOML.
#[test]
fn export_ssp_keeps_the_model_exchange_settings() {
    let dir = tempfile::tempdir().unwrap();
    let toml = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/model-exchange/example1-me.toml");
    let ov = Overrides {
        stop_time: Some(0.5),
        ..Default::default()
    };
    let mut s = Scenario::load(&toml, &ov).unwrap();
    s.solver.max_step = Some(0.05);
    s.instances[1].direct_feedthrough = Some(true);
    s.record = Some(vec![
        cosim_engine::Endpoint::parse("controller.pos_error").unwrap(),
        cosim_engine::Endpoint::parse("plant.x_P").unwrap(),
    ]);
    let (archives, conns) = resolved_connections(&s).unwrap();
    let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
    let ssp = dir.path().join("me.ssp");
    cosim_engine::scenario::ssp::write_archive(&ssp, &s, &mds, &conns).unwrap();
    let back = Scenario::load(&ssp, &Overrides::default()).unwrap();
    let interfaces = |s: &Scenario| {
        s.instances
            .iter()
            .map(|i| (i.interface.clone(), i.direct_feedthrough))
            .collect::<Vec<_>>()
    };
    assert_eq!(interfaces(&back), interfaces(&s));
    assert_eq!(back.solver, s.solver);
    assert_eq!(back.record, s.record);
    let (a, b) = (run(dir.path(), s), run(dir.path(), back));
    assert_eq!(a.names, b.names);
    assert_eq!(a.columns, b.columns, "the SSP runs as the scenario does");
    // The command line still wins over the annotation.
    let ov = Overrides {
        solver: Some("bdf".into()),
        ..Default::default()
    };
    let cli = Scenario::load(&ssp, &ov).unwrap();
    assert_eq!(cli.solver.method.name(), "bdf");
}

/// Unit definitions for the gain's N.m and a kN.m input (FMI 2.0 §2.2.2).
const KILO: &[(&str, &str)] = &[
    (
        "  <!-- y takes its unit",
        "  <UnitDefinitions>\n    <Unit name=\"N.m\"><BaseUnit kg=\"1\" m=\"2\" s=\"-2\"/></Unit>\n    <Unit name=\"kN.m\"><BaseUnit kg=\"1\" m=\"2\" s=\"-2\" factor=\"1000\"/></Unit>\n    <Unit name=\"s\"><BaseUnit s=\"1\"/></Unit>\n  </UnitDefinitions>\n  <!-- y takes its unit",
    ),
    ("<Real start=\"0\" unit=\"N.m\"/>", "<Real start=\"0\" unit=\"kN.m\"/>"),
];

/// Two gains in a chain, `a.y` (= 2 · 1.5 = 3 N·m) feeding `b.u` through
/// the connection given.
fn chain(d: &std::path::Path, connection: &str, b_units: &[(&str, &str)]) -> std::path::PathBuf {
    let a = gain_fmu(
        d,
        "ga",
        &Gain {
            xml_replace: &KILO[..1],
            ..Default::default()
        },
    );
    let b = gain_fmu(
        d,
        "gb",
        &Gain {
            xml_replace: b_units,
            ..Default::default()
        },
    );
    scenario(
        d,
        "chain.toml",
        &format!(
            "stop_time = 0.3\nstep = 0.1\nconnections = [{connection}]\nrecord = [\"a.y\", \"b.u\", \"b.y\"]\n\
             [[instance]]\nname = \"a\"\nfmu = \"{}\"\nparameters = {{ u = 1.5 }}\n\
             [[instance]]\nname = \"b\"\nfmu = \"{}\"\n",
            a.display(),
            b.display()
        ),
    )
}

fn load(p: &std::path::Path) -> Scenario {
    Scenario::load(p, &Overrides::default()).unwrap()
}

#[test]
fn a_connection_scales_and_offsets_its_value() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let s = chain(
        d,
        r#"{ from = "a.y", to = "b.u", gain = 2.0, offset = 0.5 }"#,
        KILO[..1].as_ref(),
    );
    let r = run(d, load(&s));
    assert!(r.column("a.y").unwrap().iter().all(|&y| y == 3.0));
    assert!(
        r.column("b.u").unwrap().iter().all(|&u| u == 6.5),
        "{:?}",
        r.column("b.u")
    );
    assert!(r.column("b.y").unwrap().iter().all(|&y| y == 13.0));
    // Through SSP: written as ssc:LinearTransformation, read back the same.
    let sc = load(&s);
    let (archives, conns) = resolved_connections(&sc).unwrap();
    let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
    let ssp = d.join("chain.ssp");
    cosim_engine::scenario::ssp::write_archive(&ssp, &sc, &mds, &conns).unwrap();
    let unpacked = d.join("unpacked");
    cosim_engine::archive::extract(&ssp, &unpacked).unwrap();
    let ssd = std::fs::read_to_string(unpacked.join("SystemStructure.ssd")).unwrap();
    assert!(
        ssd.contains(r#"<ssc:LinearTransformation factor="2" offset="0.5"/>"#),
        "{ssd}"
    );
    assert_eq!(run(d, load(&ssp)).columns, r.columns);
    // Not on other types, and the numbers must be numbers.
    let s = chain(
        d,
        r#"{ from = "a.label_out", to = "b.text_in", gain = 2.0 }"#,
        &[],
    );
    let e = cosim_engine::System::build(load(&s), cosim_engine::Verbosity::Quiet)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("applies to Real connections only"), "{e}");
    let s = chain(d, r#"{ from = "a.y", to = "b.u", gain = nan }"#, &[]);
    let e = Scenario::load(&s, &Overrides::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("gain must be a finite number"), "{e}");
}

#[test]
fn units_of_one_dimension_convert_when_asked_and_only_then() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // a.y is N.m, b.u kN.m: refused as it is, converted when asked.
    let s = chain(d, r#""a.y -> b.u""#, KILO);
    let e = cosim_engine::System::build(load(&s), cosim_engine::Verbosity::Quiet)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("unit \"N.m\" does not match \"kN.m\"") && e.contains("convert_units"),
        "{e}"
    );
    let s = chain(
        d,
        r#"{ from = "a.y", to = "b.u", convert_units = true }"#,
        KILO,
    );
    let r = run(d, load(&s));
    assert!(
        r.column("b.u").unwrap().iter().all(|&u| u == 0.003),
        "{:?}",
        r.column("b.u")
    );
    // Written as ssc:UnitConversion and read back the same.
    let sc = load(&s);
    let (archives, conns) = resolved_connections(&sc).unwrap();
    let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
    let ssp = d.join("units.ssp");
    cosim_engine::scenario::ssp::write_archive(&ssp, &sc, &mds, &conns).unwrap();
    assert_eq!(run(d, load(&ssp)).columns, r.columns);
    // Another dimension has no conversion.
    let seconds = [
        KILO[0],
        (
            "<Real start=\"0\" unit=\"N.m\"/>",
            "<Real start=\"0\" unit=\"s\"/>",
        ),
    ];
    let s = chain(
        d,
        r#"{ from = "a.y", to = "b.u", convert_units = true }"#,
        &seconds,
    );
    let e = cosim_engine::System::build(load(&s), cosim_engine::Verbosity::Quiet)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("of different dimensions"), "{e}");
}

#[test]
fn an_external_ssv_parameter_set_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("resources");
    std::fs::create_dir_all(&res).unwrap();
    gain_fmu(&res, "gain", &Gain::default());
    std::fs::write(
        res.join("a.ssv"),
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="a">
  <ssv:Parameters>
    <ssv:Parameter name="k"><ssv:Real value="0.25"/></ssv:Parameter>
    <ssv:Parameter name="u"><ssv:Real value="2"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"#,
    )
    .unwrap();
    let ssd = |source: &str| {
        format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" name="one" version="1.0">
  <ssd:System name="one">
    <ssd:Elements>
      <ssd:Component name="a" type="application/x-fmu-sharedlibrary" source="resources/gain.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding source="{source}"/></ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.2"/>
</ssd:SystemStructureDescription>
"#
        )
    };
    let path = dir.path().join("one.ssd");
    let ov = Overrides {
        step: Some(0.1),
        ..Default::default()
    };
    std::fs::write(&path, ssd("resources/a.ssv")).unwrap();
    let r = run(dir.path(), Scenario::load(&path, &ov).unwrap());
    assert!(
        r.column("a.y").unwrap().iter().all(|&y| y == 0.5),
        "{:?}",
        r.column("a.y")
    );
    std::fs::write(&path, ssd("resources/missing.ssv")).unwrap();
    let e = Scenario::load(&path, &ov).unwrap_err().report();
    assert!(
        e.contains("parameter set resources/missing.ssv: cannot read"),
        "{e}"
    );
    std::fs::write(res.join("bad.ssv"), "<ssd:System/>").unwrap();
    std::fs::write(&path, ssd("resources/bad.ssv")).unwrap();
    let e = Scenario::load(&path, &ov).unwrap_err().report();
    assert!(e.contains("not ssv:ParameterSet"), "{e}");
}
