"""Benchmark of the report stage (issue 31); prints markdown tables.

    .venv/bin/python benchmarks/report.py                 # every case, 3 repeats
    .venv/bin/python benchmarks/report.py --cases demo --repeat 5
    .venv/bin/python benchmarks/report.py --work /tmp/rb  # keep the run folders (reused)
    .venv/bin/python benchmarks/report.py --code A --baseline B   # two source trees, A/B
    .venv/bin/python benchmarks/report.py --bytecode      # pinstt's modules compiled first
    .venv/bin/python benchmarks/report.py --two-processes # figures on two processes, any load

Cases (run folders made once with ``pinstt run`` / ``pinstt simulate`` and reused from
``--work``): ``demo`` (specs/omnibot-dynamic.yaml, the GIF included), ``fleet16`` (16 single
integrators, benchmarks/fleet_tasks.py's ``scale`` family), ``map2000`` (a dense generated
warehouse map of about 2 000 boxes, benchmarks/map_worlds.py), ``rollouts1000`` (the demo's
tube with a 1 000-rollout log of ``pinstt simulate --rollouts 1000``) and ``rollouts1000-v5``
(the same log as schema_version 5 wrote it, without the states attachment: read from its
messages).

Two tables:

* **process**: the whole ``pinstt report RUN -o OUT`` process (fresh interpreter), and the
  *import floor* (a process importing matplotlib with Agg, numpy, jinja2, mcap, Pillow, yaml,
  pydantic, typer and rich), measured alternately in the same run; medians of ``--repeat``
  and the ratio report / floor (targets: demo <= 2x, the other cases <= 4x). The load average is
  printed with it: the machine is shared, only ratios measured side by side mean anything.
  ``--code`` and ``--baseline`` (source trees, e.g. ``git archive REV pinstt_cli | tar -x -C
  DIR``) time two versions alternately, wall and CPU, against the same floor.
  ``--bytecode``: each tree timed from a copy under ``--work`` whose modules are compiled
  first (``compileall``), as an installed package's are. Without it each tree is timed as it
  is: one ``make install`` compiled (``make`` compiles pinstt's modules), as a user's is; one
  without ``__pycache__`` where ``PYTHONDONTWRITEBYTECODE`` is set (this machine) has every
  report process compile pinstt's modules from source, which the floor's packages (compiled
  when installed) do not (a ``git archive`` of another version, unless ``--bytecode``).
* **pool**: in process, the figures drawn on one process and on two (forked), alternating;
  ``pinstt report`` uses two only when a core is free (pipeline.cores.figure_workers).
* **profile**: one report built in process, each figure's build (the figure's artists) and save
  (PNG encoding, with its layout and drawing), the GIF, and everything outside the figures
  (loading the artifacts, re-checking the certificate, tables, templates, writing).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
PINSTT = [sys.executable, "-m", "pinstt_cli"]
FLOOR = (
    "import matplotlib; matplotlib.use('Agg'); import matplotlib.figure, "
    "matplotlib.backends.backend_agg, numpy, jinja2, mcap, PIL.Image, yaml, pydantic, typer, rich; "
    # it ends as `pinstt report` does (cli.leave_when_done): no interpreter teardown, so the
    # ratio does not count the teardown the report skips as a gain of the report
    "import os, sys; sys.stdout.flush(); os._exit(0)"
)
CASES = ("demo", "fleet16", "map2000", "rollouts1000", "rollouts1000-v5")
TARGET = {"demo": 2.0, "fleet16": 4.0, "map2000": 4.0, "rollouts1000": 4.0,
          "rollouts1000-v5": 4.0}  # fmt: skip
# `pinstt report` with its figures on two processes whatever the machine's load says
# (--two-processes): pipeline.cores.figure_workers made to say 2 before the command line is
# imported (cli.early asks it there; pipeline.artifacts imports it after), argv[0] the
# program's name, as the console script has
TWO = ("import sys; sys.argv = ['pinstt', *sys.argv[1:]]; "
       "from pinstt_cli.pipeline import cores; cores.figure_workers = lambda: 2; "
       "from pinstt_cli.cli import main; main()")  # fmt: skip
# a log as schema_version 5 wrote it (no states attachment): pinstt simulate without it
_NO_ATTACHMENT = ("from pinstt_cli.outputs import state_arrays; "
                  "state_arrays.encode = lambda *a: None; "
                  "from pinstt_cli.cli import app; import sys; app(sys.argv[1:])")  # fmt: skip


def _run(
    *args: str, timeout: float = 1800, code: Path | None = None
) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    if code is not None:  # another source tree of pinstt_cli (a baseline): first on the path
        env["PYTHONPATH"] = str(code)  # (and the working folder: `-m` puts it first)
    return subprocess.run(list(args), capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=code or ROOT)  # fmt: skip


def _pinstt_run(spec: Path, out: Path) -> None:
    res = _run(*PINSTT, "run", str(spec), "--out", str(out), "--quiet")
    if not (out / "tube.pt").is_file():
        raise SystemExit(f"pinstt run {spec} failed ({res.returncode}):\n{res.stdout}{res.stderr}")


def make_case(name: str, work: Path) -> Path:
    """The run folder of case ``name`` under ``work`` (made once, then reused)."""
    folder = work / name
    if (folder / "tube.pt").is_file() and (folder / "rollout.mcap").is_file():
        return folder
    work.mkdir(parents=True, exist_ok=True)
    if name == "demo":
        _pinstt_run(ROOT / "specs/omnibot-dynamic.yaml", folder)
    elif name == "fleet16":
        import fleet_tasks as ft

        text, _ = ft.generate("scale", 0, agents=16)
        spec = work / "fleet16.yaml"
        spec.write_text(text)
        _pinstt_run(spec, folder)
    elif name == "map2000":
        import map_worlds as mw

        world = mw.warehouse(400, 400, 0.05, seed=0, ragged=0.45, shelf=0.6, aisle=1.2)
        mw.write_map(world, work / "maps", name="warehouse-dense")
        spec = work / "map2000.yaml"
        spec.write_text(mw.spec_text(world, "maps/warehouse-dense.yaml", name="warehouse-dense"))
        _pinstt_run(spec, folder)
    elif name in ("rollouts1000", "rollouts1000-v5"):
        demo = make_case("demo", work)
        folder.mkdir(parents=True, exist_ok=True)
        for f in ("tube.pt", "certificate.json"):
            shutil.copy(demo / f, folder / f)
        cmd = PINSTT if name == "rollouts1000" else [sys.executable, "-c", _NO_ATTACHMENT]
        res = _run(*cmd, "simulate", str(folder / "tube.pt"), "--rollouts", "1000",
                   "--workers", "2", "-o", str(folder / "rollout.mcap"))  # fmt: skip
        if not (folder / "rollout.mcap").is_file():
            raise SystemExit(f"pinstt simulate failed ({res.returncode}):\n{res.stderr}")
    else:
        raise SystemExit(f"unknown case {name!r} (cases: {', '.join(CASES)})")
    return folder


def _timed(*args: str, code: Path | None = None) -> tuple[float, float]:
    """(wall s, CPU s: user + system of the process and its children) of one command."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = _run(*args, code=code)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({res.returncode}):\n{res.stdout}{res.stderr}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def compiled_copy(tree: Path | None, work: Path, name: str) -> Path:
    """A copy of ``tree``'s pinstt_cli (default: this one's) under ``work/name`` with every
    module compiled to bytecode (its ``__pycache__``), for ``--code``/``--baseline``."""
    src = (tree or ROOT) / "pinstt_cli"
    dest = work / name
    shutil.rmtree(dest, ignore_errors=True)
    shutil.copytree(src, dest / "pinstt_cli", ignore=shutil.ignore_patterns("__pycache__"))
    import compileall

    if not compileall.compile_dir(dest / "pinstt_cli", quiet=1):
        raise SystemExit(f"compiling {dest / 'pinstt_cli'} failed")
    return dest


def process_times(
    folder: Path,
    out: Path,
    repeat: int,
    baseline: Path | None = None,
    code: Path | None = None,
    two: bool = False,
):
    """(floor, report, baseline) lists of (wall, CPU) seconds, alternating; every report draws
    (a fresh output folder); the baseline: the same command with ``baseline``'s pinstt_cli."""
    floors: list[tuple[float, float]] = []
    reports: list[tuple[float, float]] = []
    base: list[tuple[float, float]] = []
    for k in range(repeat):
        floors.append(_timed(sys.executable, "-c", FLOOR))
        for tree, into in ((code, reports), (baseline, base)):
            if into is base and baseline is None:
                continue
            dest = out / f"r{k}{'-base' if into is base else ''}"
            shutil.rmtree(dest, ignore_errors=True)
            cmd = [sys.executable, "-c", TWO] if two else PINSTT
            into.append(_timed(*cmd, "report", str(folder), "-o", str(dest), code=tree))
    return floors, reports, base


def profile(folder: Path, out: Path) -> list[tuple[str, float]]:
    """[(part, seconds)] of one report built in this process (figures timed one by one)."""
    from pinstt_cli.outputs.figures import style
    from pinstt_cli.outputs.report import assemble
    from pinstt_cli.pipeline import generate_report

    rows: list[tuple[str, float]] = []
    orig = assemble.Inputs.fig

    def fig(self, key, title, caption, draw, gif=None, cost=1.0, gif_cost=3.5):  # noqa: ANN001, ARG001
        if not self.figures:
            return []
        t0 = time.perf_counter()
        f = draw()
        t1 = time.perf_counter()
        data = style.png(f)
        t2 = time.perf_counter()
        anim = gif() if gif else None
        t3 = time.perf_counter()
        rows.extend([(f"{key}: build", t1 - t0), (f"{key}: save", t2 - t1)])
        if gif:
            rows.append((f"{key}: GIF", t3 - t2))
        return [assemble.FigureItem(key, title, caption, data, anim)]

    assemble.Inputs.fig = fig
    try:
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        generate_report(folder, out_dir=out, workers=1)
        total = time.perf_counter() - t0
    finally:
        assemble.Inputs.fig = orig
    figures = sum(s for _, s in rows)
    return [*rows, ("outside the figures", total - figures), ("total (in process)", total)]


def pool_times(folder: Path, out: Path, repeat: int) -> tuple[list[float], list[float]]:
    """In-process generate_report walls with the figures on 1 and on 2 processes,
    alternating (every report draws: a fresh output folder)."""
    from pinstt_cli.pipeline import generate_report

    one, two = [], []
    for k in range(repeat):
        for workers, into in ((1, one), (2, two)):
            dest = out / f"w{workers}-{k}"
            shutil.rmtree(dest, ignore_errors=True)
            t0 = time.perf_counter()
            generate_report(folder, out_dir=dest, workers=workers)
            into.append(time.perf_counter() - t0)
    return one, two


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated (default: all)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--work", type=Path, default=Path("/tmp/pinstt-bench-report"))
    ap.add_argument("--no-profile", action="store_true", help="only the process table")
    ap.add_argument("--code", type=Path, default=None,
                    help="a source tree of the pinstt_cli to time (default: this one)")  # fmt: skip
    ap.add_argument("--baseline", type=Path, default=None,
                    help="a source tree holding another pinstt_cli (e.g. `git archive REV "
                    "pinstt_cli | tar -x -C DIR`), timed alternately as a column")  # fmt: skip
    ap.add_argument("--two-processes", action="store_true",
                    help="every report's figures on two processes, whatever the load (a "
                    "busy machine's A/B of the two-process path)")  # fmt: skip
    ap.add_argument("--bytecode", action="store_true",
                    help="time compiled copies of the trees (as installed)")  # fmt: skip
    args = ap.parse_args(argv)
    if args.bytecode:
        args.code = compiled_copy(args.code, args.work, "code-compiled")
        if args.baseline is not None:
            args.baseline = compiled_copy(args.baseline, args.work, "baseline-compiled")
    cases = [c for c in args.cases.split(",") if c]
    folders = {c: make_case(c, args.work) for c in cases}
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(
        f"pinstt's modules: {'compiled first (--bytecode)' if args.bytecode else 'as found'}; "
        f"PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r}; "
        f"figures on {'two processes (--two-processes)' if args.two_processes else 'the load rule'}"
    )
    print("\n| case | floor s | report s | ratio | target | met | floor CPU s | report CPU s | "
          "CPU ratio | load | baseline s | baseline ratio | baseline CPU s | "
          "baseline CPU ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for c in cases:
        floors, reports, base = process_times(
            folders[c],
            args.work / "out" / c,
            args.repeat,
            args.baseline,
            args.code,
            args.two_processes,
        )
        f, r = (statistics.median(w for w, _ in x) for x in (floors, reports))
        fc, rc = (statistics.median(u for _, u in x) for x in (floors, reports))
        ratio = r / f
        met = "yes" if ratio <= TARGET[c] else "NO"
        b = "— | — | — | —"
        if base:
            bw, bc = (statistics.median(x[i] for x in base) for i in (0, 1))
            b = f"{bw:.2f} | {bw / f:.1f}x | {bc:.2f} | {bc / fc:.1f}x"
        load = os.getloadavg()[0]
        print(f"| {c} | {f:.2f} | {r:.2f} | {ratio:.1f}x | {TARGET[c]:.0f}x | {met} | {fc:.2f} | "
              f"{rc:.2f} | {rc / fc:.1f}x | {load:.1f} | {b} |", flush=True)  # fmt: skip
    print(f"\nload average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.no_profile:
        return 0
    print("\n| case | 1 process s | 2 processes s | load average |\n|---|---|---|---|")
    for c in cases:
        one, two = pool_times(folders[c], args.work / "out" / f"{c}-pool", args.repeat)
        load = os.getloadavg()[0]
        print(f"| {c} | {statistics.median(one):.2f} | {statistics.median(two):.2f} | "
              f"{load:.2f} |", flush=True)  # fmt: skip
    for c in cases:
        print(f"\n### profile: {c}\n\n| part | s |\n|---|---|")
        for part, s in profile(folders[c], args.work / "out" / f"{c}-profile"):
            print(f"| {part} | {s:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
