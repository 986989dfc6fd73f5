"""Digests of result values, not text: every recorded value's IEEE-754 bits,
column by column, so that a change of number formatting in the CSV leaves
the digest alone while any change of a single bit of a result changes it.

    python tests/digest.py RESULTS_DIR...   prints {run: {rows, columns, sha256}}
"""

import csv
import hashlib
import json
import struct
import sys
from pathlib import Path


def digest(csv_path):
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.split(" [")[0] for h in rows[0]]
    h = hashlib.sha256()
    h.update("\n".join(header).encode())
    for row in rows[1:]:
        h.update(b"".join(struct.pack("<d", float(x)) for x in row))
    return {"rows": len(rows) - 1, "columns": len(header), "sha256": h.hexdigest()}


def digests(results_dir, runs):
    return {run: digest(Path(results_dir) / run / "results.csv") for run in runs}


if __name__ == "__main__":
    out = {}
    for d in sys.argv[1:]:
        for csv_file in sorted(Path(d).glob("*/results.csv")):
            out[csv_file.parent.name] = digest(csv_file)
    print(json.dumps(out, indent=2, sort_keys=True))
