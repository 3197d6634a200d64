#!/usr/bin/env bash
# The time budget's benchmark: eval-localization of the same scan sets at several
# --time-budget-ms values, one table row per budget (success, wrong poses, latency percentiles,
# scans whose budget ran out), so that a bounded run is compared with the unbounded one (0)
# measured in the same session on the same machine.
#
#   bench/time_budget.sh --ishot build/tools/ishot --db MAP --model MODEL --intensity LUT \
#     --out DIR [--budgets "0 1000 300"] SETDIR...
#
# Each budget's results.json and scans.csv go to DIR/budget-<ms>/. Needs python3 (standard
# library only) to read the JSON.
set -euo pipefail

usage() {
  sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
}

ishot="" db="" model="" intensity="" out="" budgets="0 1000 300"
sets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --ishot) ishot="$2"; shift 2 ;;
    --db) db="$2"; shift 2 ;;
    --model) model="$2"; shift 2 ;;
    --intensity) intensity="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --budgets) budgets="$2"; shift 2 ;;
    -h|--help) usage ;;
    -*) echo "time_budget.sh: unknown option $1" >&2; usage ;;
    *) sets+=("$1"); shift ;;
  esac
done
if [[ -z "$ishot" || -z "$db" || -z "$out" || ${#sets[@]} -eq 0 ]]; then
  echo "time_budget.sh: give --ishot, --db, --out and at least one scan set" >&2
  usage
fi

extra=()
[[ -n "$model" ]] && extra+=(--model "$model")
[[ -n "$intensity" ]] && extra+=(--intensity "$intensity")

mkdir -p "$out"
for b in $budgets; do
  "$ishot" eval-localization --db "$db" "${extra[@]}" --time-budget-ms "$b" \
    --out "$out/budget-$b" --scans "${sets[@]}" > "$out/budget-$b.log" 2>&1 ||
    { echo "time_budget.sh: eval-localization at $b ms failed, see $out/budget-$b.log" >&2; exit 1; }
done

python3 - "$out" $budgets <<'EOF'
import json, sys
out, budgets = sys.argv[1], sys.argv[2:]
print(f"{'budget ms':>9} {'scans':>6} {'success':>8} {'wrong':>6} {'median s':>9} "
      f"{'p90 s':>7} {'p99 s':>7} {'max s':>7} {'exhausted':>9}")
for b in budgets:
    with open(f"{out}/budget-{b}/results.json") as f:
        o = json.load(f)["pipelines"]["ishot-voting"]["overall"]
    print(f"{b:>9} {o['scans']:>6} {100 * o['success_rate']:>7.1f}% {o['wrong_poses']:>6} "
          f"{o['median_s']:>9.3f} {o['p90_s']:>7.3f} {o['p99_s']:>7.3f} {o['max_s']:>7.3f} "
          f"{o['budget_exhausted']:>9}")
EOF
