#!/usr/bin/env bash
# The main job on the embedded defaults (run by scripts/main-job.sh after the
# build): a look at the environment, then a local training run.
# Extra arguments go to `freefloat train`.
set -euo pipefail
cd "$(dirname "$0")/.."
ff=build/app/freefloat
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "== 1/3 open-loop rollout of ffsm6 (spec §7): 2 s of smooth torques =="
awk 'BEGIN { print "t,u1,u2,u3,u4,u5,u6";
  for (k = 0; k < 80; k++) { t = k * 0.025;
    printf "%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", t, 4*sin(2*t), 3*sin(3*t), 5*sin(t), 2*sin(4*t), 1.2*cos(2*t) - 1.2, 1.5*sin(5*t) } }' \
  > "$work/torques.csv"
"$ff" rollout --model ffsm6 --torques "$work/torques.csv" --out "$work/motion.csv"
echo "recorded $(($(wc -l < "$work/motion.csv") - 1)) states; columns: $(head -1 "$work/motion.csv" | tr ',' '\n' | wc -l)"
echo "first and last rows (t, base x y z, ...):"
head -2 "$work/motion.csv" | tail -1 | cut -d, -f1-8
tail -1 "$work/motion.csv" | cut -d, -f1-8

echo
echo "== 2/3 environment benchmark (3 s, one thread) =="
"$ff" bench env --scenario random-target --seconds 3

echo
echo "== 3/3 training on a local cluster (learner + 2 actors + evaluator processes):"
echo "   3-DOF fixed-base reach, random targets (configs/reach3-fixed-base-random-target.yaml) =="
run_dir="runs/demo-$(date -u +%Y%m%d-%H%M%S)"
# 100 000 env steps by default (a few minutes on 2 cores) unless a budget is
# passed; a --run-dir of yours replaces the default directory.
own_run_dir=0 own_budget=0 prev=""
for arg in "$@"; do
  case "$arg" in
    --run-dir=*) run_dir="${arg#--run-dir=}"; own_run_dir=1 ;;
    --max-env-steps|--max-env-steps=*|--max-minutes|--max-minutes=*) own_budget=1 ;;
  esac
  if [ "$prev" = --run-dir ]; then run_dir="$arg"; own_run_dir=1; fi
  prev="$arg"
done
if [ "$own_budget" -eq 0 ]; then set -- --max-env-steps 100000 "$@"; fi
if [ "$own_run_dir" -eq 0 ]; then set -- --run-dir "$run_dir" "$@"; fi
"$ff" train --actors 2 --config configs/reach3-fixed-base-random-target.yaml "$@"
echo
echo "Evaluate the newest snapshot again with:"
echo "  $ff evaluate --policy $run_dir/snapshots/latest --episodes 100 --seed 7"
echo "or the best-evaluated one (docs/operations.md, \"The best snapshot\"):"
echo "  $ff evaluate --policy $run_dir/snapshots/best --config $run_dir/config.yaml --episodes 100 --seed 7"
