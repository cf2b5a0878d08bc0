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
# The config's budget (200 000 env steps, about 4 minutes on 2 cores) unless
# one is passed; a --run-dir of yours replaces the default directory.
own_run_dir=0 prev=""
for arg in "$@"; do
  case "$arg" in
    --run-dir=*) run_dir="${arg#--run-dir=}"; own_run_dir=1 ;;
  esac
  if [ "$prev" = --run-dir ]; then run_dir="$arg"; own_run_dir=1; fi
  prev="$arg"
done
if [ "$own_run_dir" -eq 0 ]; then set -- --run-dir "$run_dir" "$@"; fi
"$ff" train --actors 2 --config configs/reach3-fixed-base-random-target.yaml "$@"

echo
echo "== the result: the run's best snapshot on 100 episodes it never saw (suite seed 424242) =="
suite=(--config "$run_dir/config.yaml" --episodes 100 --seed 424242)
if [ -f "$run_dir/snapshots/best" ]; then
  "$ff" evaluate --policy "$run_dir/snapshots/best" "${suite[@]}" 2>/dev/null > "$work/best.txt"
  success=$(sed -n 's/^success  *\([0-9.]*\) %.*/\1/p' "$work/best.txt")
  cat "$work/best.txt"
  echo
  echo "Result: the best snapshot ($run_dir/snapshots/best) captures ${success} % of 100 unseen"
  echo "episodes (success: d < 0.1 m at the end of the episode). Full-budget runs on a 2-core"
  echo "machine scored 99-100 % in three of three seeds (docs/learning.md, \"The main job\")."
else
  echo "no best snapshot yet (the run ended before its first evaluation)"
fi
echo
echo "Evaluate a snapshot again with (the run's config gives its random targets):"
echo "  $ff evaluate --policy $run_dir/snapshots/latest --config $run_dir/config.yaml --episodes 100 --seed 7"
echo "  $ff evaluate --policy $run_dir/snapshots/best --config $run_dir/config.yaml --episodes 100 --seed 7"
echo "(docs/operations.md, \"The best snapshot\")."
