#!/usr/bin/env bash
# Does a refactor change behaviour? Runs the same 400-step state training run (peg, PAKT, seed 0,
# one thread, 100-trial final evaluation) and a 100-trial pakt-eval of its checkpoint from the
# wheels of two revisions, each in its own venv, and compares progress.csv, summary.json and
# eval.json column by column (wall-clock columns excepted). Bit-identical only on one machine.
#   tools/same_behaviour.sh BEFORE_REV [AFTER_REV]   (AFTER_REV default: the working tree)
# ~10 minutes on 2 cores, most of it the two installs.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=${SAME_BEHAVIOUR_DIR:-$(mktemp -d)}
trap 'git -C "$repo" worktree remove --force "$work/src-before" 2> /dev/null || true
      git -C "$repo" worktree remove --force "$work/src-after" 2> /dev/null || true' EXIT
run() {  # run NAME SRC
  local name=$1 src=$2 out=$work/$1
  rm -rf "$out" && mkdir -p "$out"
  (cd "$src" && python3 -m pip wheel -q --no-deps . -w "$out/wheel") > /dev/null
  python3 -m venv "$out/venv"
  "$out/venv/bin/pip" install -q "$(ls "$out"/wheel/pakt-*.whl)[rl]" > /dev/null
  (cd "$out" && OMP_NUM_THREADS=1 "$out/venv/bin/pakt-train" +task=peg obs=state max_env_steps=400 \
      final_eval_trials=100 progress=false hydra.run.dir="$out/train" > "$out/train.log" 2>&1)
  (cd "$out" && OMP_NUM_THREADS=1 "$out/venv/bin/pakt-eval" +task=peg checkpoint="$out/train/checkpoint" \
      trials=100 out="$out/eval.json" hydra.run.dir="$out/evalrun" > "$out/eval.log" 2>&1)
}
git -C "$repo" worktree add -f "$work/src-before" "$1" > /dev/null
run before "$work/src-before"
if [ $# -ge 2 ]; then git -C "$repo" worktree add -f "$work/src-after" "$2" > /dev/null; run after "$work/src-after"
else run after "$repo"; fi
python3 - "$work" <<'PY'
import csv, json, sys
work = sys.argv[1]
rows = [list(csv.DictReader(open(f"{work}/{side}/train/progress.csv"))) for side in ("before", "after")]
assert len(rows[0]) == len(rows[1]), f"progress.csv rows: {len(rows[0])} vs {len(rows[1])}"
timing = lambda k: k == "wall_s" or k.startswith("policy_period_")  # noqa: E731 (measured on the wall clock)
diff = {k for a, b in zip(*rows) for k in a if not timing(k) and a[k] != b[k]}
summaries = [json.load(open(f"{work}/{side}/train/summary.json")) for side in ("before", "after")]
evals = [json.load(open(f"{work}/{side}/eval.json")) for side in ("before", "after")]
for s in summaries:
    s.pop("wall_s")
    s["acting"] = {k: v for k, v in s.get("acting", {}).items() if not timing(k)}
for e in evals: e.pop("checkpoint")
print(f"progress.csv: {len(rows[0])} rows, columns that differ (wall-clock ones excepted): {sorted(diff) or 'none'}")
print("summary.json:", "identical" if summaries[0] == summaries[1] else "DIFFERS")
print("eval.json:", "identical" if evals[0] == evals[1] else "DIFFERS")
sys.exit(1 if diff or summaries[0] != summaries[1] or evals[0] != evals[1] else 0)
PY
