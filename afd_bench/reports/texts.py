"""The report's fixed prose, shared by the HTML page and the Markdown tables.

Kept apart from :mod:`afd_bench.reports.html` so that the Markdown, CSV and JSON outputs do
not import matplotlib and jinja2 (half a second of start-up) just for two paragraphs.
"""

from __future__ import annotations

__all__ = ["SYNTHETIC_NOTE", "MARKOV_EXPLANATION"]

SYNTHETIC_NOTE = (
    "The teachers here are synthetic stand-ins for the paper's human subjects, so our figures "
    "will differ from the paper's. The claims to reproduce are the orderings and ratios: AfD "
    "far above direct LfD, AfD at or above the teachers, AfD needing far fewer episodes than "
    "RL alone, and RL on the raw state failing while its table grows linearly."
)

MARKOV_EXPLANATION = (
    "Selecting only the features the teacher's actions depend on collapses states with "
    "different values into one abstract state, and the abstract process is no longer Markov "
    "(paper, Sec. 3.2 and Fig. 1). In the collapsed state both actions give the same immediate "
    "reward and lead to the same next abstract state, so a bootstrapped target (reward plus "
    "the value of the next state, as in Q-learning) is identical for both and cannot tell "
    "them apart. Monte Carlo control learns from the actual returns of whole episodes, which "
    "differ between the two actions when γ < 1, so it still finds the best action."
)
