"""The ``[checkpoint]`` section, declared by every analysis that can restart (``supports_restart``).

Only analyses that implement :meth:`~lmesim.analyses.base.Analysis.checkpoint_state` and
:meth:`~lmesim.analyses.base.Analysis.restore` declare it, so a ``[checkpoint]`` section
in a case of any other analysis is refused by the loader like any section it would ignore.
The runner (:mod:`lmesim.app.runner`) reads it; the files are described in ``docs/outputs.md``.
"""

from __future__ import annotations

from typing import Any

from lmesim.core.schema import Key, non_negative

#: Defaults: a checkpoint every 60 s of wall time, none by step count. A checkpoint costs a few
#: ms (the npz, and fsyncs of it, of history.csv and of the .pvd series), which is most of a
#: cheap step's cost (a linear conduction step on a small set takes ~0.4 ms): a wall-time
#: interval bounds both the overhead and the work a kill loses, whatever a step costs.
DEFAULT_EVERY_STEPS = 0
DEFAULT_EVERY_WALL_S = 60.0
#: Checkpoints kept in the run directory (the newest ones; older ones are removed).
DEFAULT_KEEP = 2
MAX_KEEP = 10


def _keep(v: Any) -> str | None:
    return None if 1 <= v <= MAX_KEEP else f"must be in [1, {MAX_KEEP}]"


CHECKPOINT = {
    "every_steps": Key(int, DEFAULT_EVERY_STEPS, "write a checkpoint every this many steps (0: not by steps)",
                       non_negative),
    "every_wall_s": Key(float, DEFAULT_EVERY_WALL_S, "write a checkpoint when this much wall time, s, has passed "
                        "since the last one (0: not by time)", non_negative),
    "keep": Key(int, DEFAULT_KEEP, f"newest checkpoints kept, 1 to {MAX_KEEP}", _keep),
}
