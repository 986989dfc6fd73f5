"""FMI 3.0 test FMUs of every type and of arrays, Co-Simulation and Model
Exchange, written in C (tests/fmus/fmi3/*.c on the framework typed.h)
against the standard's headers as FMPy ships them. One table per model
gives its variables; the model description, the C variable table and the
C start values are all written from it. `build(name, dir)` compiles and
packages `<dir>/<name>.fmu`."""

import subprocess
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from me_fmus import HEADERS, stubs3

SRC = Path(__file__).parent / "fmus" / "fmi3"

C_TYPE = {"Float32": "F32", "Float64": "F64", "Int8": "I8", "UInt8": "U8", "Int16": "I16",
          "UInt16": "U16", "Int32": "I32", "UInt32": "U32", "Int64": "I64", "UInt64": "U64",
          "Boolean": "BOOL", "String": "STR", "Binary": "BIN", "Enumeration": "ENUM"}
# The Cell field each type lives in (typed.h).
FIELD = {"Float32": "f64", "Float64": "f64", "Int8": "i64", "Int16": "i64", "Int32": "i64",
         "Int64": "i64", "Enumeration": "i64", "UInt8": "u64", "UInt16": "u64", "UInt32": "u64",
         "UInt64": "u64", "Boolean": "u64"}

# The echo's inputs and their start values, one of every type: value
# reference 10 + 2k, its echo output 11 + 2k.
ECHOED = [
    ("Float32", "1.5"), ("Float64", "0.1"), ("Int8", "-5"), ("UInt8", "200"),
    ("Int16", "-30000"), ("UInt16", "60000"), ("Int32", "-2000000000"), ("UInt32", "4000000000"),
    ("Int64", "-9000000000000"), ("UInt64", "9000000000000"), ("Boolean", "true"),
    ("String", "hello"), ("Binary", "00ff10"), ("Enumeration", "2"),
]


def _echo_variables():
    out = [
        # name, value reference, type, causality, variability, start, dimensions, extra
        ("n", 1, "UInt64", "structuralParameter", "fixed", "3", [], {}),
        ("ramp", 2, "Float64", "output", "continuous", None, [("vr", 1)], {}),
    ]
    for k, (ty, start) in enumerate(ECHOED):
        cont = "continuous" if ty.startswith("Float") else "discrete"
        extra = {"declaredType": "Color"} if ty == "Enumeration" else {}
        out.append((f"{ty}_in", 10 + 2 * k, ty, "input", cont, start, [], extra))
        out.append((f"{ty}_out", 11 + 2 * k, ty, "output", cont, None, [],
                    dict(extra, deps=[10 + 2 * k])))
    out.append(("m_in", 40, "Int16", "input", "discrete", "1 2 3 4 5 6", [2, 3], {}))
    out.append(("m_out", 41, "Int16", "output", "discrete", None, [2, 3], {"deps": [40]}))
    return out


MODELS = {
    "echo3": dict(
        guid="{typed-echo-1}",
        description="Every FMI 3.0 type in and out again, and an array sized by a structural parameter",
        experiment=dict(startTime=0.0, stopTime=1.0, stepSize=0.1),
        states=[], derivatives=[],
        variables=_echo_variables(),
    ),
    "statespace3": dict(
        guid="{typed-statespace-1}",
        description="x' = A x + B u, y = x[1]: array states, array parameters",
        experiment=dict(startTime=0.0, stopTime=10.0, stepSize=0.01, tolerance=1e-8),
        states=[1], derivatives=[2],
        variables=[
            ("x", 1, "Float64", "output", "continuous", "1 0", [2], {"initial": "exact"}),
            ("der(x)", 2, "Float64", "local", "continuous", None, [2], {"derivative": 1}),
            ("A", 3, "Float64", "parameter", "fixed", "0 1 -1 -0.2", [2, 2], {}),
            ("B", 4, "Float64", "parameter", "fixed", "0 1", [2], {}),
            ("u", 5, "Float64", "input", "continuous", "0", [], {}),
            ("y", 6, "Float64", "output", "continuous", None, [], {"deps": [1]}),
        ],
    ),
    "loopgain3": dict(
        guid="{typed-loopgain-1}",
        description="y = a·((1 − nl)·u + nl·tanh(u)) + b + sin(w·t): direct feedthrough, for loops",
        experiment=dict(startTime=0.0, stopTime=1.0, stepSize=0.01),
        states=[], derivatives=[],
        variables=[
            ("u", 1, "Float64", "input", "continuous", "0", [], {}),
            ("y", 2, "Float64", "output", "continuous", None, [], {"deps": [1]}),
            ("a", 3, "Float64", "parameter", "fixed", "0.5", [], {}),
            ("b", 4, "Float64", "parameter", "fixed", "1", [], {}),
            ("w", 5, "Float64", "parameter", "fixed", "0", [], {}),
            ("nl", 6, "Float64", "parameter", "fixed", "0", [], {}),
        ],
    ),
}


def description(name, rollback=False, directional=False):
    """The model description of MODELS[name]; `rollback` declares the FMU
    state functions typed.h has (canGetAndSetFMUState), which by default it
    leaves out: tests of what a master refuses to an FMU that cannot roll
    back build it without. `directional` declares the directional
    derivatives of a model that has them (loopgain.c)."""
    m = MODELS[name]
    state = ' canGetAndSetFMUState="true"' if rollback else ""
    if directional:
        state += ' providesDirectionalDerivatives="true"'
    ident = name
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="3.0" modelName={quoteattr(name)} '
        f'instantiationToken="{m["guid"]}" description={quoteattr(m["description"])} '
        'generationTool="wmr-fmu tests (hand-written C)">',
        f'  <ModelExchange modelIdentifier="{ident}"{state}/>',
        f'  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="true"{state}/>',
        '  <TypeDefinitions>',
        '    <EnumerationType name="Color"><Item name="red" value="1"/><Item name="green" value="2"/>'
        '<Item name="blue" value="3"/></EnumerationType>',
        '  </TypeDefinitions>',
    ]
    exp = " ".join(f'{k}="{v!r}"' for k, v in m["experiment"].items())
    lines.append(f"  <DefaultExperiment {exp}/>")
    lines.append("  <ModelVariables>")
    lines.append('    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>')
    for var, vr, ty, caus, varia, start, dims, extra in m["variables"]:
        attrs = f'name={quoteattr(var)} valueReference="{vr}" causality="{caus}" variability="{varia}"'
        for key in ("declaredType", "initial"):
            if key in extra:
                attrs += f' {key}="{extra[key]}"'
        if "derivative" in extra:
            attrs += f' derivative="{extra["derivative"]}"'
        inner = []
        if start is not None and ty in ("String", "Binary"):
            inner.append(f"<Start value={quoteattr(start)}/>")
        elif start is not None:
            attrs += f' start="{start}"'
        for d in dims:
            inner.append(f'<Dimension valueReference="{d[1]}"/>' if isinstance(d, tuple)
                         else f'<Dimension start="{d}"/>')
        if inner:
            lines.append(f"    <{ty} {attrs}>{''.join(inner)}</{ty}>")
        else:
            lines.append(f"    <{ty} {attrs}/>")
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    outputs = [v for v in m["variables"] if v[3] == "output"]
    for v in outputs:
        deps = " ".join(str(d) for d in v[7].get("deps", []))
        lines.append(f'    <Output valueReference="{v[1]}" dependencies="{deps}"/>')
    for d in m["derivatives"]:
        lines.append(f'    <ContinuousStateDerivative valueReference="{d}"/>')
    initial = sorted(set(m["derivatives"]) | {v[1] for v in outputs if v[5] is None})
    for vr in initial:
        lines.append(f'    <InitialUnknown valueReference="{vr}"/>')
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def _c_value(ty, text):
    if ty == "Boolean":
        return "1" if text in ("true", "1") else "0"
    if ty.startswith("Float"):
        return repr(float(text))
    if ty.startswith("U"):
        return f"{int(text)}ULL"
    return f"{int(text)}LL"


def c_tables(name):
    """The C variable table (before typed.h) and start() (after it)."""
    m = MODELS[name]
    rows = ["{0, F64, 0, 1, 0}"]
    for var, vr, ty, caus, varia, start, dims, extra in m["variables"]:
        settable = 2 if caus == "structuralParameter" else int(caus in ("input", "parameter"))
        if any(isinstance(d, tuple) for d in dims):
            size, dim_vr = 0, next(d[1] for d in dims if isinstance(d, tuple))
        else:
            size, dim_vr = 1, 0
            for d in dims:
                size *= d
        rows.append(f"{{{vr}, {C_TYPE[ty]}, {settable}, {size}, {dim_vr}}}")
    states = ", ".join(map(str, m["states"] or [0]))
    ders = ", ".join(map(str, m["derivatives"] or [0]))
    head = (f'#define MODEL_GUID "{m["guid"]}"\n#define N_VARS {len(rows)}\n'
            f"static const unsigned STATE_VR[] = {{{states}}};\n"
            f"static const unsigned DER_VR[] = {{{ders}}};\n")
    table = "static const Var VARS[N_VARS] = {\n    " + ",\n    ".join(rows) + "\n};\n"
    body = ["static void start(Model *m) {", "    memset(m->v, 0, sizeof m->v);",
            "    memset(m->text, 0, sizeof m->text);", "    memset(m->text_len, 0, sizeof m->text_len);"]
    for var, vr, ty, caus, varia, start, dims, extra in m["variables"]:
        if start is None:
            continue
        if ty == "String":
            body.append(f"    strcpy(m->text[find({vr})], {_c_string(start)});")
        elif ty == "Binary":
            data = bytes.fromhex(start)
            body.append(f"    memcpy(m->text[find({vr})], {_c_string(data.decode('latin-1'))}, {len(data)});")
            body.append(f"    m->text_len[find({vr})] = {len(data)};")
        else:
            for e, text in enumerate(start.split()):
                body.append(f"    m->v[find({vr})][{e}].{FIELD[ty]} = {_c_value(ty, text)};")
    body.append("}")
    return head, table, "\n".join(body) + "\n"


def _c_string(text):
    return '"' + "".join(f"\\x{ord(c):02x}" for c in text) + '"'


def build(name, out_dir, rollback=False, directional=False, defines=()):
    """Compile tests/fmus/fmi3/<base>.c (with the C macros `defines`) and
    package <out_dir>/<name>.fmu (declaring canGetAndSetFMUState with
    `rollback`, providesDirectionalDerivatives with `directional`)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = name.removesuffix("3")
    head, table, start = c_tables(name)
    # Generated beside the model: its defines (read before typed.h), its
    # table (read by typed.h once the Var type exists) and its start values.
    gen = out_dir / f"{name}_gen"
    gen.mkdir(exist_ok=True)
    (gen / "vars.h").write_text(head)
    (gen / "vars_table.h").write_text(table)
    (gen / "start.h").write_text(start)
    source = gen / f"{name}.c"
    source.write_text(f'#include "{base}.c"\n\n{stubs3(SRC / "typed.h", SRC / f"{base}.c")}')
    so = gen / f"{name}.so"
    subprocess.run(
        ["cc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden",
         *(f"-D{d}" for d in defines),
         "-I", str(gen), "-I", str(HEADERS), "-I", str(SRC), "-o", str(so), str(source), "-lm"],
        check=True,
    )
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", description(name, rollback, directional))
        z.write(so, f"binaries/x86_64-linux/{name}.so")
    return fmu


if __name__ == "__main__":
    import sys

    for n in sys.argv[2:] or MODELS:
        print(build(n, sys.argv[1]))
