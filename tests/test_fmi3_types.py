"""Every FMI 3.0 type and arrays through the Rust master, value for value
against FMPy 0.3.32 on test FMUs of our own in C (types_fmus.py): an echo
of every type with an array whose shape follows a structural parameter,
and a state-space model with array states. Co-Simulation bit for bit;
Model Exchange within the tolerance."""

import csv
import shlex
import subprocess

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

import types_fmus


@pytest.fixture(scope="module")
def typed(tmp_path_factory):
    d = tmp_path_factory.mktemp("typed")
    return {name: types_fmus.build(name, d) for name in types_fmus.MODELS}


def run(harness_bin, args, cwd, ok=True):
    p = subprocess.run([str(harness_bin), "run", *map(str, args), "--no-plots", "-q"],
                       capture_output=True, text=True, cwd=cwd)
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def columns(path):
    """{column: [text, …]} of a results.csv, units stripped."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    return {n: [r[i] for r in rows[1:]] for i, n in enumerate(names)}


# Values beyond each type's 32-bit or float64-exact neighbours.
SET = {"Float32_in": 0.3, "Float64_in": -2.5e-300, "Int8_in": -128, "UInt8_in": 255,
       "Int16_in": 32767, "UInt16_in": 65535, "Int32_in": -2147483648, "UInt32_in": 4294967295,
       "Int64_in": -9007199254740992, "UInt64_in": 9007199254740992, "Boolean_in": False,
       "Enumeration_in": 3}
NUMERIC = [k[:-3] for k in SET]
H = 0.125


@pytest.mark.parametrize("interface", ["cs", "me"])
def test_every_type_reaches_the_master_as_fmpy_reads_it(harness_bin, typed, tmp_path, interface):
    fmu = typed["echo3"]
    sets = [f"--set={k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in SET.items()]
    sets += ["--set=String_in=naïve text", "--set=Binary_in=00DEADbeef", "--set=m_in=-1 2 -3 4 -5 6"]
    # A step of 1/8 s: FMPy's steps (differences of its grid times) are
    # then exactly the master's (README: bit for bit at t_k = k·h).
    run(harness_bin, [fmu, "--interface", interface, "--step", H, "--out", tmp_path / "o", *sets], tmp_path)
    ours = columns(tmp_path / "o" / "results.csv")
    fmi_type = "CoSimulation" if interface == "cs" else "ModelExchange"
    start = dict(SET, m_in=[-1, 2, -3, 4, -5, 6])  # FMPy takes arrays flat, row-major
    theirs = fmpy.simulate_fmu(str(fmu), fmi_type=fmi_type, output_interval=H, start_values=start)
    assert len(ours["time"]) == len(theirs) == 9
    for name in NUMERIC:
        col = np.array([float(x) for x in ours[f"echo3.{name}_out"]])
        want = theirs[f"{name}_out"].astype(np.float64)
        assert np.array_equal(col, want), name
    # The Float32 value is the nearest float32 to 0.3, as FMPy has it.
    assert float(ours["echo3.Float32_out"][0]) == float(np.float32(0.3)) != 0.3
    # FMPy records neither strings nor binaries; the set values come back.
    assert set(ours["echo3.String_out"]) == {"naïve text"}
    assert set(ours["echo3.Binary_out"]) == {"00deadbeef"}, "Binary as hex"
    # The 2×3 array as one column per element, row-major, named name[i,j].
    m = [[float(ours[f"echo3.m_out[{i},{j}]"][-1]) for j in (1, 2, 3)] for i in (1, 2)]
    assert np.array_equal(m, theirs["m_out"][-1])
    ramp = np.array([[float(x) for x in ours[f"echo3.ramp[{i}]"]] for i in (1, 2, 3)]).T
    assert np.array_equal(ramp, theirs["ramp"])


def fmpy_configured(fmu, n, stop, h):
    """FMPy's FMU3Slave with the structural parameter n set in
    Configuration Mode (simulate_fmu sets it as a plain start value and
    then reads the array at its start size): ramp and m_out after each step."""
    md = read_model_description(str(fmu))
    s = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="echo3")
    s.instantiate()
    s.enterConfigurationMode()
    s.setUInt64([1], [n])
    s.exitConfigurationMode()
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    rows = [list(s.getFloat64([2], nValues=n))]
    t = 0.0
    for k in range(round(stop / h)):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t = (k + 1) * h
        rows.append(list(s.getFloat64([2], nValues=n)))
    s.terminate()
    s.freeInstance()
    return np.array(rows)


@pytest.mark.parametrize("n", [1, 5])
def test_an_array_takes_the_shape_its_structural_parameter_gives(harness_bin, typed, tmp_path, n):
    fmu = typed["echo3"]
    run(harness_bin, [fmu, "--out", tmp_path / "o", f"--set=n={n}"], tmp_path)
    ours = columns(tmp_path / "o" / "results.csv")
    names = [c for c in ours if c.startswith("echo3.ramp")]
    assert names == [f"echo3.ramp[{i + 1}]" for i in range(n)]
    ramp = np.array([[float(x) for x in ours[c]] for c in names]).T
    assert np.array_equal(ramp, fmpy_configured(fmu, n, 1.0, 0.1))


def test_an_fmi3_state_space_model_with_array_states_equals_fmpy(harness_bin, typed, tmp_path):
    fmu = typed["statespace3"]
    a = "0 1 -2 -0.5"
    common = [fmu, f"--set=A={a}", "--set=B=0 1", "--set=u=1", "--step", 1 / 64]
    run(harness_bin, [*common, "--out", tmp_path / "cs"], tmp_path)
    run(harness_bin, [*common, "--interface", "me", "--out", tmp_path / "me"], tmp_path)
    start = {"A": [0, 1, -2, -0.5], "B": [0.0, 1.0], "u": 1.0}
    cs = columns(tmp_path / "cs" / "results.csv")
    theirs = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", output_interval=1 / 64, start_values=start)
    x = np.array([[float(v) for v in cs[f"statespace3.x[{i}]"]] for i in (1, 2)]).T
    assert len(x) == len(theirs) == 641
    assert np.array_equal(x.view(np.uint64), theirs["x"].view(np.uint64)), "CS bit for bit"
    assert np.array_equal(np.array([float(v) for v in cs["statespace3.y"]]), theirs["y"])
    # The model settles towards x = (u / 2, 0), not the default A's (u, 0):
    # the array parameters were set.
    assert abs(x[-1, 0] - 0.5) < 0.05 and abs(x[-1, 1]) < 0.1
    me = columns(tmp_path / "me" / "results.csv")
    theirs_me = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", output_interval=1 / 64,
                                  relative_tolerance=1e-8, start_values=start)
    xm = np.array([[float(v) for v in me[f"statespace3.x[{i}]"]] for i in (1, 2)]).T
    assert len(xm) == len(theirs_me)
    err = np.abs(xm - theirs_me["x"]).max()
    print(f"array states, ME: max |x_master - x_FMPy| = {err:.2e}")
    assert err < 1e-6
    from conftest import readme_states
    readme_states(f"Model Exchange to {err:.0e}".replace("e-0", "e-"))


def scenario(tmp_path, fmu, connections):
    text = (f'name = "pair"\nstop_time = 0.5\nstep = 0.1\nconnections = [{connections}]\n'
            f'[[instance]]\nname = "a"\nfmu = "{fmu}"\n'
            f'parameters = {{ Float32_in = 0.7, Int8_in = -3, m_in = "6 5 4 3 2 1", Binary_in = "0102" }}\n'
            f'[[instance]]\nname = "b"\nfmu = "{fmu}"\n')
    path = tmp_path / "pair.toml"
    path.write_text(text)
    return path


def test_fmi3_connections_keep_their_type_and_arrays_connect_whole(harness_bin, typed, tmp_path):
    fmu = typed["echo3"]
    conns = ('"a.Float32_out -> b.Float32_in", "a.m_out -> b.m_in", "a.Binary_out -> b.Binary_in", '
             '{ from = "a.Int8_out", to = "b.Int32_in", convert_type = true }, '
             '{ from = "a.Float32_out", to = "b.Float64_in", convert_type = true }')
    run(harness_bin, [scenario(tmp_path, fmu, conns), "--out", tmp_path / "o"], tmp_path)
    r = columns(tmp_path / "o" / "results.csv")
    f32 = float(np.float32(0.7))
    assert {float(x) for x in r["b.Float32_out"]} == {f32}
    assert {float(x) for x in r["b.Float64_out"]} == {f32}, "widened, not rounded again"
    assert {float(x) for x in r["b.Int32_out"]} == {-3.0}
    assert [float(r[f"b.m_out[{i},{j}]"][-1]) for i in (1, 2) for j in (1, 2, 3)] == [6, 5, 4, 3, 2, 1]
    assert set(r["b.Binary_out"]) == {"0102"}


@pytest.mark.parametrize("conn, needles", [
    ('"a.Float32_out -> b.Float64_in"', ["a Float32 output feeds a Float64 input", "convert_type = true"]),
    ('{ from = "a.Float64_out", to = "b.Float32_in", convert_type = true }',
     ["an FMI 3.0 Float64 cannot feed a Float32 without changing values"]),
    ('{ from = "a.Int64_out", to = "b.Int32_in", convert_type = true }',
     ["an FMI 3.0 Int64 cannot feed a Int32"]),
    ('"a.m_out -> b.ramp"', ["the shapes differ (an array of shape [2, 3] and an array of shape [3])"]),
    ('"a.m_out -> b.Int16_in"', ["the shapes differ (an array of shape [2, 3] and a scalar)"]),
    ('"a.String_out -> b.Binary_in"', ["an FMI 3.0 String cannot feed a Binary"]),
])
def test_a_lossy_or_mismatched_fmi3_connection_is_refused_with_the_reason(harness_bin, typed, tmp_path, conn,
                                                                          needles):
    p = run(harness_bin, [scenario(tmp_path, typed["echo3"], conn), "--out", tmp_path / "o"], tmp_path, ok=False)
    assert p.returncode != 0
    for n in needles:
        assert n in p.stderr, p.stderr


@pytest.mark.parametrize("value, needle", [
    ("--set=Int8_in=128", "value 128 does not fit its type Int8 (-128 to 127)"),
    ("--set=UInt64_in=-1", "does not fit its type UInt64"),
    ("--set=m_in=1 2 3", "3 values for an array of shape [2, 3] (6 elements)"),
    ("--set=m_in=4", "it is an array of shape [2, 3]"),
    ("--set=Binary_in=0g", "not hex digits"),
    ("--set=UInt64_in=9007199254740993", "beyond 2^53, which the master's exchange cannot hold exactly"),
])
def test_values_an_fmi3_type_cannot_hold_are_refused(harness_bin, typed, tmp_path, value, needle):
    p = run(harness_bin, [typed["echo3"], "--out", tmp_path / "o", value], tmp_path, ok=False)
    assert p.returncode != 0
    assert needle in p.stderr, p.stderr


def test_inspect_shows_fmi3_types_and_array_shapes(harness_bin, typed, tmp_path):
    p = subprocess.run([str(harness_bin), "inspect", str(typed["echo3"])], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    table = p.stdout.split("\nname ")[1].split("\n\n")[0]
    rows = {line.split()[0]: line.split() for line in table.splitlines()[1:]}
    assert rows["m_in[2,3]"][1:4] == ["40", "Int16", "input"]
    assert rows["ramp[3]"][1:3] == ["2", "Float64"]
    assert rows["UInt64_in"][1:6] == ["28", "UInt64", "input", "discrete", "9000000000000"]
    assert rows["Binary_in"][2] == "Binary"
    assert "not exchanged by the master" not in p.stdout


def test_readme_shows_an_fmi3_array_recorded_as_the_master_records_it(harness_bin, typed):
    from test_readme import snippet
    lines = snippet("fmi3-array").splitlines()
    command, shown = lines[0], lines[1:]
    assert command.startswith("$ harness run echo3.fmu ")
    args = shlex.split(command)[4:]  # after "$ harness run echo3.fmu"
    p = subprocess.run([str(harness_bin), "run", str(typed["echo3"]), *args, "--no-plots",
                        "--out", str(typed["echo3"].parent / "readme")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    for line in shown:
        assert line in p.stdout.splitlines(), f"{line!r} not in:\n{p.stdout}"


def test_an_output_the_master_cannot_read_is_named_not_dropped(harness_bin, typed, tmp_path):
    # The echo with ramp's dimension pointing at a Boolean: its size cannot
    # be evaluated, so the view leaves ramp out; a run that records every
    # output says so once, with the reason.
    import zipfile
    src, fmu = typed["echo3"], tmp_path / "echo3.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(fmu, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            if item == "modelDescription.xml":
                data = data.replace(b'<Dimension valueReference="1"/>', b'<Dimension valueReference="30"/>')
            zout.writestr(item, data)
    p = subprocess.run([str(harness_bin), "run", str(fmu), "--no-plots", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    said = [line for line in (p.stdout + p.stderr).splitlines() if "echo3.ramp" in line]
    assert said == ["echo3: output echo3.ramp is not recorded: its dimensions cannot be evaluated"] or \
        said == ["output echo3.ramp is not recorded: its dimensions cannot be evaluated"], said
    assert "echo3.Float32_out" in columns(tmp_path / "o" / "results.csv")


def test_fmi3_inputs_of_any_type_come_from_a_signal_table(harness_bin, typed, tmp_path):
    table = tmp_path / "in.csv"
    table.write_text("time,Float32_in,UInt32_in,Int64_in\n0,0,4000000000,-5\n1,1,4000000001,7\n")
    run(harness_bin, [typed["echo3"], "--input", table, "--step", H, "--out", tmp_path / "o"], tmp_path)
    r = columns(tmp_path / "o" / "results.csv")
    # Float32 interpolated (then rounded to float32), integers held.
    assert [float(x) for x in r["echo3.Float32_out"]] == [float(np.float32(k * H)) for k in range(9)]
    assert [float(x) for x in r["echo3.UInt32_out"]] == [4000000000.0] * 8 + [4000000001.0]
    assert [float(x) for x in r["echo3.Int64_out"]] == [-5.0] * 8 + [7.0]
    table.write_text("time,Int8_in\n0,200\n")
    p = run(harness_bin, [typed["echo3"], "--input", table, "--out", tmp_path / "o"], tmp_path, ok=False)
    assert "an Int8 input takes whole numbers from -128 to 127 only" in p.stderr, p.stderr


def test_the_fmi3_value_paths_are_clean_under_memcheck(harness_bin, typed, tmp_path):
    # Whole arrays, a partial array set (read, then written whole), Binary
    # sizes and pointers, a reshaped array: memcheck sees every byte the
    # master passes to the FMU and reads back.
    import shutil
    if not shutil.which("valgrind"):
        pytest.skip("valgrind is not installed")
    for fmu, extra in [(typed["echo3"], ["--set=n=5", "--set=m_in[1,2]=7", "--set=Binary_in=abcd"]),
                       (typed["statespace3"], ["--interface", "me", "--stop", "1", "--set=A=0 1 -2 -0.5"])]:
        p = subprocess.run(["valgrind", "-q", "--error-exitcode=9", str(harness_bin), "run", str(fmu),
                            "--no-plots", "-q", "--out", str(tmp_path / fmu.stem), *extra],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr[-3000:]
