"""Runner of ``femdem sweep``: a base experiment over overrides, each run costed and compared.

Decisions (SPEC §10–11 leave them open):

* Runs go one after another, the reference first (so every later run's error is known as it
  finishes); each run uses its own config's executor, so a run is as parallel as alone.
* Every run's config is built and validated before anything runs: a bad override is exit 2
  naming the run and the key, not a failure an hour in.
* A run that stops with a status (DEM instability, Newton divergence, minimum step) is a
  recorded result of the sweep, as a crash inside one is (status ``error``, its cause): the
  sweep carries on. Only bad input, a signal or a failure of the machine stops it.
* Errors are measured over the strain range both curves reached, so a run (or a reference)
  that stopped early at the minimum step is compared as far as it went (``common_strain``
  says how far); SPEC §11's NaN is for a run with no curve. Only finished runs compete for
  the Pareto front. The sweep exits 1 when its reference has no curve, else 0.
* Each run writes its own result file in ``<stem>.runs/`` beside sweep.h5, so every figure of
  a single run can be drawn from a sweep; ``--resume`` skips recorded runs and resumes the one
  that was in flight from its own file. A sweep that replaces an older one (``--overwrite``)
  works in ``<name>.part`` and a runs' folder the old one does not refer to
  (``<stem>.runs-2``, ...; the file's ``runs_folder`` attribute names it), so the rename of the
  finished file replaces the result and its runs together; the old folder goes after.
* Costs come from the run's own file (which survives a resume): wall time, DEM particle-steps
  (grains × time steps, tangent runs included), Newton iterations and step cuts.
"""

from __future__ import annotations

import copy
import itertools
import re
import shutil
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import yaml
from pydantic import ValidationError

from femdem_cli.config import keys
from femdem_cli.config.base import read_yaml, validate
from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.config.sweep import RunSpec, SweepConfig
from femdem_cli.errors import InputError, RunFailed
from femdem_cli.io.batch import BatchFile
from femdem_cli.io.disk import DiskFull, NoRoom
from femdem_cli.io.schema import attr_text, attributes
from femdem_cli.io.sweep_file import finished_runs, write_run, write_summary
from femdem_cli.io.sweep_metrics import curve_error, pareto_front
from femdem_cli.progress import SILENT, Reporter
from femdem_cli.status import Status, is_unfinished, of as status_of, spelled, write as write_status

MODELS = {"dem-biaxial": DemBiaxialConfig, "fem-biaxial": FemBiaxialConfig}
NAME_BAD = re.compile(r"[^A-Za-z0-9._+=,-]")  # what config.sweep.NAME does not take


@dataclass
class Run:
    index: int
    name: str
    overrides: dict     # the run's own dotted overrides (the sweep's `set` not included)
    config: object      # the validated experiment config
    reference: bool = False


def _fmt(v) -> str:
    """A grid value as part of a run name: a list's items joined by ``+``, a mapping's
    ``key:value`` pairs too, every character a name may not hold (``/``, spaces, brackets)
    as ``_`` (two values that then read alike are refused as names given twice)."""
    if isinstance(v, float):
        text = format(v, "g")
    elif isinstance(v, (list, tuple)):
        text = "+".join(_fmt(x) for x in v) or "none"
    elif isinstance(v, dict):
        text = "+".join(f"{k}:{_fmt(x)}" for k, x in v.items()) or "none"
    else:
        text = str(v)
    return NAME_BAD.sub("_", text)


def _grid_names(keys: list[str]) -> list[str]:
    """Each key's last dotted part, or the whole key where two keys share that part."""
    short = [k.rsplit(".", 1)[-1] for k in keys]
    return [s if short.count(s) == 1 else k for s, k in zip(short, keys)]


def _specs(cfg: SweepConfig, where: str) -> list[RunSpec]:
    specs = []
    for combo in itertools.product(*cfg.grid.values()) if cfg.grid else ():
        name = ",".join(f"{n}={_fmt(v)}" for n, v in zip(_grid_names(list(cfg.grid)), combo))
        try:
            specs.append(RunSpec(name=name, set=dict(zip(cfg.grid, combo))))
        except ValidationError as exc:  # a defence: _fmt makes names the pattern takes
            raise InputError(f"{where}: grid: the values {list(combo)!r} give the run name {name!r}, "
                             f"which {exc.errors()[0]['msg'].removeprefix('Value error, ')}; "
                             "give such runs in `runs:` with names") from None
    return specs + list(cfg.runs)


def base_data(cfg: SweepConfig, config_path: Path | None) -> tuple[dict, str]:
    """The base experiment as a mapping and where it came from (for error messages)."""
    if isinstance(cfg.base, dict):
        return copy.deepcopy(cfg.base), f"{config_path or 'sweep'}: base"
    folder = Path(config_path).parent if config_path is not None else Path(".")
    path = folder / cfg.base
    data, _ = read_yaml(path)
    if not data:
        raise InputError(f"{path}: the base config of the sweep is empty")
    return data, str(path)


def plan(cfg: SweepConfig, config_path: Path | None = None,
         workers: int | None = None) -> tuple[list[Run], dict]:
    """The runs of a sweep, reference first, each config validated; and the resolved base.

    ``workers`` (``-j``) sets every run's ``executor.workers``.
    """
    base, source = base_data(cfg, config_path)
    model = MODELS[cfg.experiment]
    common = dict(cfg.set)
    if workers is not None:
        common["executor.workers"] = workers
    sweep_file = str(config_path or "sweep")
    specs = _specs(cfg, sweep_file)
    ref = cfg.reference
    if isinstance(ref, str):
        if ref not in [s.name for s in specs]:
            raise InputError(f"{sweep_file}: reference: {ref!r} is not one of the runs "
                             f"({', '.join(s.name for s in specs[:6])}...)")
        ref_name = ref
    else:
        same = next((s for s in specs if s.set == ref.set), None)
        if same is not None:
            ref_name = same.name
        else:
            specs = [ref] + specs
            ref_name = ref.name
    names = [s.name for s in specs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"{sweep_file}: runs: names given twice: {', '.join(dup)}")
    specs.sort(key=lambda s: s.name != ref_name)  # reference first, the rest in given order
    runs = []
    for i, spec in enumerate(specs):
        where = f"{sweep_file}: run {spec.name}:"
        data = copy.deepcopy(base)
        over: dict = {}   # what the run sets, for its errors: the sweep's set, then its own
        for key, value in [*common.items(), *spec.set.items()]:
            try:   # mappings merge key by key: a run's {fem: {explicit: ...}} keeps the rest
                keys.assign(data, keys.split(key), value)
            except keys.BadKey as exc:
                raise InputError(f"{where} {key}={value!r}: {exc}") from None
            keys.assign(over, [key], value)
        if cfg.experiment == "dem-biaxial":
            data["labels"] = [_dem_label(cfg, data, source)]
        conf = validate(model, data, f"{source} (run {spec.name})", None, over, where)
        runs.append(Run(i, spec.name, dict(spec.set), conf, spec.name == ref_name))
    return runs, base


def _dem_label(cfg: SweepConfig, data: dict, source: str) -> str:
    labels = data.get("labels")
    if cfg.label is not None:
        return cfg.label
    if isinstance(labels, list) and len(labels) == 1:
        return str(labels[0])
    raise InputError(f"{source}: a dem-biaxial sweep compares one REV's curve: give `label:` "
                     f"in the sweep config (the base tests {labels or 'every REV'})")


RUNS_ATTR = "runs_folder"  # root attribute of sweep.h5: the folder (beside it) of its runs' files
GENERATIONS = 100


def runs_folder(out: Path, name: str | None = None) -> Path:
    """The folder of the runs' own files, beside ``out``: ``name``, or ``<stem>.runs``."""
    return Path(out).parent / (name or Path(out).with_suffix(".runs").name)


def _folder_names(out: Path) -> list[str]:
    """The names a sweep at ``out`` may give its runs' folder: ``<stem>.runs``, then
    ``<stem>.runs-2``, ... for the replacements (and the old ``<name>.runs`` of a replacement
    made before these names): the only folders a sweep ever removes."""
    stem = runs_folder(out).name
    return [stem] + [f"{stem}-{k}" for k in range(2, GENERATIONS)] + [Path(out).name + ".runs"]


def _referenced(path: Path) -> set[str] | None:
    """The folders (names beside ``path``) that the sweep file at ``path`` refers to; None
    when it cannot be read."""
    try:
        with h5py.File(path, "r") as f:
            names = set()
            if RUNS_ATTR in f.attrs:
                names.add(attr_text(f.attrs[RUNS_ATTR]))
            for g in (f["runs"].values() if "runs" in f else ()):
                result = attr_text(g.attrs.get("result", ""))
                if "/" in result:
                    names.add(result.split("/")[0])
            return names
    except (OSError, KeyError, ValueError, TypeError, AttributeError):
        return None


# ------------------------------------------------------------------------------ one run
def _read_fem_run(path: Path) -> dict:
    from femdem_cli.io.fem_file import read_fem

    r = read_fem(path, fields=False)
    s = r.steps
    ea, q = np.asarray(s["axial_strain"], float), np.asarray(s["q_over_p"], float)
    return {"status": spelled(r.status), "cause": r.cause or "", "axial_strain": ea,
            "q_over_p": q,
            "wall_time": float(np.sum(s["wall_time"])), "dem_steps": float(np.sum(s["dem_steps"])),
            "iterations": int(np.sum(s["iterations"])), "step_cuts": int(np.sum(s["step_cuts"]))}


def _read_dem_run(path: Path, label: str) -> dict:
    from femdem_cli.io.h5 import open_result

    with open_result(path, "dem_biaxial") as f:
        for group in ("runs", "failures"):
            if group in f and label in f[group]:
                g = f[group][label]
                a = attributes(g.attrs)
                curves = group == "runs"
                ea = g["axial_strain"][()] if curves else np.zeros(0)
                q = g["q_over_p"][()] if curves else np.zeros(0)
                return {"status": spelled(a["status"]), "cause": str(a.get("cause", "")),
                        "axial_strain": ea, "q_over_p": q, "wall_time": float(a["wall_time"]),
                        "dem_steps": float(a.get("particle_steps", np.nan)),
                        "iterations": 0, "step_cuts": 0}
    raise InputError(f"{path}: holds no test of {label}")


def _finished_file(path: Path) -> bool:
    """Whether a run's own file already holds its end (a kill came after the run finished and
    before the sweep recorded it)."""
    if not path.exists():
        return False
    try:
        with h5py.File(path, "r") as f:
            status = f.attrs.get("status", "")
    except OSError:
        return False
    return not is_unfinished(status)


def run_one(run: Run, experiment: str, path: Path, reporter: Reporter) -> dict:
    """Run (or resume, or just read) one run's experiment into ``path``; its record."""
    from femdem_cli.experiments.dem_biaxial import run_dem_biaxial
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial

    label = run.config.labels[0] if experiment == "dem-biaxial" else None
    if not _finished_file(path):
        resume = path.exists()
        try:
            if experiment == "fem-biaxial":
                run_fem_biaxial(run.config, path, resume=resume, reporter=reporter)
            else:
                run_dem_biaxial(run.config, path, resume=resume, reporter=reporter)
        except RunFailed:
            pass  # the run's file records why; the sweep records it in turn
        except NoRoom as exc:  # no room for the run's file: the sweep's disk is full
            raise DiskFull(str(exc), hit=False) from None
        except (InputError, KeyboardInterrupt, OSError, MemoryError):
            raise
        except Exception as exc:  # a crash inside one run is that run's result
            reporter.debug(traceback.format_exc())
            return _failed_record(run, Status.ERROR, f"{type(exc).__name__}: {exc}", path)
    rec = _read_fem_run(path) if experiment == "fem-biaxial" else _read_dem_run(path, label)
    return _complete(run, rec, path, experiment)


def _failed_record(run: Run, status: Status, cause: str, path: Path) -> dict:
    rec = {"status": status.value, "cause": " ".join(cause.split()), "axial_strain": np.zeros(0),
           "q_over_p": np.zeros(0), "wall_time": np.nan, "dem_steps": np.nan, "iterations": 0,
           "step_cuts": 0}
    return _complete(run, rec, path, None)


def _complete(run: Run, rec: dict, path: Path, experiment: str | None) -> dict:
    q, ea = rec["q_over_p"], rec["axial_strain"]
    finite = np.isfinite(q)
    rec.update(index=run.index, overrides=yaml.safe_dump(run.overrides, sort_keys=False),
               finished=experiment is not None and rec["status"] == Status.COMPLETED,
               peak_q=float(np.max(q[finite])) if finite.any() else np.nan,
               reached_strain=float(np.max(ea)) if len(ea) else np.nan,
               result=f"{path.parent.name}/{path.name}")
    return rec


# ------------------------------------------------------------------------------ summary
def summary_rows(runs: list[Run], records: dict[str, dict]) -> list[dict]:
    """One row per run (SPEC §11) from the recorded runs: errors against the reference, Pareto."""
    ref = next(r for r in runs if r.reference)
    rr = records[ref.name]
    rows = []
    for r in runs:
        rec = records[r.name]
        # a run that stopped early (minimum step) is compared over the range it reached; one
        # with no curve (it failed at once, or crashed) has NaN errors; only finished runs
        # compete for the Pareto front
        rms, peak, common = curve_error(rr["axial_strain"], rr["q_over_p"],
                                        rec["axial_strain"], rec["q_over_p"])
        rows.append({"name": r.name, "status": rec["status"], "cause": rec["cause"],
                     "reference": r.reference, "wall_time": rec["wall_time"],
                     "dem_steps": rec["dem_steps"], "iterations": rec["iterations"],
                     "step_cuts": rec["step_cuts"], "error_rms": rms, "error_peak": peak,
                     "pareto": False, "peak_q": rec["peak_q"],
                     "reached_strain": rec["reached_strain"], "common_strain": common,
                     "finished": rec["finished"]})
    front = pareto_front([x["dem_steps"] for x in rows], [x["error_rms"] for x in rows],
                         [x["finished"] for x in rows])
    for x, p in zip(rows, front):
        x["pareto"] = bool(p)
    return rows


def _finish(f: h5py.File, runs: list[Run]) -> list[dict]:
    records = finished_runs(f)
    rows = summary_rows(runs, records)
    write_summary(f, rows)
    ref = next(r for r in rows if r["reference"])
    if records[ref["name"]]["finished"]:
        write_status(f.attrs, Status.COMPLETED, "")
    elif np.isfinite(ref["reached_strain"]) and len(records[ref["name"]]["axial_strain"]) > 1:
        write_status(f.attrs, Status.COMPLETED)
        f.attrs["status_cause"] = (f"reference run {ref['name']} stopped at axial strain "
                                   f"{ref['reached_strain']:.4g} ({ref['status']}): errors cover "
                                   "the range it reached")
    else:
        write_status(f.attrs, Status.FAILED)
        f.attrs["status_cause"] = (f"reference run {ref['name']} has no curve "
                                   f"({ref['status']}: {ref['cause']}): no error measured")
    return rows


def run_sweep(cfg: SweepConfig, out: Path, *, config_path: Path | None = None,
              overwrite: bool = False, resume: bool = False, workers: int | None = None,
              reporter: Reporter = SILENT) -> list[dict]:
    """Run the sweep into ``out`` (sweep.h5); returns the summary rows. Raises RunFailed (file
    complete) when the reference did not finish. A loop over the runs, each recorded in the
    file as it ends (``io/batch.BatchFile``: lock, --resume, --overwrite, statuses)."""
    out = Path(out)
    runs, base = plan(cfg, config_path, workers)
    stored = cfg.model_copy(update={"base": base})  # a resume checks the base's numbers too
    inputs = {getattr(r.config, k, None) for r in runs for k in ("revs", "ranking")} - {None}
    with BatchFile.open(out, "sweep", stored, overwrite=overwrite, resume=resume,
                        inputs=tuple(inputs), groups=("runs",)) as b:
        if not b.dest.resuming:
            for k, v in {"experiment": cfg.experiment, "reference": runs[0].name,
                         "keys": yaml.safe_dump(sorted({k for r in runs for k in r.overrides}))
                         }.items():
                b.f.attrs[k] = v
        folder, old = _open_runs_folder(b, out)
        ref_rec = finished_runs(b.f).get(runs[0].name) or {}
        if not b.complete:
            todo = b.todo({r.name: r for r in runs}, "runs recorded", reporter)
            for run in todo.values():
                reporter.log(f"[bold]sweep {cfg.name}[/]: run {run.index + 1}/{len(runs)} "
                             f"{run.name}" + (" (reference)" if run.reference else ""))
                path = folder / f"{run.index:03d}.h5"
                t0 = time.perf_counter()
                rec = run_one(run, cfg.experiment, path, reporter)
                if not np.isfinite(rec["wall_time"]):
                    rec["wall_time"] = time.perf_counter() - t0
                b.write(lambda f: write_run(f, run.name, rec))
                if run.reference:
                    ref_rec = rec
                reporter.log(_line(run, rec, ref_rec or None))
                if not cfg.keep_results:
                    path.unlink(missing_ok=True)
        rows = b.finish(lambda f: _finish(f, runs))
        failed = status_of(b.f.attrs["status"]) is Status.FAILED
        cause = str(b.f.attrs["status_cause"])
        if cause and not failed:   # the reference stopped early: errors cover what it reached
            reporter.warn(cause)
    # the new result is in place (committed): the old one's folder is no longer referred to
    for name in old:
        shutil.rmtree(runs_folder(out, name), ignore_errors=True)
    reporter.summary(summary_markdown(rows, cfg.name, out))
    if failed:
        raise RunFailed(f"{out}: {cause}; the other runs are recorded")
    return rows


def _open_runs_folder(b: BatchFile, out: Path) -> tuple[Path, set[str]]:
    """The folder this sweep writes its runs' files into, and the names of the old result's
    folders to remove once the new result is committed.

    A result and the runs' folder it refers to are replaced together: a replacement
    (--overwrite) writes its runs into a folder name the old result does not refer to and
    records it in the new file (RUNS_ATTR, each run's `result`); the rename of the finished
    file is the one moment the new pair takes the place of the old; the old folder is removed
    after it. A kill at any moment leaves the old result and every file it refers to as they
    were."""
    names = _folder_names(out)
    replacing = b.dest.work != out
    old = set()
    if replacing:
        old = _referenced(out)
        if old is None:  # unreadable: anything that exists may be what it refers to
            old = {n for n in names if runs_folder(out, n).exists()}
    if b.dest.resuming:
        stored = b.f.attrs.get(RUNS_ATTR)
        if stored is not None and attr_text(stored) not in names:
            raise InputError(f"{b.dest.work}: its {RUNS_ATTR} attribute {attr_text(stored)!r} is "
                             "not a runs' folder of this sweep (damaged file?)")
        folder = (runs_folder(out, attr_text(stored)) if stored is not None
                  else b.dest.work.with_suffix(".runs"))  # a file of the earlier layout
    elif not replacing:
        folder = runs_folder(out)
        if folder.exists() and any(folder.iterdir()):
            raise InputError(f"{folder}: exists without its sweep file; remove it or choose "
                             "another --out")
    else:
        name = next((n for n in names if n not in old), None)
        if name is None:
            raise InputError(f"{out}: refers to every runs' folder name a replacement could "
                             f"use ({names[0]}-2 ... -{GENERATIONS - 1}); remove the old "
                             "sweep first")
        folder = runs_folder(out, name)
        shutil.rmtree(folder, ignore_errors=True)  # left by a killed replacement: unused
    if not b.dest.resuming:
        b.f.attrs[RUNS_ATTR] = folder.name
        b.f.flush()
    folder.mkdir(parents=True, exist_ok=True)
    if replacing:
        b.dest.own(folder)  # a replacement that runs out of disk goes with its runs
    return folder, {n for n in old if n in names and n != folder.name}


def _line(run: Run, rec: dict, ref_rec: dict | None) -> str:
    text = (f"  {run.name}: {rec['status']}, {rec['wall_time']:.1f} s, "
            f"{rec['dem_steps']:.3g} particle-steps")
    if not rec["finished"]:
        return text + f" ({rec['cause']})"
    if ref_rec is not None and ref_rec["finished"] and not run.reference:
        rms, peak, _ = curve_error(ref_rec["axial_strain"], ref_rec["q_over_p"],
                                   rec["axial_strain"], rec["q_over_p"])
        text += f", error rms {rms:.3g} peak {peak:.3g}"
    return text


def summary_markdown(rows: list[dict], name: str, out: Path) -> str:
    lines = [f"sweep {name} -> {out}",
             "| run | status | wall s | particle-steps | Newton it. | cuts | error rms | "
             "error peak | peak q/σ0 | Pareto |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        status = r["status"] + (f" ({r['cause']})" if not r["finished"] and r["cause"] else "")
        lines.append(f"| {r['name']}{' (ref)' if r['reference'] else ''} | {status} | "
                     f"{r['wall_time']:.1f} | {r['dem_steps']:.3g} | {r['iterations']} | "
                     f"{r['step_cuts']} | {r['error_rms']:.3g} | {r['error_peak']:.3g} | "
                     f"{r['peak_q']:.4g} | {'*' if r['pareto'] else ''} |")
    return "\n".join(lines)
