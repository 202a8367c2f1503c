"""Run PX4 Flight Review's own plotting (`app/plot_app`, `configured_plots.generate_plots`) on a
.ulg offline and print, as JSON, the titles of the plots it drew and every error it reported.

Why a script: Flight Review needs bokeh and its own modules, which the project does not depend
on; the optional test (tests/closed_loop/test_flight_review.py) runs this with the Python of a
separate environment that has them:

    FLIGHT_REVIEW_DIR=/path/to/flight_review  /path/to/venv/bin/python \\
        tests/support/flight_review_plots.py FLIGHT.ulg
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys


def main(ulg: str) -> int:
    app = os.path.join(os.environ["FLIGHT_REVIEW_DIR"], "app", "plot_app")
    sys.path.insert(0, app)
    os.chdir(app)  # its config reads files relative to the app
    import config  # noqa: F401  (Flight Review's own modules)
    import plotting
    from configured_plots import generate_plots
    from db_entry import DBData
    from helper import load_ulog_file
    from pyulog.px4 import PX4ULog

    verbose = lambda: True  # noqa: E731  its DataPlot then prints each missing topic / field
    plotting.debug_verbose_output = verbose
    # its last lines read the browser's User-Agent from the server session: a stand-in request
    import types
    import weakref

    from bokeh.io import curdoc

    class _Session:  # weak-referenceable, as bokeh keeps it
        request = types.SimpleNamespace(headers={})

    session = _Session()
    curdoc()._session_context = weakref.ref(session)
    ulog = load_ulog_file(ulg)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        px4_ulog = PX4ULog(ulog)  # as its main.py: roll / pitch / yaw added from the quaternions
        px4_ulog.add_roll_pitch_yaw()
        plots = generate_plots(ulog, px4_ulog, DBData(), None, "", "")
    titles = []
    for p in plots:
        fig = getattr(p, "bokeh_plot", p)  # a DataPlot, a bokeh figure, a widget, or None
        title = getattr(getattr(fig, "title", None), "text", None)
        if title:
            titles.append(title)
    print(json.dumps({"plots": titles, "output": out.getvalue().splitlines()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
