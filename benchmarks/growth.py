"""How each cost grows with its work: the series behind the plot, and the plot (PNG, Agg).

Two sources: bench_kernels' growth table (compiled Monte Carlo's steps/s against the size
of its table, Frogger with more and more features) and bench_selection's growth with
features and with samples.  bench_selection's figures are read by shape, not by exact keys:
any list of records that carry a size (features or samples) and a time -- one number, or one
per selector -- is a series, so the plot follows that script without tracking its names.
"""

from __future__ import annotations

from pathlib import Path

from .readers import NAME_KEYS, TIME_KEYS, time_of

AXES = {
    "features": ("features", "n_features", "width", "columns"),
    "samples": ("samples", "n_samples", "rows", "n_rows"),
}


def kernel_series(figures: dict | None) -> list[tuple[float, float, int, str]]:
    """(table entries, steps/s, features, table kind) per row of bench_kernels' growth table."""
    rows = (figures or {}).get("growth") or []
    return [
        (float(g["policy_size"]), float(g["steps_per_second"]), int(g["features"]), g["table"])
        for g in rows
        if g.get("policy_size") and g.get("steps_per_second")
    ]


def _records(node, hint: str = ""):
    """Every (parent key, list of dicts) in a JSON tree."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _records(v, str(k))
    elif isinstance(node, list):
        if node and all(isinstance(x, dict) for x in node):
            yield hint, node
        for x in node:
            yield from _records(x, hint)


def _size(record: dict, axis: str) -> float | None:
    for k in AXES[axis]:
        v = record.get(k)
        if isinstance(v, int | float) and not isinstance(v, bool):
            return float(v)
    return None


def _times(record: dict) -> dict[str, float]:
    """A record's time per selector: {"": t} for one number, else {selector: t}."""
    name = next((str(record[k]) for k in NAME_KEYS if k in record), "")
    for k in (*TIME_KEYS, "selectors", "times"):
        v = record.get(k)
        if isinstance(v, dict):
            out = {str(s): t for s, t in ((s, time_of(x)) for s, x in v.items()) if t is not None}
            if out:
                return out
    t = time_of(record)
    return {name: t} if t is not None else {}


def selection_series(figures: dict | None) -> dict[str, dict[str, list[tuple[float, float]]]]:
    """{"features": {selector: [(size, seconds)]}, "samples": {...}} from bench_selection."""
    out: dict[str, dict[str, list[tuple[float, float]]]] = {a: {} for a in AXES}
    for hint, records in _records(figures or {}):
        for axis in AXES:
            sizes = [_size(r, axis) for r in records]
            if None in sizes or len(set(sizes)) < 2:
                continue  # not this axis, or it does not vary along this list
            if any(w in hint for w in AXES) and axis not in hint and axis[:-1] not in hint:
                continue  # the list is named after the other axis
            for size, r in zip(sizes, records, strict=True):
                for selector, t in _times(r).items():
                    out[axis].setdefault(selector or hint or "time", []).append((size, t))
    for axis in out:
        out[axis] = {k: sorted(v) for k, v in out[axis].items()}
    return out


def plot(kernels: dict | None, selection: dict | None, path: Path) -> Path | None:
    """Write the growth plot to ``path``; None when neither script gave a series."""
    ks, ss = kernel_series(kernels), selection_series(selection)
    if not ks and not any(ss.values()):
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    ax = axes[0]
    if ks:
        ax.plot([k[0] for k in ks], [k[1] for k in ks], "o-")
        for size, speed, feats, kind in ks:
            ax.annotate(f"{feats} f, {kind}", (size, speed), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")  # fmt: skip
    ax.set(xscale="log", yscale="log", xlabel="table entries (policy size)", ylabel="steps/s")
    ax.set_title("compiled Monte Carlo, Frogger", fontsize=10)
    for ax, axis in zip(axes[1:], AXES, strict=True):
        for selector, pts in ss[axis].items():
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=selector)
        if ss[axis]:
            ax.legend(fontsize=7)
        ax.set(xscale="log", yscale="log", xlabel=axis, ylabel="seconds")
        ax.set_title(f"selection time against {axis}", fontsize=10)
    for ax, has in zip(axes, (ks, *ss.values()), strict=True):
        ax.xaxis.set_minor_formatter(NullFormatter())  # crowded otherwise; decades only
        if not has:
            ax.text(0.5, 0.5, "no figures", ha="center", va="center", transform=ax.transAxes)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
