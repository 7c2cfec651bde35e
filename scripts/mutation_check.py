"""Show that tests fail when the code they check is broken: for each mutation of
``scripts/mutations.json`` (a file, one exact text to replace, its replacement, and the test
that guards it), copy the tree, apply the mutation, run that test, and report whether it
failed (it must). Usage, from the repository root with the venv active:

    python scripts/mutation_check.py [scripts/mutations.json]

Prints one JSON line per mutation; exits 1 if any mutated test still passed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def check(m: dict, tree: Path) -> dict:
    if tree.exists():
        shutil.rmtree(tree)
    shutil.copytree(ROOT, tree, ignore=shutil.ignore_patterns(".git", ".venv", "__pycache__",
                                                              "datasets", "runs"))
    path = tree / m["file"]
    text = path.read_text()
    if m["old"] not in text:
        return {"name": m["name"], "failed": None, "why": "the text to mutate is gone"}
    path.write_text(text.replace(m["old"], m["new"], 1))
    env = {**os.environ, "PYTHONPATH": str(tree)}
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                          m["test"]], cwd=tree, env=env, capture_output=True, text=True)
    first = next((ln for ln in run.stdout.splitlines() if ln.startswith("E ")), "")
    return {"name": m["name"], "failed": run.returncode != 0, "why": first.strip()[:160]}


def main() -> int:
    muts = json.loads(Path(sys.argv[1] if len(sys.argv) > 1 else
                           ROOT / "scripts" / "mutations.json").read_text())
    survived = 0
    with tempfile.TemporaryDirectory(prefix="p2p-mut-") as tmp:
        for m in muts:
            r = check(m, Path(tmp) / "tree")
            survived += r["failed"] is not True
            print(json.dumps(r), flush=True)
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
