"""Synthetic demonstration tables for the CFS benchmark, ARFF output and a WEKA runner.

``frogger_like`` imitates the shape of the paper's Frogger data: a 17 x 18 grid of cells
around the frog (306 features, 5 values each), lanes whose cells share a type (so neighbouring
features are correlated), 14 teachers whose actions depend on 5 key cells with
teacher-specific noise and habits.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

KEY_CELLS = (8 * 18 + 8, 8 * 18 + 10, 7 * 18 + 8, 7 * 18 + 9, 7 * 18 + 10)


def frogger_like(
    n_teachers: int = 14,
    samples_per_teacher: int = 1230,
    rows: int = 17,
    cols: int = 18,
    n_values: int = 5,
    seed: int = 0,
    key=KEY_CELLS,
):
    """Return ``X`` (samples x rows*cols codes), ``y`` (5 actions) and ``groups`` (teacher)."""
    rng = np.random.default_rng(seed)
    n = n_teachers * samples_per_teacher
    lane = rng.integers(0, n_values, size=(n, rows))
    X = np.repeat(lane, cols, axis=1)
    noise = rng.random(X.shape) < 0.35
    X[noise] = rng.integers(0, n_values, size=int(noise.sum()))
    k = [X[:, c] for c in key]
    # up (0) when the cells above are free, left/right (1/2) to dodge, down (3), wait (4)
    y = np.full(n, 4)
    free_above = (k[2] < 2) & (k[3] < 2) & (k[4] < 2)
    y[free_above] = 0
    y[~free_above & (k[0] < 2) & (k[2] < 2)] = 1
    y[~free_above & (k[1] < 2) & (k[4] < 2) & (y == 4)] = 2
    y[(k[3] == 4) & (y == 4)] = 3
    groups = np.repeat(np.arange(n_teachers), samples_per_teacher)
    skill = np.linspace(0.05, 0.35, n_teachers)[groups]
    wrong = rng.random(n) < skill
    y[wrong] = rng.integers(0, 5, size=int(wrong.sum()))
    habit = (groups % 3 == 0) & (rng.random(n) < 0.1)  # some teachers wait while thinking
    y[habit] = 4
    return X.astype(np.int64), y.astype(np.int64), groups


def write_arff(path: Path, X: np.ndarray, y: np.ndarray, relation: str = "demos") -> Path:
    """Write codes as an ARFF file of nominal attributes (declared values 0..max)."""
    path = Path(path)
    lines = [f"@relation {relation}"]
    for j in range(X.shape[1]):
        values = ",".join(str(v) for v in range(int(X[:, j].max()) + 1))
        lines.append(f"@attribute f{j} {{{values}}}")
    lines.append("@attribute class {" + ",".join(str(v) for v in range(int(y.max()) + 1)) + "}")
    lines.append("@data")
    body = np.column_stack([X, y]).astype(str)
    lines.extend(",".join(row) for row in body)
    path.write_text("\n".join(lines) + "\n")
    return path


DEBIAN_WEKA_JAR = "/usr/share/java/weka.jar"  # where Debian's ``weka`` package puts it


def weka_jar() -> str | None:
    """WEKA's jar (``$WEKA_JAR``, else Debian's ``weka`` package) if it and java exist."""
    if shutil.which("java") is None:
        return None
    candidate = os.environ.get("WEKA_JAR") or DEBIAN_WEKA_JAR
    return candidate if Path(candidate).exists() else None


def weka_command(
    jar: str, arff: Path, search: str = "-D 1 -N 5", locally_predictive: bool = True
) -> list[str]:
    cmd = [
        "java",
        "-cp",
        jar,
        "weka.attributeSelection.CfsSubsetEval",
        "-s",
        f"weka.attributeSelection.BestFirst {search}",
        "-i",
        str(arff),
    ]
    if not locally_predictive:
        cmd.append("-L")
    return cmd


def run_weka(
    jar: str, arff: Path, search: str = "-D 1 -N 5", locally_predictive: bool = True
) -> tuple[list[int], float | None, float]:
    """Run WEKA's CFS; return the 0-based selected features, the merit and the wall time.

    The time includes starting the JVM; WEKA's own "Merit of best subset found" is returned.
    """
    start = time.perf_counter()
    out = subprocess.run(
        weka_command(jar, arff, search, locally_predictive),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    seconds = time.perf_counter() - start
    found = re.search(r"Selected attributes:\s*([\d,]+)\s*:", out)
    if found is None:
        raise RuntimeError(f"cannot read WEKA's output:\n{out}")
    subset = [int(v) - 1 for v in found.group(1).split(",")]
    merit = re.search(r"Merit of best subset found:\s*([-\d.]+)", out)
    return subset, (float(merit.group(1)) if merit else None), seconds
