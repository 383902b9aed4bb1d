"""Say so when numba compiles: a fresh install's first runs spend a minute or more on it.

Compiled kernels are cached on disk after their first use, but on a fresh install (or after
numba or Python changed) the first ``select`` or ``compare`` compiles them first, which
looks like a hang.  ``on_first_compile(callback)`` calls ``callback()`` once, when numba
starts compiling a function in this process (a load from the cache is not a compilation):
``select`` prints ``NOTICE``, a ``compare`` worker tells its coordinator, which prints it
once for the whole grid.  numba is imported only when a watch starts, so that importing this
module (for ``NOTICE``) costs nothing.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

NOTICE = (
    "compiling numba kernels on first use (a minute or more on a fresh install; "
    "cached for later runs)"
)


def _listener(callback: Callable[[], None]) -> Any:
    """A numba event listener that calls ``callback`` at the first compilation, only."""
    # lazy: numba takes a moment to load; only a process about to run kernels needs it
    from numba.core import event

    class FirstCompile(event.Listener):
        fired = False

        def on_start(self, ev: Any) -> None:
            if not self.fired:
                self.fired = True
                callback()

        def on_end(self, ev: Any) -> None:
            pass

    return FirstCompile()


def on_first_compile(callback: Callable[[], None]) -> None:
    """Call ``callback()`` at this process's next numba compilation, once."""
    from numba.core import event  # lazy: as in ``_listener``

    event.register("numba:compile", _listener(callback))


@contextlib.contextmanager
def first_compile_noticed(callback: Callable[[], None]) -> Iterator[None]:
    """``on_first_compile`` for the duration of a ``with`` block only."""
    from numba.core import event  # lazy: as in ``_listener``

    with event.install_listener("numba:compile", _listener(callback)):
        yield
