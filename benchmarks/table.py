"""The rows of the benchmark table, their cell formats, and the table as Markdown.

A row holds the cells as text (what, ours, the peer, the ratio, the goal, the result) and,
beside them, the numbers they were made from, so the JSON output keeps full precision.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

NOT_INSTALLED = "peer not installed"
SKIPPED = "peer skipped"
NO_GOAL = "—"
COLUMNS = ("measurement", "what", "ours", "peer", "ratio", "goal", "result")


@dataclass
class Row:
    """One line of the table; ``result`` is met, not met (with why), —, or error: ..."""

    measurement: str
    what: str
    ours: str = "—"
    peer: str = "—"
    ratio: str = "—"
    goal: str = NO_GOAL
    result: str = "—"
    values: dict = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        return self.result.startswith("error")

    def to_json(self) -> dict:
        return asdict(self)


@dataclass
class Table:
    """The rows in order, the measurements that failed, and notes printed below the table."""

    rows: list[Row]
    notes: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[str]:
        return sorted({r.measurement for r in self.rows if r.failed})

    @property
    def exit_status(self) -> int:
        """1 when a measurement failed (its script or its figures), else 0; unmet goals are 0."""
        return 1 if self.failed else 0

    def markdown(self) -> str:
        lines = [
            "| " + " | ".join(COLUMNS) + " |",
            "|" + "---|" * len(COLUMNS),
        ]
        for r in self.rows:
            lines.append("| " + " | ".join(_cell(getattr(r, c)) for c in COLUMNS) + " |")
        if self.notes:
            lines.append("")
            lines.extend(self.notes)
        return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell: one line, pipes escaped, not too long."""
    one = " ".join(str(text).split()).replace("|", "\\|")
    return one if len(one) <= 240 else one[:237] + "..."


def check(*conditions: tuple[bool, str]) -> str:
    """``met`` when every condition holds, else ``not met:`` and the labels of those that fail."""
    missed = [label for ok, label in conditions if not ok]
    return "met" if not missed else "not met: " + "; ".join(missed)


def error(line: str) -> str:
    return "error: " + (line.strip() or "no message")


def seconds(s: float) -> str:
    if s >= 120:
        return f"{s / 60:.1f} min"
    if s >= 10:
        return f"{s:.1f} s"
    return f"{s:.2f} s" if s >= 0.1 else f"{s * 1000:.1f} ms"


def rate(per_second: float, unit: str = "steps/s") -> str:
    return f"{per_second:,.0f} {unit}"


def times(x: float) -> str:
    """A ratio as ``152×``, ``7.4×`` or ``0.42×``."""
    if x >= 100:
        return f"{x:,.0f}×"
    return f"{x:.1f}×" if x >= 1 else f"{x:.2f}×"


def peer_status(figures: dict | None) -> str | None:
    """The peer cell for a peer that was not measured (absent or skipped), else None."""
    status = (figures or {"status": "not installed"}).get("status")
    if status == "not installed":
        return NOT_INSTALLED
    if status == "skipped":
        return SKIPPED
    return None
