"""Reading the Rust master's results CSV (header `instance.variable [unit]`)."""

import csv

import numpy as np


def read(path):
    """{"time": array, "instance.variable": array, ...}"""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}
