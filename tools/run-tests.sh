#!/usr/bin/env bash
# Set up everything the tests need on a fresh machine (Python 3.11+, Debian), then run them.
# Used as is by .ci/run. Extra arguments go to the main pytest run.
#
# 1. the package with its test extra (newest releases pyproject.toml allows), ruff, the whole suite;
# 2. a second venv, build/venv-minimum, of the oldest versions pyproject.toml declares (constraints/minimum.txt):
#    ruff, the core tests and one browser test of the first tab (tests/ui/test_first_tab_smoke.py);
# 3. the tests leave the tree as they found it: `git status --porcelain` after them equals the one before.
# Any step failing (pytest collecting no test included) makes the run fail; every step runs regardless.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x /usr/bin/chromium ]; then
  export DEBIAN_FRONTEND=noninteractive
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends chromium fonts-dejavu-core
fi

# pytest's exit code, 5 (no test collected) counted as a failure
run_pytest() {
  local py=$1; shift
  local rc=0
  "$py" -m pytest -q -p no:cacheprovider "$@" || rc=$?
  if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests: that is a failure here" >&2
    rc=1
  fi
  return "$rc"
}

python3 -m pip install -q --disable-pip-version-check -e '.[test]'
in_git=0
before=""
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  in_git=1
  before=$(git status --porcelain)
fi
python3 -m ruff check .
rc_main=0
run_pytest python3 "$@" || rc_main=$?

# the declared minimum versions; the venv is rebuilt whenever the constraints or pyproject.toml change
venv=build/venv-minimum
stamp=$(cat constraints/minimum.txt pyproject.toml | sha256sum | cut -d' ' -f1)
rc_min=0
t0=$(date +%s)
if [ "$(cat "$venv/.constraints-sha256" 2>/dev/null)" != "$stamp" ]; then
  rm -rf "$venv"
  python3 -m venv "$venv"
  if "$venv/bin/python" -m pip install -q --disable-pip-version-check -c constraints/minimum.txt -e '.[test]'; then
    echo "$stamp" > "$venv/.constraints-sha256"
  else
    echo "the declared minimum versions (constraints/minimum.txt) do not install" >&2
    rc_min=1
  fi
fi
if [ "$rc_min" -eq 0 ]; then
  echo "--- the declared minimum versions (constraints/minimum.txt, $venv)"
  "$venv/bin/python" -m ruff check . || rc_min=$?
  run_pytest "$venv/bin/python" tests/core tests/ui/test_first_tab_smoke.py || rc_min=$?
fi
echo "--- minimum-versions step: $(( $(date +%s) - t0 )) s, exit $rc_min"

rc_tree=0
if [ "$in_git" -eq 1 ]; then
  after=$(git status --porcelain)
  if [ "$before" != "$after" ]; then
    echo "the tests changed the tree (git status --porcelain, before → after):" >&2
    diff <(printf '%s\n' "$before") <(printf '%s\n' "$after") >&2 || true
    rc_tree=1
  fi
fi

[ "$rc_main" -ne 0 ] && exit "$rc_main"
[ "$rc_min" -ne 0 ] && exit "$rc_min"
exit "$rc_tree"
