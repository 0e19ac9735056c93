#!/usr/bin/env python3
"""Parameter sweeps of the coupled co-simulation on Dask: one ``hevcosim`` run per case.

A sweep is a set of cases, each a mapping from parameter names to values. Any parameter or
input of either FMU can be swept by its name (``plant.NAME`` / ``controller.NAME`` where both
have it): ``cycle``, ``strategy``, ``mu`` and ``soc_init`` are passed as hevcosim's own options,
the rest as ``--start-values NAME=VALUE``. The cases come from

- ``--grid NAME=V1,V2,... ...``: the full factorial of the lists, and/or
- ``--cases FILE.csv``: one case per row, the header naming the parameters (an empty cell
  leaves that parameter at the FMU's default); with ``--grid`` too, every row is crossed with
  the grid.

Every case runs ``target/release/hevcosim --summary-only`` in a subprocess on a Dask worker:
by default on a ``LocalCluster`` of one single-threaded worker process per CPU
(``--workers N`` to choose), or on an existing cluster with ``--scheduler tcp://HOST:PORT``
(its workers need the hevcosim binary and the FMUs at the same paths, e.g. on a shared
file system; nothing of this script needs to be installed there: the task is shipped by
value). A case that fails (bad value, an FMU error, a timeout) is recorded with its status and
error; it does not stop the sweep.

Outputs, in ``--out`` (default ``out/sweep``)::

    sweep.parquet, sweep.csv    one row per case of this sweep: case_id, status, error, the
                                parameters (as given, strategies by name; numeric where every
                                value is a number; where a case leaves one unset, the value the
                                run used when the summary has it, e.g. mu, else empty),
                                then summary.json's keys (nested ones flattened with '.', e.g.
                                controller_mode_time_s.engine_only; a summary key that is also a
                                parameter's name, e.g. strategy or mu, is not repeated), then
                                case_wall_s, worker, the FMUs' sha256 (first 16 hex digits)
    sweep.json                  the sweep's figures: cases, ran, skipped, failed, workers,
                                wall_s (first submission to last result), cases_per_s
    cases/<case_id>.json        the record of each finished case, written as it finishes
    cases/<case_id>/            result.csv and summary.json of the case (only --keep-results)

Resuming: ``case_id`` is the first 16 hex digits of the SHA-256 of the case's canonical
parameters (sorted names; numbers by value, so 0.5 and 0.50 are the same case; strategies by
name) and of the run settings (stop time, step). A rerun skips every case with a record in
``cases/`` (``--retry-failed`` reruns the failed ones, ``--fresh`` all); a record made with
other FMUs than the current ones is reported. Interrupting a sweep loses only the cases in
flight.

    scripts/sweep.py --grid strategy=0,1,2,3 cycle=ftp75,udds mu=0.9,0.5 \\
        soc_diff_cr=0.05,0.1,0.15 --out out/sweep
    scripts/sweep.py --cases my-cases.csv --stop-time 300 --scheduler tcp://10.0.0.5:8786
    scripts/sweep_plot.py out/sweep

Exit code 0 when every case succeeded, 1 when some failed, 2 for bad input.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import itertools
import json
import math
import os
import pathlib
import sys
import time
from typing import Iterable, Mapping, Sequence

ROOT = pathlib.Path(__file__).resolve().parent.parent
DEFAULT_HEVCOSIM = ROOT / "target" / "release" / "hevcosim"
DEFAULT_PLANT = ROOT / "dist" / "HevPlant.fmu"
DEFAULT_CONTROLLER = ROOT / "dist" / "HevController.fmu"
DEFAULT_OUT = ROOT / "out" / "sweep"

#: Parameters with their own hevcosim option.
DEDICATED = ("cycle", "strategy", "mu", "soc_init")
STRATEGIES = ("baseline", "em_only", "vsc_only", "concurrent", "sdp", "concurrent_sdp")
#: Summary keys left out of the table (the parameters say it; per-run timing is case_wall_s).
DROPPED_SUMMARY_KEYS = ("start_values",)


class UsageError(ValueError):
    """Bad input: exit code 2."""


# --- cases ----------------------------------------------------------------------------------------


def parse_grid(items: Sequence[str]) -> dict[str, list[str]]:
    """``NAME=V1,V2`` items as {name: [values]} (order kept)."""
    grid: dict[str, list[str]] = {}
    for item in items:
        name, sep, values = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"--grid {item!r}: expected NAME=V1,V2,...")
        if name in grid:
            raise UsageError(f"--grid: {name} is given twice")
        vals = [v.strip() for v in values.split(",")]
        if not vals or any(v == "" for v in vals):
            raise UsageError(f"--grid {item!r}: empty value")
        grid[name] = vals
    return grid


def read_cases_csv(path: pathlib.Path) -> list[dict[str, str]]:
    """The rows of a cases CSV as {name: text}, empty cells left out."""
    if not path.is_file():
        raise UsageError(f"--cases {path}: no such file")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if not reader.fieldnames:
            raise UsageError(f"--cases {path}: no header")
        names = [n.strip() for n in reader.fieldnames]
        if len(set(names)) != len(names) or any(not n for n in names):
            raise UsageError(f"--cases {path}: the header must name distinct parameters")
        rows = []
        for row in reader:
            case = {n.strip(): (v or "").strip() for n, v in row.items() if n is not None}
            rows.append({n: v for n, v in case.items() if v != ""})
    if not rows:
        raise UsageError(f"--cases {path}: no cases")
    return rows


def build_cases(grid: Mapping[str, Sequence[str]], rows: Sequence[Mapping[str, str]] | None = None
                ) -> list[dict[str, str]]:
    """The cases: every row (or one empty case) crossed with the grid's full factorial."""
    rows = list(rows) if rows else [{}]
    overlap = set(grid) & set().union(*(set(r) for r in rows))
    if overlap:
        raise UsageError(f"{', '.join(sorted(overlap))}: given by both --grid and --cases")
    names = list(grid)
    cases = []
    for row in rows:
        for combo in itertools.product(*(grid[n] for n in names)):
            cases.append({**row, **dict(zip(names, combo))})
    return cases


def canonical_value(name: str, text: str):
    """A value as it enters the case id: strategies by name, numbers by value, else the text."""
    bare = name.split(".", 1)[1] if name.startswith(("plant.", "controller.")) else name
    if bare == "strategy":
        t = text.strip().lower().replace("-", "_")
        if t in STRATEGIES:
            return t
        if t.isdigit() and int(t) < len(STRATEGIES):
            return STRATEGIES[int(t)]
        return text
    try:
        value = float(text)
    except ValueError:
        return text
    if not math.isfinite(value):
        return text
    return int(value) if value.is_integer() else value


def case_id(case: Mapping[str, str], settings: Mapping[str, object]) -> str:
    """Stable id of a case: a hash of its canonical parameters and the run settings."""
    key = {"parameters": {n: canonical_value(n, v) for n, v in sorted(case.items())},
           "settings": dict(sorted(settings.items()))}
    text = json.dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def check_names(names: Iterable[str], plant: pathlib.Path, controller: pathlib.Path) -> None:
    """Every swept name must be a parameter or an input of one of the FMUs (hevcosim decides
    the rest per case: ambiguity, values)."""
    from fmpy import read_model_description

    variables = {}
    for label, path in (("plant", plant), ("controller", controller)):
        if not path.is_file():
            raise UsageError(f"{label} FMU {path} does not exist (build it with scripts/build-fmus)")
        variables[label] = {v.name: v.causality for v in read_model_description(str(path)).modelVariables}
    for name in names:
        target, _, bare = name.partition(".") if name.startswith(("plant.", "controller.")) else (None, "", name)
        where = [target] if target else ["plant", "controller"]
        if not any(variables[w].get(bare) in ("parameter", "input") for w in where):
            raise UsageError(f"{name!r} is not a parameter or input of "
                             f"{' or '.join('Hev' + w.capitalize() for w in where)}")


def sha256_16(path: pathlib.Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


# --- one case (runs on a worker) ----------------------------------------------------------------


def hevcosim_command(binary: str, case: Mapping[str, str], settings: Mapping[str, object],
                     plant: str, controller: str, out: str) -> list[str]:
    cmd = [binary, "--quiet", "--summary-only", "--out", out, "--plant", plant,
           "--controller", controller, "--step", repr(float(settings["step"]))]
    if settings.get("stop_time") is not None:
        cmd += ["--stop-time", repr(float(settings["stop_time"]))]
    others = []
    for name, value in case.items():
        if name in DEDICATED:
            cmd += [f"--{name.replace('_', '-')}", value]
        else:
            others.append(f"{name}={value}")
    if others:
        cmd += ["--start-values", *others]
    return cmd


def run_case(spec: dict) -> dict:
    """Runs one case with hevcosim and returns its record (never raises)."""
    import json as _json
    import os as _os
    import pathlib as _pathlib
    import socket as _socket
    import subprocess as _subprocess
    import tempfile as _tempfile
    import time as _time

    record = {"case_id": spec["case_id"], "parameters": spec["case"], "status": "failed",
              "error": "", "exit_code": None, "summary": None,
              "worker": f"{_socket.gethostname()}:{_os.getpid()}", "fmus": spec["fmus"]}
    start = _time.perf_counter()
    keep = spec.get("keep_dir")
    with _tempfile.TemporaryDirectory(prefix="hev-sweep-") as tmp:
        out = keep or _os.path.join(tmp, "out")
        cmd = hevcosim_command(spec["hevcosim"], spec["case"], spec["settings"], spec["plant"],
                               spec["controller"], out)
        if keep:
            cmd.remove("--summary-only")
        # hevcosim unzips the FMUs under TMPDIR: inside this folder, so that a case killed by
        # its timeout leaves nothing behind.
        env = {**_os.environ, "TMPDIR": tmp}
        try:
            proc = _subprocess.run(cmd, capture_output=True, text=True, timeout=spec["timeout"],
                                   env=env)
        except _subprocess.TimeoutExpired:
            record["error"] = f"timed out after {spec['timeout']} s"
        except OSError as e:
            record["error"] = f"cannot run {spec['hevcosim']}: {e}"
        else:
            record["exit_code"] = proc.returncode
            if proc.returncode == 0:
                try:
                    record["summary"] = _json.loads((_pathlib.Path(out) / "summary.json").read_text())
                    record["status"] = "ok"
                except (OSError, ValueError) as e:
                    record["error"] = f"no summary.json: {e}"
            else:
                lines = [l for l in proc.stderr.splitlines() if l.strip()]
                record["error"] = " | ".join(lines[-5:])[-2000:] or f"exit code {proc.returncode}"
    record["case_wall_s"] = _time.perf_counter() - start
    return record


# --- the table ----------------------------------------------------------------------------------


def flatten(d: Mapping, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def table_rows(records: Sequence[dict], parameter_names: Sequence[str]) -> list[dict]:
    rows = []
    for r in records:
        row = {"case_id": r["case_id"], "status": r["status"], "error": r["error"] or None}
        summary = r.get("summary") or {}
        for name in parameter_names:
            value = r["parameters"].get(name)
            if value is None:  # not set in this case: the value the run used, where known
                value = summary.get(name)
            elif name == "strategy":
                value = canonical_value(name, value)
            row[name] = value
        for key, value in flatten({k: v for k, v in summary.items()
                                   if k not in DROPPED_SUMMARY_KEYS}).items():
            if key not in row:
                row[key] = value
        row["case_wall_s"] = r.get("case_wall_s")
        row["worker"] = r.get("worker")
        row["plant_sha256"] = r["fmus"]["plant"]
        row["controller_sha256"] = r["fmus"]["controller"]
        rows.append(row)
    return rows


def write_table(records: Sequence[dict], parameter_names: Sequence[str], out: pathlib.Path):
    """sweep.parquet and sweep.csv (one row per case, in the sweep's case order)."""
    import pandas as pd

    frame = pd.DataFrame(table_rows(records, parameter_names))
    for name in parameter_names:  # numeric parameter columns where every value is a number
        converted = pd.to_numeric(frame[name], errors="coerce")
        if converted.notna().sum() == frame[name].notna().sum():
            frame[name] = converted
    # Columns only some rows have (failed cases have no summary) keep their first type.
    for column in frame.columns:
        if frame[column].dtype == object:
            values = frame[column].dropna()
            if len(values) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                   for v in values):
                frame[column] = frame[column].astype(float)
    tmp = out / "sweep.parquet.tmp"
    frame.to_parquet(tmp, index=False)
    os.replace(tmp, out / "sweep.parquet")
    tmp = out / "sweep.csv.tmp"
    frame.to_csv(tmp, index=False, lineterminator="\n")
    os.replace(tmp, out / "sweep.csv")
    return frame


def write_json(path: pathlib.Path, value) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value, indent=2, allow_nan=True) + "\n")
    os.replace(tmp, path)


# --- progress -----------------------------------------------------------------------------------


class Progress:
    """A one-line progress bar on stderr (redrawn on a terminal, a line every 5 s otherwise)."""

    def __init__(self, total: int, skipped: int, enabled: bool = True):
        self.total, self.skipped, self.done, self.failed = total, skipped, 0, 0
        self.enabled = enabled and total > 0
        self.tty = sys.stderr.isatty()
        self.start = time.perf_counter()
        self.last = -math.inf

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self.draw(final=self.done == self.total)

    def draw(self, final: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not final and not self.tty and now - self.last < 5.0:
            return
        self.last = now
        elapsed = now - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        filled = int(width * self.done / self.total)
        text = (f"[sweep] [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                f"({self.failed} failed, {self.skipped} skipped) {rate:.2f} cases/s, {elapsed:.0f} s")
        if not final and math.isfinite(eta):
            text += f", ETA {eta:.0f} s"
        if self.tty:
            print("\r" + text, end="\n" if final else "", file=sys.stderr, flush=True)
        else:
            print(text, file=sys.stderr, flush=True)


# --- the sweep ----------------------------------------------------------------------------------


def start_client(scheduler: str | None, workers: int | None):
    """A Dask client of an existing scheduler, or of a new LocalCluster (one single-threaded
    worker process per CPU, or ``workers``); returns (client, cluster or None)."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="30s"), None
    n = workers or len(os.sched_getaffinity(0))
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


def sweep(cases: Sequence[dict[str, str]], *, out: pathlib.Path, stop_time: float | None,
          step: float, hevcosim: pathlib.Path, plant: pathlib.Path, controller: pathlib.Path,
          scheduler: str | None = None, workers: int | None = None, keep_results: bool = False,
          retry_failed: bool = False, fresh: bool = False, timeout: float = 600.0,
          quiet: bool = False) -> dict:
    """Runs the cases not finished yet and writes the table; returns the sweep's figures."""
    if not hevcosim.is_file():
        raise UsageError(f"{hevcosim} does not exist (cargo build --release -p hevcosim)")
    names: list[str] = []
    for case in cases:
        names += [n for n in case if n not in names]
    check_names(names, plant, controller)
    settings = {"stop_time": stop_time, "step": step}
    fmus = {"plant": sha256_16(plant), "controller": sha256_16(controller)}
    ids = [case_id(c, settings) for c in cases]
    seen: dict[str, int] = {}
    unique = []
    for i, cid in enumerate(ids):
        if cid not in seen:
            seen[cid] = i
            unique.append(i)
    records_dir = out / "cases"
    records_dir.mkdir(parents=True, exist_ok=True)

    records: dict[str, dict] = {}
    todo = []
    stale = 0
    for i in unique:
        path = records_dir / f"{ids[i]}.json"
        previous = None
        if path.is_file() and not fresh:
            try:
                previous = json.loads(path.read_text())
            except ValueError:
                previous = None
        if previous is not None and (previous["status"] == "ok" or not retry_failed):
            records[ids[i]] = previous
            stale += previous.get("fmus") != fmus
            continue
        spec = {"case_id": ids[i], "case": cases[i], "settings": settings, "fmus": fmus,
                "hevcosim": str(hevcosim), "plant": str(plant), "controller": str(controller),
                "timeout": timeout,
                "keep_dir": str(records_dir / ids[i]) if keep_results else None}
        todo.append(spec)
    skipped = len(unique) - len(todo)
    if stale and not quiet:
        print(f"[sweep] note: {stale} of the {skipped} skipped cases were run with other FMUs "
              "(--fresh reruns every case)", file=sys.stderr)

    figures = {"cases": len(unique), "ran": len(todo), "skipped": skipped, "failed": 0,
               "workers": 0, "wall_s": 0.0, "cases_per_s": None,
               "scheduler": scheduler or "LocalCluster"}
    if todo:
        import cloudpickle
        from distributed import as_completed

        # Ship run_case by value: the workers need neither this file nor its folder on sys.path.
        module = sys.modules[run_case.__module__]
        if module.__name__ != "__main__":
            cloudpickle.register_pickle_by_value(module)
        client, cluster = start_client(scheduler, workers)
        try:
            figures["workers"] = len(client.scheduler_info(n_workers=-1)["workers"])
            progress = Progress(len(todo), skipped, enabled=not quiet)
            progress.draw()
            start = time.perf_counter()
            futures = [client.submit(run_case, spec, key=f"hevcosim-{spec['case_id']}", pure=False)
                       for spec in todo]
            for future in as_completed(futures):
                try:
                    record = future.result()
                except Exception as e:  # noqa: BLE001 - a lost worker, a cancelled task
                    spec = todo[futures.index(future)]
                    record = {"case_id": spec["case_id"], "parameters": spec["case"],
                              "status": "failed", "error": f"task failed: {e!r}",
                              "exit_code": None, "summary": None, "worker": None,
                              "fmus": fmus, "case_wall_s": None}
                write_json(records_dir / f"{record['case_id']}.json", record)
                records[record["case_id"]] = record
                progress.update(record["status"] == "ok")
            figures["wall_s"] = time.perf_counter() - start
            figures["cases_per_s"] = len(todo) / figures["wall_s"] if figures["wall_s"] > 0 else None
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    ordered = [records[ids[i]] for i in unique]
    figures["failed"] = sum(r["status"] != "ok" for r in ordered)
    figures["ok"] = len(ordered) - figures["failed"]
    write_table(ordered, names, out)
    write_json(out / "sweep.json", figures)
    return figures


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sweep.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--grid", nargs="+", default=[], metavar="NAME=V1,V2",
                   help="full factorial of parameter values (any parameter or input of either FMU)")
    p.add_argument("--cases", type=pathlib.Path, help="CSV of cases: a header of parameter names, "
                   "one case per row (empty cell: the FMU's default)")
    p.add_argument("--stop-time", type=float, help="end of every run, s (default: the cycle's end)")
    p.add_argument("--step", type=float, default=0.01, help="communication step, s (default 0.01)")
    p.add_argument("--out", type=pathlib.Path, default=DEFAULT_OUT, help="output folder")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786 "
                   "(default: a LocalCluster on this machine)")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per CPU)")
    p.add_argument("--keep-results", action="store_true",
                   help="keep each case's result.csv and summary.json in OUT/cases/<case_id>/")
    p.add_argument("--retry-failed", action="store_true", help="rerun the failed cases of an earlier run")
    p.add_argument("--fresh", action="store_true", help="rerun every case, ignoring earlier records")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per case (default 600)")
    p.add_argument("--hevcosim", type=pathlib.Path, default=DEFAULT_HEVCOSIM, help="hevcosim binary")
    p.add_argument("--plant", type=pathlib.Path, default=DEFAULT_PLANT, help="plant FMU")
    p.add_argument("--controller", type=pathlib.Path, default=DEFAULT_CONTROLLER, help="controller FMU")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if not args.grid and args.cases is None:
            raise UsageError("give --grid NAME=V1,V2 ... and/or --cases FILE.csv")
        if not (args.step > 0 and math.isfinite(args.step)):
            raise UsageError(f"--step {args.step}: must be positive")
        if args.workers is not None and args.workers < 1:
            raise UsageError("--workers must be at least 1")
        grid = parse_grid(args.grid)
        rows = read_cases_csv(args.cases) if args.cases is not None else None
        cases = build_cases(grid, rows)
        figures = sweep(cases, out=args.out, stop_time=args.stop_time, step=args.step,
                        hevcosim=args.hevcosim.resolve(), plant=args.plant.resolve(),
                        controller=args.controller.resolve(), scheduler=args.scheduler,
                        workers=args.workers, keep_results=args.keep_results,
                        retry_failed=args.retry_failed, fresh=args.fresh, timeout=args.timeout,
                        quiet=args.quiet)
    except UsageError as e:
        print(f"sweep.py: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(figures))
    if not args.quiet:
        print(f"[sweep] {figures['cases']} cases: {figures['ok']} ok, {figures['failed']} failed, "
              f"{figures['skipped']} from earlier runs; table in {args.out / 'sweep.parquet'}",
              file=sys.stderr)
    return 0 if figures["failed"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
