"""Every recorded value of the main job's six runs (the four built-ins and
the two constant-weight runs) has the same IEEE-754 bits as on commit
3f2bbab, the state before the model step was optimised and before
the FMU binaries were linked for glibc 2.17 with zig:
the reference digests in tests/reference/builtin-digests.json were made from
that commit's native build. The digests are of parsed values, so the CSV
number format may change; a single bit of a single result may not."""

import json
import subprocess
from pathlib import Path

from digest import digests

REFERENCE = json.loads((Path(__file__).parent / "reference" / "builtin-digests.json").read_text())


def test_the_six_demo_runs_are_bit_identical_to_the_reference(harness_bin, tmp_path):
    p = subprocess.run([str(harness_bin), "-q", "demo", "--no-sweep", "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    ours = digests(tmp_path, REFERENCE.keys())
    assert len(REFERENCE) == 6
    for run, ref in REFERENCE.items():
        assert ours[run]["rows"] == ref["rows"] and ours[run]["columns"] == ref["columns"], run
        assert ours[run]["sha256"] == ref["sha256"], f"{run}: some value differs from commit 3f2bbab"
