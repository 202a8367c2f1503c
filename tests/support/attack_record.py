"""Results of the hostile-traffic tests, for docs/safety.md's table of attacks.

Why: the table of attacks and what they did to a hovering vehicle must come from the tests that
fly them, not from a hand-typed copy. Each attack test calls `record(...)` with the figures it
measured; when the environment variable `COAX_ATTACK_RECORD` names a JSON file, the entry is
merged into it (keyed by attack id), and `python docs/generate.py` renders the committed file
`docs/data/attacks.json` into the table. Regenerate both with::

    COAX_ATTACK_RECORD=docs/data/attacks.json pytest tests/sitl -k attack && python docs/generate.py

Without the variable, `record` only checks its arguments (so a test's call cannot rot).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

RECORD_ENV = "COAX_ATTACK_RECORD"


def record(attack_id: str, attack: str, result: str, **figures: float | int | str | bool) -> None:
    """One attack's row: `attack` what was sent, `result` what the vehicle did (one line each),
    `figures` the measured numbers (e.g. hover_err_m, missed_pct, floor_missed_pct)."""
    if not attack_id or not attack or not result:
        raise ValueError("attack_id, attack and result must be non-empty")
    for k, v in figures.items():
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"figure {k} is not finite: {v!r}")
    path = os.environ.get(RECORD_ENV)
    if not path:
        return
    p = Path(path)
    data = json.loads(p.read_text(encoding="utf-8")) if p.exists() else {}
    data[attack_id] = {"attack": attack, "result": result,
                       "figures": {k: (round(v, 4) if isinstance(v, float) else v)
                                   for k, v in sorted(figures.items())}}
    tmp = p.with_suffix(p.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    tmp.replace(p)
