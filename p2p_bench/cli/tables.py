"""``p2p-bench run`` and ``report``: the paper's tables (:mod:`p2p_bench.tables`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from p2p_bench.tables.harness import TestObjects, run_table
from p2p_bench.tables.paper import METHOD_ORDER, TABLES
from p2p_bench.tables.profiles import PROFILES
from p2p_bench.tables.report import markdown, report
from p2p_data.cli.common import add_test_objects, ycb_root
from p2p_data.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``run`` and ``report``."""
    ru = sub.add_parser("run", help="one paper table end to end: data, training and "
                                    "evaluation of every cell, cached and resumable",
                        description="Make (or reuse) the table's datasets, train each method "
                                    "for each cell (demos x seed), evaluate each checkpoint on "
                                    "the table's test settings and write per-episode rows "
                                    "under --runs. Finished stages are kept: a rerun skips "
                                    "them, a killed run resumes.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ru.add_argument("--table", choices=TABLES, required=True)
    ru.add_argument("--profile", choices=sorted(PROFILES), default="smoke",
                    help="sizes (p2p_bench/tables/profiles.py): smoke for CI, cpu for this "
                         "machine, paper for the paper's counts")
    ru.add_argument("--methods", nargs="+", choices=METHOD_ORDER, default=list(METHOD_ORDER))
    ru.add_argument("--seeds", type=int, nargs="+", help="training seeds (default: the "
                    "profile's)")
    ru.add_argument("--runs", type=Path, help="runs folder (default: runs/<profile>)")
    ru.add_argument("--hours", type=float, help="start no new stage or test episode after "
                    "this many hours; rerun the same command to continue (an evaluation "
                    "resumes after its last finished episode)")
    add_test_objects(ru)
    ru.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run each cell (training, then its evaluations) as one task on this "
                         "Dask scheduler's workers (tcp://HOST:8786); they must reach --runs "
                         "at the same path. pip install 'pick2place[cluster]'")
    ru.add_argument("--no-progress", action="store_true", help="no progress bars")
    ru.set_defaults(func=_run)
    rp = sub.add_parser("report", help="the paper's tables as CSV from a runs folder",
                        description="Pool the per-episode rows under RUNS/rows into the "
                                    "paper's two tables (success %%), a long CSV with 95%% "
                                    "Wilson intervals and the paper's values, and print them "
                                    "as markdown.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    rp.add_argument("--runs", type=Path, required=True, help="made by p2p-bench run")
    rp.add_argument("--out", type=Path, help="folder for the CSVs (default: --runs)")
    rp.add_argument("--figures", action="store_true",
                    help="also draw success against demos, and affordance maps of test "
                         "episodes where a Pick2Place checkpoint is in --runs")
    rp.set_defaults(func=_report)


def _run(args: argparse.Namespace) -> None:
    if args.hours is not None and args.hours <= 0:
        raise UserError(f"--hours must be > 0, got {args.hours}")
    runs = args.runs or Path("runs") / args.profile
    c = run_table(args.table, PROFILES[args.profile], runs, tuple(args.methods),
                  None if args.seeds is None else tuple(args.seeds), args.hours,
                  progress=not args.no_progress,
                  objects=TestObjects(args.test_set, ycb_root(args)), scheduler=args.scheduler)
    left = (f"; {c['left']} left for a later run (rerun the same command)" if c["left"]
            else "")
    print(f"{args.table} ({args.profile}): {c['run']} evaluations run, {c['cached']} kept "
          f"from earlier runs, {c['skipped']} could not be computed{left}; rows under "
          f"{runs / 'rows'}; tables: p2p-bench report --runs {runs}")


def _report(args: argparse.Namespace) -> None:
    out = args.out or args.runs
    cells, files, left_out = report(args.runs, out)
    print(markdown(cells))
    if left_out:
        print("\nrows outside the paper's cells, left out: "
              + "; ".join(f"{k}: {v}" for k, v in sorted(left_out.items())))
    if args.figures:
        from p2p_bench.tables.figures import draw_figures
        files += draw_figures(cells, args.runs, out)
    print("\nwrote " + ", ".join(str(f) for f in files))
