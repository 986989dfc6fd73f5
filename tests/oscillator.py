"""The two-mass oscillator split into two Co-Simulation FMUs coupled
force–displacement (tests/fmus/cs/oscillator.c, FMI 2.0): its variables,
model description and build, the coupled system's exact solution, and the
parameters the tests and the scenario file share.

    left:  m1·a1 = −k1·x1 − d1·v1 + F          (F ← right.F_out)
    right: m2·a2 = −k2·x2 − d2·v2 − F,  F = kc·(x2 − x1) + dc·(v2 − v1)

The right mass feeds its coupling force through from the left mass's x1,
v1; the left mass's outputs are states. Together a linear system
z' = A z, z = (x1, v1, x2, v2), solved exactly by the matrix exponential."""

import subprocess
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from scipy.linalg import expm

from me_fmus import HEADERS

SRC = Path(__file__).parent / "fmus" / "cs" / "oscillator.c"
GUID = "{cs-oscillator-1}"

# In the order of oscillator.c's value references: name, causality,
# variability, start, the inputs an output feeds through from.
VARIABLES = [
    ("x", "output", "continuous", None, []),
    ("v", "output", "continuous", None, []),
    ("F_out", "output", "continuous", None, ["x_in", "v_in"]),
    ("F_in", "input", "continuous", 0.0, []),
    ("x_in", "input", "continuous", 0.0, []),
    ("v_in", "input", "continuous", 0.0, []),
    ("m", "parameter", "fixed", 1.0, []),
    ("k", "parameter", "fixed", 10.0, []),
    ("d", "parameter", "fixed", 0.1, []),
    ("kc", "parameter", "fixed", 0.0, []),
    ("dc", "parameter", "fixed", 0.0, []),
    ("x0", "parameter", "fixed", 0.0, []),
    ("v0", "parameter", "fixed", 0.0, []),
]

# The case the tests and harness/scenarios/coupling/two-mass-oscillator.toml
# run: a stiff coupling spring (the fast mode's period is 0.25 s), the left
# mass displaced by 0.1 m at rest.
LEFT = dict(m=1.0, k=10.0, d=0.2, x0=0.1)
RIGHT = dict(m=0.5, k=20.0, d=0.1, kc=200.0, dc=0.5)


def description():
    index = {v[0]: k + 1 for k, v in enumerate(VARIABLES)}
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="oscillator" guid="{GUID}"'
        ' description="One mass of a two-mass oscillator, coupled force-displacement"'
        ' generationTool="wmr-fmu tests (hand-written C)" numberOfEventIndicators="0">',
        '  <CoSimulation modelIdentifier="oscillator" canHandleVariableCommunicationStepSize="true"'
        ' canInterpolateInputs="true" maxOutputDerivativeOrder="1" canGetAndSetFMUstate="true"/>',
        '  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.001"/>',
        "  <ModelVariables>",
    ]
    for vr, (name, caus, varia, start, _) in enumerate(VARIABLES):
        attrs = f'name={quoteattr(name)} valueReference="{vr}" causality="{caus}" variability="{varia}"'
        if caus == "output":
            attrs += ' initial="calculated"'
        real = f'<Real start="{start!r}"/>' if start is not None else "<Real/>"
        lines.append(f"    <ScalarVariable {attrs}>{real}</ScalarVariable>")
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    lines.append("    <Outputs>")
    outputs = [v for v in VARIABLES if v[1] == "output"]
    for name, *_, deps in outputs:
        dep = " ".join(str(index[d]) for d in deps)
        lines.append(f'      <Unknown index="{index[name]}" dependencies="{dep}"/>')
    lines.append("    </Outputs>")
    lines.append("    <InitialUnknowns>")
    for name, *_ in outputs:
        lines.append(f'      <Unknown index="{index[name]}"/>')
    lines.append("    </InitialUnknowns>")
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def build(out_dir):
    """Compile oscillator.c and package <out_dir>/oscillator.fmu."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    so = out_dir / "oscillator.so"
    subprocess.run(
        ["cc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden",
         "-I", str(HEADERS), "-o", str(so), str(SRC), "-lm"],
        check=True,
    )
    fmu = out_dir / "oscillator.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", description())
        z.write(so, "binaries/linux64/oscillator.so")
    return fmu


def _param(side, name):
    return side.get(name, next(v[3] for v in VARIABLES if v[0] == name))


def exact(t):
    """x1, v1, x2, v2 of the coupled system at the times t (columns)."""
    m1, k1, d1 = (_param(LEFT, n) for n in ("m", "k", "d"))
    m2, k2, d2, kc, dc = (_param(RIGHT, n) for n in ("m", "k", "d", "kc", "dc"))
    a = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-(k1 + kc) / m1, -(d1 + dc) / m1, kc / m1, dc / m1],
        [0.0, 0.0, 0.0, 1.0],
        [kc / m2, dc / m2, -(k2 + kc) / m2, -(d2 + dc) / m2],
    ])
    z0 = np.array([_param(LEFT, "x0"), _param(LEFT, "v0"), _param(RIGHT, "x0"), _param(RIGHT, "v0")])
    return np.array([expm(a * ti) @ z0 for ti in np.atleast_1d(t)])


def toml_parameters(side):
    return ", ".join(f"{k} = {v!r}" for k, v in side.items())


if __name__ == "__main__":
    import sys

    print(build(sys.argv[1]))
