"""support.sitl_support.Proc's certain cleanup: a start that times out stops the process (the
caller does not hold it yet), so no test leaves a child running for the rest of the run."""

from __future__ import annotations

import pytest
from support.sitl_support import Proc


def test_a_start_that_times_out_stops_the_process(tmp_path):
    p = Proc(["-c", "import time; print('starting', flush=True); time.sleep(60)"],
             str(tmp_path / "child.log"))
    assert p in Proc.running
    with pytest.raises(AssertionError, match="timed out"):
        p.wait_text("GCS link", 1.0)
    assert p.p.poll() is not None  # stopped, not left sleeping
    assert p not in Proc.running
