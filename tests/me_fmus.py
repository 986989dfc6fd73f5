"""Third-party Model Exchange FMUs for the tests, FMI 2.0 and FMI 3.0,
written in C (tests/fmus/me/*.c on the small frameworks fmi2_me.h and
fmi3_me.h) against the standard's headers as FMPy ships them, with model
descriptions written here from one table per model. `build(name, dir)`
compiles and packages one; `build(name, dir, fmi3=True)` its FMI 3.0 twin
(`<name>3.fmu`)."""

import re
import subprocess
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import fmpy

HERE = Path(__file__).parent
SRC = HERE / "fmus" / "me"
HEADERS = Path(fmpy.__file__).parent / "c-code"

# name, type, causality, variability, initial, start, extra attributes.
# Real value references are 0.. in order, Integer ones follow (fmi2_me.h).
# `der` names the state a derivative belongs to.
MODELS = {
    "bouncing_ball": dict(
        guid="{me-bouncing-ball-1}",
        description="Bouncing ball: a state event at every bounce, terminates at rest",
        indicators=1,
        indicator_vars=["h"],
        experiment=dict(startTime=0.0, stopTime=4.0, tolerance=1e-8),
        variables=[
            ("h", "Real", "output", "continuous", "exact", 1.0, {}),
            ("der(h)", "Real", "local", "continuous", "calculated", None, {"der": "h"}),
            ("v", "Real", "output", "continuous", "exact", 0.0, {}),
            ("der(v)", "Real", "local", "continuous", "calculated", None, {"der": "v"}),
            ("g", "Real", "parameter", "fixed", "exact", 9.81, {}),
            ("e", "Real", "parameter", "fixed", "exact", 0.7, {}),
            ("v_min", "Real", "parameter", "fixed", "exact", 0.1, {}),
            ("bounces", "Integer", "output", "discrete", "exact", 0, {}),
        ],
    ),
    "vanderpol": dict(
        guid="{me-van-der-pol-1}",
        description="Van der Pol oscillator",
        indicators=0,
        experiment=dict(startTime=0.0, stopTime=20.0, tolerance=1e-6),
        variables=[
            ("x0", "Real", "output", "continuous", "exact", 2.0, {}),
            ("der(x0)", "Real", "local", "continuous", "calculated", None, {"der": "x0"}),
            ("x1", "Real", "output", "continuous", "exact", 0.0, {}),
            ("der(x1)", "Real", "local", "continuous", "calculated", None, {"der": "x1"}),
            ("mu", "Real", "parameter", "fixed", "exact", 1.0, {}),
        ],
    ),
    "robertson": dict(
        guid="{me-robertson-1}",
        description="Robertson's chemical kinetics (stiff)",
        indicators=0,
        experiment=dict(startTime=0.0, stopTime=1000.0, tolerance=1e-6),
        variables=[
            ("y1", "Real", "output", "continuous", "exact", 1.0, {}),
            ("der(y1)", "Real", "local", "continuous", "calculated", None, {"der": "y1"}),
            ("y2", "Real", "output", "continuous", "exact", 0.0, {"nominal": "1e-4"}),
            ("der(y2)", "Real", "local", "continuous", "calculated", None, {"der": "y2"}),
            ("y3", "Real", "output", "continuous", "exact", 0.0, {}),
            ("der(y3)", "Real", "local", "continuous", "calculated", None, {"der": "y3"}),
        ],
    ),
    "stair": dict(
        guid="{me-stair-1}",
        description="A counter stepping up at every multiple of period (time events)",
        indicators=0,
        experiment=dict(startTime=0.0, stopTime=10.0),
        variables=[
            ("period", "Real", "parameter", "fixed", "exact", 1.0, {}),
            ("counter", "Integer", "output", "discrete", "exact", 1, {}),
        ],
    ),
    "gain": dict(
        guid="{me-gain-1}",
        description="y = k u + x + n, x' = n - x: direct feedthrough from u to y; n a discrete input",
        indicators=0,
        experiment=dict(startTime=0.0, stopTime=1.0),
        variables=[
            ("u", "Real", "input", "continuous", None, 0.0, {}),
            ("y", "Real", "output", "continuous", "calculated", None, {"deps": ["u", "x", "n"]}),
            ("k", "Real", "parameter", "fixed", "exact", 0.5, {"aliases3": ["gain"]}),
            ("x", "Real", "local", "continuous", "exact", 1.0, {}),
            ("der(x)", "Real", "local", "continuous", "calculated", None, {"der": "x"}),
            ("n", "Integer", "input", "discrete", None, 0, {}),
        ],
    ),
    "misbehaving": dict(
        guid="{me-misbehaving-1}",
        description="Misbehaves on purpose from t_fail (see misbehaving.c)",
        indicators=1,
        indicator_vars=["x"],
        experiment=dict(startTime=0.0, stopTime=2.0),
        variables=[
            ("x", "Real", "output", "continuous", "exact", 1.0, {}),
            ("der(x)", "Real", "local", "continuous", "calculated", None, {"der": "x"}),
            ("t_fail", "Real", "parameter", "fixed", "exact", 0.5, {}),
            ("mode", "Integer", "parameter", "fixed", "exact", 0, {}),
            ("above", "Integer", "local", "discrete", "exact", 1, {}),
        ],
    ),
    "liar": dict(
        guid="{me-liar-1}",
        cs3=True,  # its FMI 3.0 twin has Co-Simulation too (liar.c)
        description="Lies to its importer on purpose (see liar.c)",
        indicators=0,
        experiment=dict(startTime=0.0, stopTime=1.0),
        variables=[
            ("x", "Real", "output", "continuous", "exact", 1.0, {}),
            ("der(x)", "Real", "local", "continuous", "calculated", None, {"der": "x"}),
            ("t_fail", "Real", "parameter", "fixed", "exact", 0.5, {}),
            ("mode", "Integer", "parameter", "fixed", "exact", 0, {}),
            ("logged", "Integer", "local", "discrete", "exact", 0, {}),
        ],
    ),
}


def description(name, directional=False):
    m = MODELS[name]
    dd = ' providesDirectionalDerivative="true"' if directional else ""
    vars_ = m["variables"]
    index = {v[0]: k + 1 for k, v in enumerate(vars_)}
    n_real = sum(1 for v in vars_ if v[1] == "Real")
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(name)} guid="{m["guid"]}"'
        f' description={quoteattr(m["description"])} generationTool="wmr-fmu tests (hand-written C)"'
        f' numberOfEventIndicators="{m["indicators"]}">',
        f'  <ModelExchange modelIdentifier="{name}" completedIntegratorStepNotNeeded="true"{dd}/>',
    ]
    exp = " ".join(f'{k}="{v!r}"' for k, v in m["experiment"].items())
    lines.append(f"  <DefaultExperiment {exp}/>")
    lines.append("  <ModelVariables>")
    real_vr = int_vr = 0
    for var, typ, caus, varia, init, start, extra in vars_:
        if typ == "Real":
            vr, real_vr = real_vr, real_vr + 1
        else:
            vr, int_vr = n_real + int_vr, int_vr + 1
        attrs = f'name={quoteattr(var)} valueReference="{vr}" causality="{caus}" variability="{varia}"'
        if init and not (caus == "parameter") and init != "calculated":
            attrs += f' initial="{init}"'
        inner = []
        if start is not None:
            inner.append(f'start="{start!r}"' if typ == "Real" else f'start="{start}"')
        if "der" in extra:
            inner.append(f'derivative="{index[extra["der"]]}"')
        if "nominal" in extra:
            inner.append(f'nominal="{extra["nominal"]}"')
        lines.append(f'    <ScalarVariable {attrs}><{typ} {" ".join(inner)}/></ScalarVariable>')
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    outputs = [v for v in vars_ if v[2] == "output"]
    ders = [v for v in vars_ if "der" in v[6]]
    if outputs:
        lines.append("    <Outputs>")
        for v in outputs:
            deps = " ".join(str(index[d]) for d in v[6].get("deps", []))
            lines.append(f'      <Unknown index="{index[v[0]]}" dependencies="{deps}"/>')
        lines.append("    </Outputs>")
    if ders:
        lines.append("    <Derivatives>")
        for v in ders:
            lines.append(f'      <Unknown index="{index[v[0]]}"/>')
        lines.append("    </Derivatives>")
    initial = ders + [v for v in outputs if v[4] == "calculated"]
    if initial:
        lines.append("    <InitialUnknowns>")
        for v in sorted(initial, key=lambda v: index[v[0]]):
            lines.append(f'      <Unknown index="{index[v[0]]}"/>')
        lines.append("    </InitialUnknowns>")
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


TYPES3 = {"Real": "Float64", "Integer": "Int32"}


def description3(name):
    """The FMI 3.0 description: value references as in FMI 2.0 (fmi3_me.h),
    the independent `time` last, ModelStructure by value reference."""
    m = MODELS[name]
    vars_ = m["variables"]
    n_real = sum(1 for v in vars_ if v[1] == "Real")
    vr_of, real_vr, int_vr = {}, 0, 0
    for v in vars_:
        if v[1] == "Real":
            vr_of[v[0]], real_vr = real_vr, real_vr + 1
        else:
            vr_of[v[0]], int_vr = n_real + int_vr, int_vr + 1
    time_vr = len(vars_)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="3.0" modelName={quoteattr(name)} instantiationToken="{m["guid"]}"'
        f' description={quoteattr(m["description"])} generationTool="wmr-fmu tests (hand-written C)">',
        f'  <ModelExchange modelIdentifier="{name}"/>',
    ]
    if m.get("cs3"):
        lines.append(f'  <CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true"/>')
    exp = " ".join(f'{k}="{v!r}"' for k, v in m["experiment"].items())
    lines.append(f"  <DefaultExperiment {exp}/>")
    lines.append("  <ModelVariables>")
    lines.append(f'    <Float64 name="time" valueReference="{time_vr}" causality="independent" '
                 'variability="continuous"/>')
    for var, typ, caus, varia, init, start, extra in vars_:
        attrs = f'name={quoteattr(var)} valueReference="{vr_of[var]}" causality="{caus}" variability="{varia}"'
        if init and caus != "parameter" and init != "calculated":
            attrs += f' initial="{init}"'
        if start is not None:
            attrs += f' start="{start!r}"' if typ == "Real" else f' start="{start}"'
        if "der" in extra:
            attrs += f' derivative="{vr_of[extra["der"]]}"'
        if "nominal" in extra:
            attrs += f' nominal="{extra["nominal"]}"'
        aliases = extra.get("aliases3", [])
        if aliases:
            lines.append(f"    <{TYPES3[typ]} {attrs}>")
            lines.extend(f"      <Alias name={quoteattr(a)}/>" for a in aliases)
            lines.append(f"    </{TYPES3[typ]}>")
        else:
            lines.append(f"    <{TYPES3[typ]} {attrs}/>")
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    outputs = [v for v in vars_ if v[2] == "output"]
    ders = [v for v in vars_ if "der" in v[6]]
    for v in outputs:
        deps = " ".join(str(vr_of[d]) for d in v[6].get("deps", []))
        lines.append(f'    <Output valueReference="{vr_of[v[0]]}" dependencies="{deps}"/>')
    for v in ders:
        lines.append(f'    <ContinuousStateDerivative valueReference="{vr_of[v[0]]}"/>')
    for v in sorted(ders + [v for v in outputs if v[4] == "calculated"], key=lambda v: vr_of[v[0]]):
        lines.append(f'    <InitialUnknown valueReference="{vr_of[v[0]]}"/>')
    for ind in m.get("indicator_vars", []):
        lines.append(f'    <EventIndicator valueReference="{vr_of[ind]}"/>')
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def stubs3(framework=SRC / "fmi3_me.h", *models):
    """C definitions of every FMI 3.0 function the framework (fmi3_me.h by
    default) and the model files `models` do not implement, from the
    standard's fmi3FunctionTypes.h: each logs that it is not supported and
    returns fmi3Error. Functions a framework defines through its
    NUMERIC(Type, …) macro count as done."""
    types = (HEADERS / "fmi3FunctionTypes.h").read_text()
    text = "\n".join(Path(f).read_text() for f in (framework, *models))
    done = set(re.findall(r"^\w[\w ]*\*?\s*(fmi3\w+)\(", text, re.M))
    for t in re.findall(r"^NUMERIC\((\w+),", text, re.M):
        done |= {f"fmi3Get{t}", f"fmi3Set{t}"}
    out = []
    for ret, fn, params in re.findall(r"typedef\s+(\w+)\s+(fmi3\w+)TYPE\s*\((.*?)\);", types, re.S):
        if fn in done:
            continue
        assert ret == "fmi3Status", f"{fn} returns {ret}: implement it in fmi3_me.h"
        names = [re.findall(r"(\w+)\s*(?:\[\])?\s*$", p.strip())[0] for p in params.split(",")]
        unused = " ".join(f"(void){n};" for n in names[1:])
        out.append(f"fmi3Status {fn}({params}) {{\n    {unused}\n"
                   f'    logf_((Model *){names[0]}, fmi3Error, "{fn} is not supported");\n'
                   f"    return fmi3Error;\n}}\n")
    return "\n".join(out)


def build(name, out_dir, fmi3=False, directional=False):
    """Compile tests/fmus/me/<name>.c and package <out_dir>/<name>.fmu (FMI
    2.0) or <out_dir>/<name>3.fmu (FMI 3.0); `directional` (FMI 2.0, a
    model that has them: gain.c) builds and declares its directional
    derivatives."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    so = out_dir / f"{name}{'3' if fmi3 else ''}.so"
    source = SRC / f"{name}.c"
    if fmi3:
        source = out_dir / f"{name}3.c"
        source.write_text(f'#define FMI3\n#include "{name}.c"\n\n{stubs3()}')
    subprocess.run(
        ["cc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden",
         *(["-DMODEL_DIRECTIONAL"] if directional else []),
         "-I", str(HEADERS), "-I", str(SRC), "-o", str(so), str(source), "-lm"],
        check=True,
    )
    fmu = out_dir / f"{name}{'3' if fmi3 else ''}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", description3(name) if fmi3 else description(name, directional))
        z.write(so, f"binaries/{'x86_64-linux' if fmi3 else 'linux64'}/{name}.so")
    return fmu


if __name__ == "__main__":
    import sys

    for n in sys.argv[2:] or MODELS:
        print(build(n, sys.argv[1]))
        print(build(n, sys.argv[1], fmi3=True))
