"""Refresh the images in docs/ on purpose: run the tests that take them, then copy those whose names are docs images.

A test run writes its screenshots to a build directory, never to docs/ (the tree stays as it was). This script runs
the tests marked ``screenshots`` (the browser tests that photograph the dashboard, the lesson steps and the report)
with that output directory set to ``--out``, then, for every docs image (each ``docs/*.png``, and each image a
``docs/*.md`` page shows by a bare name, such as a new lesson step's ``teaching_<step>_900.png``), copies the file of
the same name from it and prints what changed, what is new, what stayed the same and what was not produced::

    python3 tools/screenshots.py                    # run, then copy into docs/ (if the tests passed)
    python3 tools/screenshots.py --dry-run          # run, report what would change, copy nothing
    python3 tools/screenshots.py --no-run           # copy from an earlier run's --out
    python3 tools/screenshots.py -- -k teaching     # extra pytest arguments after --

Then review ``git diff --stat docs/`` and commit the images you mean to change.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
DEFAULT_OUT = ROOT / "build" / "screenshots"


def run_tests(out: Path, extra: list[str]) -> int:
    """The screenshot tests with their output in ``out`` (emptied of earlier images first); pytest's exit code."""
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.png"):
        old.unlink()
    env = {**os.environ, "GEARVIZ_TEST_OUTPUT": str(out)}
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "screenshots", "tests/ui", *extra]
    print("$ GEARVIZ_TEST_OUTPUT=" + str(out), " ".join(cmd[1:]), flush=True)
    return subprocess.call(cmd, cwd=ROOT, env=env)


def doc_images() -> list[str]:
    """The names of the docs images: the ``docs/*.png`` files and the PNGs the ``docs/*.md`` pages show by a bare
    name (``![…](name.png)``), present yet or not."""
    names = {p.name for p in DOCS.glob("*.png")}
    for page in DOCS.glob("*.md"):
        names.update(re.findall(r"!\[[^\]]*\]\(([\w.-]+\.png)\)", page.read_text(encoding="utf-8")))
    return sorted(names)


def refresh(out: Path, dry_run: bool = False) -> dict[str, list[str]]:
    """Copy ``out/<name>`` over ``docs/<name>`` for each docs image (:func:`doc_images`); the names by outcome."""
    outcome: dict[str, list[str]] = {"changed": [], "new": [], "unchanged": [], "missing": []}
    for name in doc_images():
        doc, new = DOCS / name, out / name
        if not new.is_file():
            outcome["missing"].append(doc.name)
        elif not doc.is_file():
            outcome["new"].append(doc.name)
            if not dry_run:
                shutil.copyfile(new, doc)
        elif filecmp.cmp(new, doc, shallow=False):
            outcome["unchanged"].append(doc.name)
        else:
            outcome["changed"].append(doc.name)
            if not dry_run:
                shutil.copyfile(new, doc)
    return outcome


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    own = argv[:argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the tests' output directory (default: %(default)s)")
    ap.add_argument("--no-run", action="store_true", help="do not run the tests: copy from --out as it is")
    ap.add_argument("--dry-run", action="store_true", help="report what would change in docs/, copy nothing")
    ap.add_argument("--even-if-failed", action="store_true", help="copy even if some screenshot test failed")
    args = ap.parse_args(own)
    out = args.out.resolve()
    rc = 0
    if not args.no_run:
        rc = run_tests(out, extra)
        if rc != 0 and not args.even_if_failed:
            print(f"the screenshot tests failed (pytest exit code {rc}): docs/ left as it is", file=sys.stderr)
            return rc
    outcome = refresh(out, dry_run=args.dry_run)
    verb = "would change" if args.dry_run else "changed"
    for name in outcome["changed"]:
        print(f"{verb}: docs/{name}")
    for name in outcome["new"]:
        print(f"{'would add' if args.dry_run else 'added'}: docs/{name}")
    print(f"{len(outcome['changed'])} {verb}, {len(outcome['new'])} new, {len(outcome['unchanged'])} unchanged, "
          f"{len(outcome['missing'])} not produced")
    for name in outcome["missing"]:
        print(f"not produced (docs/{name} kept): no {out / name}", file=sys.stderr)
    return rc


if __name__ == "__main__":
    sys.exit(main())
