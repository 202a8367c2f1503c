"""Benchmark: what a way of compiling setup.py's COMPILED costs: mypyc's and gcc's CPU and wall time.

    python bench/build_variants.py OUT [--opt 3] [--multi-file] [--lto] [--debug 0]
                                   [--compile-opt N] [--jobs N]

Exports this checkout's HEAD (`git archive`) into OUT, runs `mypycify` on its COMPILED list with
the options given, then `build_ext --inplace` (gcc: `--jobs` extensions at once, setuptools'
own parallelism, not setup.py's per-file pool: the CPU total is the figure to read). OUT is then
an in-place build: `python bench/venv_compare.py VENV/bin/python VENV/bin/python:OUT` times it
against an installed one. Needs mypy (mypyc) and setuptools in this interpreter. `--compile-opt`
puts that -O after mypyc's on the compile step only (with `--lto` the link runs at `--opt`).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cpu() -> float:
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--opt", default="3")
    ap.add_argument("--multi-file", action="store_true")
    ap.add_argument("--lto", action="store_true")
    ap.add_argument("--debug", default="1")
    ap.add_argument("--compile-opt", default=None)
    ap.add_argument("--jobs", type=int, default=0)
    a = ap.parse_args()
    shutil.rmtree(a.out, ignore_errors=True)
    os.makedirs(a.out)
    subprocess.run(f"git -C {HERE} archive HEAD | tar -x -C {a.out}", shell=True, check=True)
    os.chdir(a.out)
    ns: dict[str, object] = {}
    with open("setup.py", encoding="utf-8") as fh:  # COMPILED only, not the setup() call
        exec(fh.read().split("\ndef ")[0], ns)
    from mypyc.build import mypycify
    from setuptools import Distribution
    from setuptools.command.build_ext import build_ext

    t0, c0 = time.time(), cpu()
    exts = mypycify(list(ns["COMPILED"]), opt_level=a.opt, debug_level=a.debug,  # type: ignore[call-overload]
                    multi_file=a.multi_file)
    for e in exts:
        if a.compile_opt is not None:
            e.extra_compile_args = [*e.extra_compile_args, f"-O{a.compile_opt}"]
        if a.lto:
            e.extra_compile_args = [*e.extra_compile_args, "-flto"]
            e.extra_link_args = [*(e.extra_link_args or []), f"-flto={os.cpu_count() or 1}",
                                 f"-O{a.opt}"]
    t1, c1 = time.time(), cpu()
    cmd = build_ext(Distribution({"ext_modules": exts, "name": "coaxpilot"}))
    cmd.inplace = True
    cmd.parallel = a.jobs or None
    cmd.ensure_finalized()
    cmd.run()
    t2, c2 = time.time(), cpu()
    print(f"{' '.join(sys.argv[1:])}: mypyc {t1 - t0:.1f} s wall, {c1 - c0:.1f} s CPU; gcc "
          f"{t2 - t1:.1f} s wall, {c2 - c1:.1f} s CPU ({len(exts)} extensions); load "
          f"{os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
