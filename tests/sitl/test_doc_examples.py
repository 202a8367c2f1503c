"""Every command example of README.md and docs/cli.md, run as written against a freshly started
`coax-sitl`: the docs are parsed (their fenced code blocks of commands, and the inline
`coax-…` spans that are whole commands, not synopses with FILE / N / [...] placeholders), so a
doc change that breaks an example, or adds one, fails here.

How "as written" is kept apart from the machine: every example gets this test's own instance
(`--instance` B, replacing the one written, and for `coax-sitl` its GCS link on a port of its
own, `gcs_port_args`: tests run side by side), and the one vehicle stands for "the vehicle" of
every `coax-gcs` example (the fixture starts the docs' bare `coax-sitl`, at --speed 4 to keep
the test short). The reader's `mission.plan` is the shipped demo plan. Each example must exit 0
(none is documented to fail yet: `FAILS` would hold their exit codes). What cannot run here is
in `SKIP`, each with the reason; a skip whose example left the docs fails the test too."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.gcs_cli import sitl_with_observer
from support.sitl_support import gcs_port_args, pick_instance

ROOT = Path(__file__).resolve().parents[2]
DOCS = ("README.md", "docs/cli.md")
PROGS = ("coax-gcs", "coax-sitl", "coax-sim", "coax-autopilot", "coax-sim-demo")
BIN = Path(sys.executable).parent  # the console scripts of this environment

#: examples that cannot run here, and why (each must still be in the docs)
SKIP = {
    # installs into the environment and runs the whole suite (this test among them)
    "pip install . && coax-sitl demo": "installs; the demo is tests/sitl/test_demo.py (60 s)",
    "pip install '.[test]' && pytest -q -n 3 --dist loadfile": "installs and runs the whole suite",
    'pytest -m "not sitl"': "the test suite itself",
    "pytest tests/unit": "the test suite itself",
    "coax-sitl demo": "tests/sitl/test_demo.py flies it (60 s wall)",
    # long-running servers: they serve until Ctrl-C (the fixture runs the bare `coax-sitl`)
    "coax-sitl --scenario my_case.yaml --seed 3 --home 47.397742,8.545594,488 --instance 1":
        "a server, on the reader's own scenario file",
    "coax-sitl --count 3 --spacing 3": "a server of three vehicles: tests/sitl/test_fleet_sitl.py",
    "coax-gcs relay --instance 2": "a relay that serves until Ctrl-C: tests/sitl/test_relay_cli.py",
    # 41 flights, 434 s wall (README's Results)
    "coax-sitl reproduce --out docs/reproduce": "41 flights, minutes of wall time (test_reproduce.py)",
    "coax-sitl reproduce": "the same, named in the prose (README's speed figures)",
    "coax-gcs traj": "a table heading naming the command (README's tracking figures)",
}
#: the server the fixture starts (the docs' own line)
SERVER = "coax-sitl"
#: examples documented to fail: their exit code (none yet)
FAILS: dict[str, int] = {}
#: the order of the examples against the one vehicle (a flight needs the ground first, the
#: orbit a flying vehicle); an example not named here runs after these
ORDER = ("coax-gcs status", "coax-gcs fly mission.plan", "coax-gcs takeoff 2 --wait",
         "coax-gcs --instance 1 takeoff 2 --wait", "coax-gcs traj circle --radius 1.5",
         "coax-gcs disturb paper")

FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.S | re.M)
GENERATED = re.compile(r"<!-- BEGIN GENERATED: cli -->.*?<!-- END GENERATED: cli -->", re.S)
PLACEHOLDER = re.compile(r"[\[\]|…]|\.\.\.|(?<![\w-])[A-Z][A-Z_]*(?![\w-])")


def _clean(line: str) -> str:
    """The command without its trailing comment (shell rules), as one normalised line."""
    return shlex.join(shlex.split(line, comments=True))


def doc_examples() -> dict[str, str]:
    """command → where it is written (first place), from every doc."""
    out: dict[str, str] = {}
    for name in DOCS:
        text = (ROOT / name).read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            lines = [ln.strip() for ln in m.group(1).splitlines() if ln.strip()]
            # a block of commands (not the architecture drawing): every line one
            if lines and all(ln.split()[0] in PROGS + ("pip", "pytest") for ln in lines):
                line_no = text[:m.start()].count("\n") + 2
                for k, ln in enumerate(lines):
                    out.setdefault(ln.split("#")[0].strip() if ln.startswith(("pip", "pytest"))
                                   else _clean(ln), f"{name}:{line_no + k}")
        # the prose: without the blocks, nor the option reference (synopses only); blanked
        # line for line, so that positions stay those of the file
        blank = lambda m: "\n" * m.group(0).count("\n")  # noqa: E731
        prose = GENERATED.sub(blank, FENCE.sub(blank, text))
        for m in re.finditer(r"`([^`\n]+)`", prose):
            span = m.group(1).strip()
            words = span.split()
            if len(words) > 1 and words[0] in PROGS and not PLACEHOLDER.search(span):
                out.setdefault(_clean(span), f"{name}:{prose[:m.start()].count(chr(10)) + 1}")
    return out


def _argv(example: str, instance: int, log_dir: Path) -> list[str]:
    """The example's argv with this test's instance (and, for coax-sitl, its own GCS port)."""
    words = shlex.split(example)
    prog, args = words[0], words[1:]
    if "--instance" in args:
        i = args.index("--instance")
        del args[i:i + 2]
    exe = str(BIN / prog) if (BIN / prog).exists() else shutil.which(prog) or prog
    if prog == "coax-gcs":
        return [exe, "--instance", str(instance), *args]
    if prog == "coax-sitl" and args and (args[0] in ("--version", "--help")
                                         or not args[0].startswith("-") and args[0] != "start"):
        return [exe, *args]  # run / reproduce / sweep / demo, --version: no ports of their own
    return [exe, *args, "--instance", str(instance), *gcs_port_args(instance), "--log-dir",
            str(log_dir)]


def _run(example: str, argv: list[str], cwd: Path, timeout: float = 150.0) -> float:
    t0 = time.monotonic()
    cp = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, cwd=str(cwd))
    took = time.monotonic() - t0
    want = FAILS.get(example, 0)
    assert cp.returncode == want, (f"{example!r} (as {' '.join(argv[1:])}): exit {cp.returncode}, "
                                   f"documented {want}\n{cp.stdout[-2000:]}\n{cp.stderr[-2000:]}")
    print(f"{took:6.1f} s  {example}")
    return took


@pytest.fixture()
def sitl(tmp_path_factory):
    """The docs' bare `coax-sitl` on this test's instance (stopped before the examples that
    start their own: two SITLs at once would slow both on a 2-core machine)."""
    d = tmp_path_factory.mktemp("doc_examples")
    shutil.copy(ROOT / "gcs_tools" / "data" / "demo_mission.plan", d / "mission.plan")
    yield from sitl_with_observer(d, pick_instance(110))


def _split() -> tuple[list[str], list[str]]:
    """(the coax-gcs examples in ORDER, the examples that start their own processes)."""
    found = doc_examples()
    stale = [s for s in (*SKIP, *ORDER, SERVER) if s not in found]
    assert not stale, f"listed here, no longer in the docs: {stale}"
    vehicle = [e for e in found if e.startswith("coax-gcs") and e not in SKIP]
    assert set(ORDER) <= set(vehicle)
    vehicle.sort(key=lambda e: ORDER.index(e) if e in ORDER else len(ORDER))
    alone = [e for e in found if e not in SKIP and e != SERVER and e not in vehicle]
    return vehicle, alone


def test_every_vehicle_example_runs_as_documented(sitl):
    """The coax-gcs examples against the docs' `coax-sitl`, one vehicle, in ORDER."""
    g, d, _p = sitl
    vehicle, _ = _split()
    total = sum(_run(e, _argv(e, g.instance, d / "logs"), d) for e in vehicle)
    print(f"{len(vehicle)} vehicle examples, {total:.0f} s")


def test_every_other_example_runs_as_documented(tmp_path):
    """The coax-sitl examples that run to their end (a flight script's quit, a headless run,
    --version), each on an instance of its own."""
    _, alone = _split()
    assert alone  # (the parser found the docs' other commands)
    total = sum(_run(e, _argv(e, pick_instance(125), tmp_path / "logs"), tmp_path) for e in alone)
    print(f"{len(alone)} other examples, {len(SKIP)} skipped (SKIP), {total:.0f} s")


def test_the_parser_finds_the_examples():
    """What the docs hold, as the parser reads them (a guard for the test above: an example
    written in a new way must still be found)."""
    found = doc_examples()
    for e in ("coax-gcs takeoff 2 --wait", "coax-sitl --count 3 --spacing 3",
              "coax-gcs --instance 1 takeoff 2 --wait", "coax-sitl --version"):
        assert e in found, (e, sorted(found))
    script = [e for e in found if "--script" in e]
    assert script and all("quit" in e for e in script), script
    assert not any(PLACEHOLDER.search(e) for e in found if not e.startswith(("pip", "pytest"))), found
