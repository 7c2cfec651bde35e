"""``p2p-bench run``: one table of the paper, every cell trained and evaluated, resumably.

A *training cell* is (table, method, number of demos, training seed); it makes one
checkpoint, which is evaluated on each of the table's test settings (block insertion: ID
and OOD; shelf: fully accessible and limited workspace, the same test scenes with the
ball constraint on). Each evaluation writes one CSV of per-episode rows
(:data:`p2p_bench.methods.evaluation.COLUMNS`). The sizes come from a
:class:`p2p_bench.tables.profiles.Profile`.

The runs folder (``--runs``)::

    run.json                                the profile; a run with another profile refuses
    data/<task>-<setting>-train/            a demos task's episode store (p2p-gen's format)
    trials/<table>/                         a trial-and-error task's rounds (p2p-bench
                                            trials' folder: round-R/store, round-R/
                                            pick2place.pt, rounds.csv), every method's data
    checkpoints/<table>/<cell>.pt           one per training cell
    checkpoints/shell_unet.pt               the learned shell's UNet (train-shell), which
                                            Pick2Place's evaluations decide on (block
                                            insertion's unframed object view)
    checkpoints/shell_unet-fill70.pt        the same for an object view framed to 70% of
                                            the image (the shelf's)
    checkpoints/<table>/<cell>.losses.csv   its loss per optimiser step
    rows/<table>/<method>/<setting>-<cell>.csv   per-episode rows (+ .json: the eval config)
    rows/<table>/<rung>/<setting>-<rung>.csv     the ladder's rows (oracle, oracle-choice)
    rows/<table>/<method>/<column>.skip.json     a cell that could not be computed, and why

A method that evaluates another's checkpoints (:attr:`Method.checkpoint_of`: the
``pick2place-oracle-shell`` ablation) has its own rows and shares that method's checkpoint,
trained once. The ladder's rungs (:data:`p2p_bench.tables.paper.LADDER`) train on nothing: a run
evaluates them first, on the same test episodes, where the task allows them
(:func:`run_ladder`).

Caching: a finished evaluation's CSV appears only when complete (written aside, then
renamed), and a checkpoint likewise; a rerun skips both, so a killed run resumes at the
stage it was in, and an evaluation cut off resumes after its last finished episode (its
journal, :mod:`p2p_bench.methods.evaluation`). ``hours`` starts no stage and no test episode
after that long (a training stage runs to its end), so a long profile spans several bounded
runs. Training data: see :mod:`p2p_bench.tables.profiles`.
"""

from __future__ import annotations

import json
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from p2p_bench.methods import get_method
from p2p_bench.methods.evaluation import EvalConfig, evaluate
from p2p_bench.methods.trials import LABELS, round_stores, run_trials
from p2p_bench.micro.shell import run_train_shell
from p2p_bench.tables.paper import COLUMNS, LADDER, METHOD_ORDER, PAPER_TABLES
from p2p_bench.tables.profiles import Profile
from p2p_data.config import to_dict
from p2p_data.errors import UserError
from p2p_data.generation.cluster import dask_client
from p2p_data.generation.config import GenConfig
from p2p_data.generation.generate import RunOptions, default_workers, generate
from p2p_data.tasks import get_task


def _settings(table: str) -> tuple[str, ...]:
    """The test settings that are the table's columns (a task may have more: block
    insertion's parallel-jaw settings are run by hand, ``p2p-bench evaluate``)."""
    return tuple(PAPER_TABLES[table].settings)


@dataclass(frozen=True)
class TrainCell:
    """What one checkpoint is trained on (module docstring); ``n_demos`` 0 for the shelf."""

    table: str
    method: str
    n_demos: int
    seed: int

    @property
    def name(self) -> str:
        n = f"-n{self.n_demos}" if PAPER_TABLES[self.table].demos else ""
        return f"{self.method}{n}-s{self.seed}"

    @property
    def trained_as(self) -> str:
        """The method whose checkpoint the cell evaluates (itself, or the one it ablates)."""
        return get_method(self.method).checkpoint_of or self.method

    def column(self, setting: str) -> str:
        column = PAPER_TABLES[self.table].column(setting, self.n_demos)
        assert column is not None, (self.table, setting, self.n_demos)
        return column


def plan(table: str, profile: Profile, methods: tuple[str, ...], seeds: tuple[int, ...]
         ) -> list[TrainCell]:
    """The training cells of ``table``: methods in the paper's order, fewest demos first."""
    demos = profile.demos if PAPER_TABLES[table].demos else (0,)
    return [TrainCell(table, m, n, s) for n in demos for m in METHOD_ORDER if m in methods
            for s in seeds]


def rows_path(runs: Path, cell: TrainCell, setting: str) -> Path:
    return runs / "rows" / cell.table / cell.method / f"{setting}-{cell.name}.csv"


def checkpoint_path(runs: Path, cell: TrainCell) -> Path:
    trained = TrainCell(cell.table, cell.trained_as, cell.n_demos, cell.seed)
    return runs / "checkpoints" / cell.table / f"{trained.name}.pt"


def object_view_fill(table: str) -> float | None:
    """How the task's object view is framed (:mod:`p2p_data.sim.object_view`): a learned
    shell's UNet is trained for one framing."""
    return get_task(table).object_view().fill


def shell_path(runs: Path, table: str) -> Path:
    """The runs folder's learned shell UNet for the object view of ``table``'s task."""
    fill = object_view_fill(table)
    name = "shell_unet.pt" if fill is None else f"shell_unet-fill{round(100 * fill)}.pt"
    return runs / "checkpoints" / name


def needs_shell(cells: list[TrainCell]) -> bool:
    """Whether any of ``cells`` decides on the learned shell."""
    return any(get_method(c.method).shell == "learned" for c in cells)


def train_shell(runs: Path, table: str, profile: Profile, progress: bool,
                say: Callable[[str], None]) -> Path:
    """The runs folder's learned shell UNet for ``table``'s object view, trained unless it
    exists (aside, renamed)."""
    out, fill = shell_path(runs, table), object_view_fill(table)
    if not out.exists():
        framed = "" if fill is None else f", views framed to {round(100 * fill)}%"
        say(f"train the learned shell: {profile.shell_objects} synthetic objects x "
            f"{profile.shell_views} views{framed}, {profile.shell_steps} steps")
        out.parent.mkdir(parents=True, exist_ok=True)
        part = out.with_suffix(".part")
        run_train_shell(profile.shell_config(fill), part, progress)
        os.replace(part, out)
    return out


def skip_path(runs: Path, table: str, method: str, column: str) -> Path:
    return runs / "rows" / table / method / f"{column}.skip.json"


def columns_with_rows(runs: Path, table: str, method: str) -> set[str]:
    """The columns of ``table`` for which ``runs`` holds rows of ``method`` (any seed)."""
    pattern = re.compile(rf"^(\w+)-{re.escape(method)}(?:-n(\d+))?-s\d+\.csv$")
    out = set()
    for path in (runs / "rows" / table / method).glob("*.csv"):
        m = pattern.match(path.name)
        if m and m.group(1) in _settings(table):
            out.add(TrainCell(table, method, int(m.group(2) or 0), 0).column(m.group(1)))
    return out


def write_skip(runs: Path, table: str, method: str, column: str, reason: str) -> None:
    """Record why a cell has no rows (read by :mod:`p2p_bench.tables.report`)."""
    path = skip_path(runs, table, method, column)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"table": table, "method": method, "column": column,
                                "reason": reason}, indent=2) + "\n")


@dataclass(frozen=True)
class TestObjects:
    """The test episodes' object set (a task with object sets: shelf ``ycb-like``, the
    default, or ``ycb`` from ``ycb_root``)."""

    test_set: str = ""
    ycb_root: str = ""


def claim_runs(runs: Path, profile: Profile, objects: TestObjects = TestObjects()) -> None:
    """Create ``runs`` for ``profile`` (and test objects), or check that it was made with the
    same ones."""
    meta = runs / "run.json"
    want: dict = {"profile": to_dict(profile)}
    if objects.test_set:
        want["test_objects"] = to_dict(objects)
    if meta.exists():
        had = json.loads(meta.read_text())
        if had != want:
            raise UserError(f"{runs} holds runs of profile {had['profile']['name']!r} with "
                            f"other sizes or test objects ({had.get('test_objects', 'default')})"
                            f"; mixing them would pool unlike results. Use another --runs "
                            f"folder")
        return
    runs.mkdir(parents=True, exist_ok=True)
    meta.write_text(json.dumps(want, indent=2) + "\n")


def trials_path(runs: Path, table: str) -> Path:
    """Where a trial-and-error table's rounds are kept (:mod:`p2p_bench.methods.trials`)."""
    return runs / "trials" / table


def train_stores(runs: Path, table: str, profile: Profile, progress: bool,
                 scheduler: str | None = None) -> tuple[Path, ...]:
    """Make (or reuse) the table's training stores (:mod:`p2p_bench.tables.profiles`): a
    demos task's one store (on the Dask cluster at ``scheduler`` when given), or the stores
    of a trial-and-error task's rounds, run here on the runs folder's learned shell (which
    must exist: :func:`train_shell`)."""
    if not get_task(table).learns_from_demos:
        cfg = profile.trials_config(table, shell_path(runs, table))
        run_trials(cfg, trials_path(runs, table), progress)
        return round_stores(trials_path(runs, table), cfg.rounds)
    gen = GenConfig(task=table, n=max(profile.demos), split="train")
    out = runs / "data" / f"{gen.task}-{gen.setting}-train"
    generate(gen, RunOptions(out, workers=default_workers(), resume=True, progress=progress,
                             scheduler=scheduler))
    return (out,)


def train_cell(cell: TrainCell, stores: tuple[Path, ...], profile: Profile, out: Path,
               progress: bool, runs: Path | None = None) -> None:
    """Train one cell's checkpoint into ``out`` (written aside, then renamed) on ``stores``;
    ``runs``: the runs folder, whose learned shell UNet and trial-and-error labels
    Pick2Place trains on where it learned by trial and error."""
    part = out.with_suffix(".part")
    part.parent.mkdir(parents=True, exist_ok=True)
    shell = str(shell_path(runs, cell.table)) if runs else ""
    labels = str(trials_path(runs, cell.table) / LABELS) if runs else ""
    get_method(cell.trained_as).train(profile.train_request(
        cell.trained_as, cell.table, tuple(map(str, stores)), cell.n_demos, cell.seed,
        shell, labels), part, progress)
    os.replace(part, out)


def evaluate_cell(cell: TrainCell, setting: str, ckpt: Path, profile: Profile, out: Path,
                  progress: bool, objects: TestObjects = TestObjects(),
                  shell: Path | None = None, stop_at: float | None = None) -> bool:
    """Evaluate one checkpoint on one setting's test episodes into ``out`` (aside, renamed);
    ``shell``: the learned shell's UNet, for a method that decides on it. False where
    ``stop_at`` (:func:`time.monotonic`) came first: the finished episodes wait in the
    evaluation's journal for the next run (:mod:`p2p_bench.methods.evaluation`)."""
    part = out.with_suffix(".part")
    cfg = EvalConfig(task=cell.table, setting=setting, episodes=profile.test_episodes,
                     method=cell.method, test_set=objects.test_set, ycb_root=objects.ycb_root,
                     shell_checkpoint=str(shell) if shell else "")
    if evaluate(cfg, ckpt, part, progress, stop_at) is None:
        return False
    os.replace(part, out)
    return True


def skip_unplanned(runs: Path, table: str, profile: Profile, methods: tuple[str, ...]) -> None:
    """Record a reason for every cell of ``table`` this run does not compute and no earlier
    run has rows for; a method that ``methods`` leaves out keeps a reason an earlier run or
    a person recorded (it says more than "left out")."""
    for m in METHOD_ORDER:
        done = columns_with_rows(runs, table, m)
        for col in COLUMNS[table]:
            if col in done:  # and a reason an earlier run left is stale
                skip_path(runs, table, m, col).unlink(missing_ok=True)
                continue
            n = PAPER_TABLES[table].demos_of(col)
            if m not in methods:
                if not skip_path(runs, table, m, col).exists():
                    write_skip(runs, table, m, col, f"not run: --methods left {m} out")
            elif PAPER_TABLES[table].demos and n not in profile.demos:
                write_skip(runs, table, m, col, f"not run: profile {profile.name} trains on "
                           f"{', '.join(map(str, profile.demos))} demos only")


@dataclass
class Progress:
    """Stage counter with elapsed time and an ETA from the stages done so far."""

    total: int
    say: Callable[[str], None]
    start: float = 0.0
    done: int = 0
    worked: int = 0

    def stage(self, what: str) -> None:
        self.done += 1
        spent = time.perf_counter() - self.start
        eta = (f", ETA {_hms(spent / self.worked * (self.total - self.done + 1))}"
               if self.worked else "")
        self.say(f"[{self.done}/{self.total}] {what} (elapsed {_hms(spent)}{eta})")


def _say(line: str) -> None:
    print(line, flush=True)  # flushed: a run's log is followed while it runs


def _hms(s: float) -> str:
    s = int(s)
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def _train_or_skip(cell: TrainCell, stores: tuple[Path, ...], profile: Profile, runs: Path,
                   progress: bool) -> bool:
    """Train the cell's checkpoint; on a one-line training failure record it for every
    setting of the cell and return False."""
    try:
        train_cell(cell, stores, profile, checkpoint_path(runs, cell), progress, runs)
    except UserError as exc:
        for s in _settings(cell.table):
            write_skip(runs, cell.table, cell.method, cell.column(s), f"training failed: {exc}")
        return False
    return True


def _evaluate_setting(cell: TrainCell, setting: str, profile: Profile, runs: Path,
                      progress: bool, objects: TestObjects, stop_at: float | None = None
                      ) -> bool:
    shell = shell_path(runs, cell.table) if needs_shell([cell]) else None
    if not evaluate_cell(cell, setting, checkpoint_path(runs, cell), profile,
                         rows_path(runs, cell, setting), progress, objects, shell, stop_at):
        return False
    # an earlier run's reason for this cell's emptiness no longer holds
    skip_path(runs, cell.table, cell.method, cell.column(setting)).unlink(missing_ok=True)
    return True


def run_cell(cell: TrainCell, stores: tuple[Path, ...], profile: Profile, runs: Path,
             objects: TestObjects = TestObjects(), progress: bool = False) -> dict[str, int]:
    """One training cell whole: train its checkpoint unless it exists, then evaluate every
    setting without rows (the same files as a local run); counts of evaluations run, kept
    and skipped. What a cluster worker runs (:func:`run_table` with ``scheduler``)."""
    counts = {"run": 0, "cached": 0, "skipped": 0, "left": 0}
    settings = _settings(cell.table)
    if not checkpoint_path(runs, cell).exists() and not _train_or_skip(cell, stores, profile,
                                                                       runs, progress):
        counts["skipped"] += len(settings)
        return counts
    for s in settings:
        if rows_path(runs, cell, s).exists():
            counts["cached"] += 1
            continue
        _evaluate_setting(cell, s, profile, runs, progress, objects)
        counts["run"] += 1
    return counts


def run_cells(cells: list[TrainCell], stores: tuple[Path, ...], profile: Profile, runs: Path,
              objects: TestObjects = TestObjects(), progress: bool = False
              ) -> dict[str, int]:
    """:func:`run_cell` for each of ``cells`` in turn (cells sharing one checkpoint: the
    first trains it), their counts summed."""
    counts = {"run": 0, "cached": 0, "skipped": 0, "left": 0}
    for cell in cells:
        for key, n in run_cell(cell, stores, profile, runs, objects, progress).items():
            counts[key] += n
    return counts


def _on_cluster(scheduler: str, todo: list[TrainCell], stores: tuple[Path, ...],
                profile: Profile,
                runs: Path, objects: TestObjects, say: Callable[[str], None],
                counts: dict[str, int]) -> dict[str, int]:
    """The cells of ``todo`` as tasks on the cluster's workers, one per checkpoint (an
    ablation's cell runs after the cell that trains its checkpoint), reported as they
    end."""
    from distributed import as_completed

    groups: dict[Path, list[TrainCell]] = {}
    for c in todo:
        groups.setdefault(checkpoint_path(runs, c), []).append(c)
    start = time.perf_counter()
    with dask_client(scheduler) as client:
        futures = {client.submit(run_cells, cells, stores, profile, runs, objects, pure=False,
                                 key=f"p2p-cell-{cells[0].table}-{cells[0].name}-{id(todo)}"):
                   cells for cells in groups.values()}
        for k, future in enumerate(as_completed(futures), 1):
            got = future.result()
            for key, n in got.items():
                counts[key] += n
            names = " + ".join(c.name for c in futures[future])
            say(f"[{k}/{len(groups)}] {names} on {todo[0].table}: "
                f"{got['run']} evaluations run, {got['skipped']} skipped (elapsed "
                f"{_hms(time.perf_counter() - start)})")
    return counts


def ladder_rows_path(runs: Path, table: str, method: str, setting: str) -> Path:
    return runs / "rows" / table / method / f"{setting}-{method}.csv"


def run_ladder(table: str, profile: Profile, runs: Path, objects: TestObjects,
               progress: bool, say: Callable[[str], None], stop_at: float | None = None
               ) -> dict[str, int]:
    """The ladder's rows (``oracle``, ``oracle-choice``: nothing to train) on every setting's
    test episodes, where the task allows them; a skip reason where it does not. None is
    started, and no test episode, after ``stop_at`` (:func:`time.monotonic`; those
    evaluations are counted ``left``)."""
    counts = {"run": 0, "cached": 0, "skipped": 0, "left": 0}
    for method in LADDER:
        try:
            get_method(method).check_task(table)
        except UserError as exc:
            for col in COLUMNS[table]:
                write_skip(runs, table, method, col, f"not run: {exc}")
            counts["skipped"] += len(_settings(table))
            continue
        for setting in _settings(table):
            out = ladder_rows_path(runs, table, method, setting)
            if out.exists():
                counts["cached"] += 1
                continue
            if stop_at is not None and time.monotonic() > stop_at:
                counts["left"] += 1
                continue
            say(f"ladder: {method} on {table} {setting}")
            part = out.with_suffix(".part")
            if evaluate(EvalConfig(task=table, setting=setting, episodes=profile.test_episodes,
                                   method=method, test_set=objects.test_set,
                                   ycb_root=objects.ycb_root), None, part, progress,
                        stop_at) is None:
                counts["left"] += 1
                continue
            os.replace(part, out)
            counts["run"] += 1
    return counts


def _check_table(table: str, profile: Profile, methods: tuple[str, ...]) -> None:
    if table not in COLUMNS:
        raise UserError(f"table must be one of {', '.join(COLUMNS)}, got {table!r}")
    bad = [m for m in methods if m not in METHOD_ORDER]
    if bad or not methods:
        raise UserError(f"methods must be among {', '.join(METHOD_ORDER)}, got {list(methods)}")
    demos = PAPER_TABLES[table].demos
    if demos and not set(profile.demos) <= set(demos):
        raise UserError(f"{table}'s table has {', '.join(map(str, demos))} demos; profile "
                        f"asks {profile.demos}")


def run_table(table: str, profile: Profile, runs: Path, methods: tuple[str, ...] = METHOD_ORDER,
              seeds: tuple[int, ...] | None = None, hours: float | None = None,
              progress: bool = True, say: Callable[[str], None] = _say,
              objects: TestObjects = TestObjects(), scheduler: str | None = None
              ) -> dict[str, int]:
    """Every cell of ``table`` (module docstring); counts of stages run, cached, skipped and
    left for a later run. ``objects``: the test episodes' object set (validated up front).
    ``scheduler``: run each cell (training, then its evaluations) as one task on that Dask
    cluster, whose workers must reach ``runs`` at the same path; ``hours`` is then refused.
    Pick2Place's learned shell is trained here first, where a planned cell decides on it."""
    _check_table(table, profile, methods)
    if scheduler and hours is not None:
        raise UserError("--hours bounds a local run; on a cluster every cell runs at once")
    EvalConfig(task=table, method=methods[0], test_set=objects.test_set,
               ycb_root=objects.ycb_root).gen_config().task_config()
    runs, seeds = Path(runs), tuple(seeds if seeds is not None else profile.seeds)
    claim_runs(runs, profile, objects)
    skip_unplanned(runs, table, profile, methods)
    settings = _settings(table)
    cells = plan(table, profile, methods, seeds)
    todo = [c for c in cells if not all(rows_path(runs, c, s).exists() for s in settings)]
    counts = {"run": 0, "cached": sum(len(settings) for c in cells if c not in todo),
              "skipped": 0, "left": 0}
    stop_at = None if hours is None else time.monotonic() + 3600 * hours
    for key, n in run_ladder(table, profile, runs, objects, progress, say, stop_at).items():
        counts[key] += n
    if not todo:
        return counts
    if needs_shell(todo) or not get_task(table).learns_from_demos:  # the rounds use it
        train_shell(runs, table, profile, progress, say)
    stores = train_stores(runs, table, profile, progress, scheduler)
    if scheduler:
        return _on_cluster(scheduler, todo, tuple(s.absolute() for s in stores), profile,
                           runs.absolute(), objects, say, counts)
    return _locally(todo, stores, profile, runs, objects, stop_at, progress, say, counts)


def _locally(todo: list[TrainCell], stores: tuple[Path, ...], profile: Profile, runs: Path,
             objects: TestObjects, stop_at: float | None, progress: bool,
             say: Callable[[str], None], counts: dict[str, int]) -> dict[str, int]:
    """Every stage of ``todo`` here, one at a time, none started (and no test episode)
    after ``stop_at`` (:func:`time.monotonic`)."""
    table, settings = todo[0].table, _settings(todo[0].table)
    bar = Progress(total=sum((not checkpoint_path(runs, c).exists())
                             + sum(not rows_path(runs, c, s).exists() for s in settings)
                             for c in todo), say=say, start=time.perf_counter())

    def over() -> bool:
        return stop_at is not None and time.monotonic() > stop_at

    for cell in todo:
        ckpt, outs = checkpoint_path(runs, cell), [rows_path(runs, cell, s) for s in settings]
        if not ckpt.exists():
            if over():
                counts["left"] += sum(not o.exists() for o in outs)
                continue
            bar.stage(f"train {cell.name} on {table}")
            if not _train_or_skip(cell, stores, profile, runs, progress):
                counts["skipped"] += len(settings)
                continue
            bar.worked += 1
        for s, out in zip(settings, outs, strict=True):
            if out.exists():
                counts["cached"] += 1
            elif over():
                counts["left"] += 1
            else:
                bar.stage(f"evaluate {cell.name} on {table} {s}, {profile.test_episodes} "
                          f"episodes")
                if not _evaluate_setting(cell, s, profile, runs, progress, objects, stop_at):
                    say(f"{cell.name} on {table} {s}: --hours reached; its finished "
                        f"episodes wait in its journal for the next run")
                    counts["left"] += 1
                    continue
                bar.worked += 1
                counts["run"] += 1
    return counts
