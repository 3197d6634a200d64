#!/usr/bin/env bash
# The multi-seed evaluation: for every seed, simulate the scenario, calibrate the intensity,
# build the map, fit the voting model and evaluate the localization pipelines on the gator,
# pole and occlusion sets (the paper's; the "overall" rows) and, where the scenario has them, on
# the offroute, changed and dual sets apart (results-offroute/, results-changed/, results-dual/);
# then one table per seed and the mean and minimum over the seeds.
#
#   bench/eval_suite.sh --ishot build/tools/ishot --scenario paper --seeds 11,12,13 --out DIR \
#     [--pipelines ishot-voting,shot-global] [--time-budget-ms MS] [--threads N]
#
# DIR/seed-<S>/ holds the scenario, intensity.yaml, map.ishotdb, model.yaml and results/
# (eval-localization's results.json and scans.csv), results-offroute/, results-changed/ and
# results-dual/; a seed whose results.json exists is not run again. DIR/suite.json has every
# seed's overall row per pipeline and the mean and minimum, and the offroute, changed and dual
# rows.
# Needs python3 (standard library only) for the tables.
set -euo pipefail

usage() {
  sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
}

ishot="" scenario="paper" seeds="" out="" pipelines="ishot-voting" budget="" threads="2"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --ishot) ishot="$2"; shift 2 ;;
    --scenario) scenario="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --pipelines) pipelines="$2"; shift 2 ;;
    --time-budget-ms) budget="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    -h|--help) usage ;;
    *) echo "eval_suite.sh: unknown argument $1" >&2; usage ;;
  esac
done
if [[ -z "$ishot" || -z "$seeds" || -z "$out" ]]; then
  echo "eval_suite.sh: give --ishot, --seeds and --out" >&2
  usage
fi
if [[ ! "$seeds" =~ ^[0-9]+(,[0-9]+)*$ ]]; then
  echo "eval_suite.sh: --seeds must be whole numbers separated by commas, got '$seeds'" >&2
  exit 2
fi

eval_options=(--pipelines "$pipelines" --threads "$threads")
[[ -n "$budget" ]] && eval_options+=(--time-budget-ms "$budget")

# Runs one step, its output into a log; on failure says which and stops.
step() {
  local log="$1"
  shift
  "$@" > "$log" 2>&1 || { echo "eval_suite.sh: '$*' failed, see $log" >&2; exit 1; }
}

IFS=',' read -r -a seed_list <<< "$seeds"
for seed in "${seed_list[@]}"; do
  d="$out/seed-$seed"
  if [[ -f "$d/results/results.json" ]]; then
    echo "seed $seed: results exist, not run again" >&2
    continue
  fi
  mkdir -p "$d"
  s="$d/scenario"
  echo "seed $seed: simulate, calibrate, build, fit, evaluate" >&2
  step "$d/simulate.log" "$ishot" simulate --scenario "$scenario" --seed "$seed" --out "$s" \
    --threads "$threads"
  step "$d/calibrate.log" "$ishot" calibrate-intensity "$s/calibration/drive.pcap" --quiet \
    --mount "$s/calibration/mount.yaml" --trajectory "$s/calibration/trajectory.tum" \
    --out "$d/intensity.yaml"
  step "$d/build-map.log" "$ishot" build-map --recording "$s/map" --intensity "$d/intensity.yaml" \
    --out "$d/map.ishotdb"
  step "$d/fit-model.log" "$ishot" fit-model --db "$d/map.ishotdb" \
    --intensity "$d/intensity.yaml" --scans "$s/train" --out "$d/model.yaml"
  step "$d/eval.log" "$ishot" eval-localization --db "$d/map.ishotdb" --model "$d/model.yaml" \
    --intensity "$d/intensity.yaml" "${eval_options[@]}" --out "$d/results" \
    --scans "$s/test/gator" "$s/test/pole" "$s/test/occlusion"
  for apart in offroute changed dual; do
    [[ -d "$s/test/$apart" ]] || continue
    step "$d/eval-$apart.log" "$ishot" eval-localization --db "$d/map.ishotdb" \
      --model "$d/model.yaml" --intensity "$d/intensity.yaml" "${eval_options[@]}" \
      --out "$d/results-$apart" --scans "$s/test/$apart"
  done
done

python3 - "$out" "${seed_list[@]}" <<'EOF'
import json, sys
out, seeds = sys.argv[1], sys.argv[2:]
keys = ["success_rate", "wrong_poses", "median_s", "p99_s", "max_s", "budget_exhausted",
        "median_translation_error_m", "median_rotation_error_deg"]
rows = {}  # pipeline -> seed -> overall row
apart = {"offroute": {}, "changed": {}, "dual": {}}  # set -> pipeline -> seed -> row, coverage bins
for seed in seeds:
    with open(f"{out}/seed-{seed}/results/results.json") as f:
        for pipeline, sets in json.load(f)["pipelines"].items():
            rows.setdefault(pipeline, {})[seed] = {k: sets["overall"].get(k) for k in keys}
    for name, by_pipeline in apart.items():
        try:
            with open(f"{out}/seed-{seed}/results-{name}/results.json") as f:
                for pipeline, sets in json.load(f)["pipelines"].items():
                    by_pipeline.setdefault(pipeline, {})[seed] = sets["overall"]
        except FileNotFoundError:
            pass

def line(name, r):
    def num(k, scale=1.0, fmt="{:.3f}"):
        v = r.get(k)
        return "-" if v is None else fmt.format(scale * v)
    return (f"{name:<14} {num('success_rate', 100, '{:.1f}%'):>8} {num('wrong_poses', 1, '{:.1f}'):>6} "
            f"{num('median_s'):>9} {num('p99_s'):>7} {num('max_s'):>7} "
            f"{num('median_translation_error_m'):>9} {num('median_rotation_error_deg'):>9}")

summary = {}
for pipeline, by_seed in rows.items():
    print(f"\n{pipeline}")
    print(f"{'seed':<14} {'success':>8} {'wrong':>6} {'median s':>9} {'p99 s':>7} {'max s':>7} "
          f"{'err m':>9} {'err deg':>9}")
    for seed, r in by_seed.items():
        print(line(seed, r))
    mean, worst = {}, {}
    for k in keys:
        values = [r[k] for r in by_seed.values() if r[k] is not None]
        if not values:
            continue
        mean[k] = sum(values) / len(values)
        # The worse end of each column: lowest success, otherwise the highest value.
        worst[k] = min(values) if k == "success_rate" else max(values)
    print(line("mean", mean))
    print(line("worst", worst))
    summary[pipeline] = {"seeds": by_seed, "mean": mean, "worst": worst}
    for name, by_pipeline in apart.items():
        if pipeline not in by_pipeline:
            continue
        print(f"{pipeline} {name} (coverage: share of scan points within 0.3 m of the map)")
        for seed, r in by_pipeline[pipeline].items():
            bins = ", ".join(f"{b} {v['scans']}" + ("" if v["success_rate"] is None else
                             f" at {100 * v['success_rate']:.0f}%")
                             for b, v in r["coverage"].items() if v["scans"] > 0)
            print(line(seed, {k: r.get(k) for k in keys}) + f"   {bins}")
        summary[pipeline][name] = by_pipeline[pipeline]
with open(f"{out}/suite.json", "w") as f:
    json.dump(summary, f, indent=1)
print(f"\n{out}/suite.json")
EOF
