#!/usr/bin/env bash
# Re-runs one row of docs/RESULTS.md from data to the merged results.json, with the committed `cpu` config
# (its presets give each maze its routing) and OGBench's protocol (tasks 1-5, 50 episodes each).
#
#   scripts/reproduce.sh DATASET [SEED ...]     e.g. scripts/reproduce.sh pointmaze-large-navigate-v0 0 1
#
# AntMaze: the ant expert that collects the data is trained first when RUNS/experts/ant lacks it (56-67 minutes).
# Env: EVAL_SEED (default 0), EPISODES (per task, default 50), RUNS (default runs). Every step resumes: the data is
# kept if present, a training with checkpoints continues with --resume, and a finished evaluation is kept.
# PLANNERS=1 (PointMaze) adds the model's-share table: each run's inverse-dynamics model, then bench/planners.py on
# all seeds at PLANNERS_EVAL_SEED (default 1, a seed no setting was tuned on) -> RUNS/evals/DATASET/planners.json.
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: scripts/reproduce.sh DATASET [SEED ...]   (see mcplanner data list)" >&2
  exit 2
fi
name=$1
shift
seeds=${*:-0 1}
runs=${RUNS:-runs}
eval_seed=${EVAL_SEED:-0}
episodes=${EPISODES:-50}
out=$runs/evals/$name/eval${eval_seed}
data_args=()
case $name in
  antmaze-*)  # collected by the SAC ant expert, trained first (or resumed) to the committed expert's steps
    expert=$runs/experts/ant
    expert_steps=307200
    last=$(ls "$expert/checkpoints" 2>/dev/null | sort -n | tail -1 || true)
    if [ "${last:-0}" -lt "$expert_steps" ]; then
      expert_resume=()
      if [ -n "$last" ]; then expert_resume=(--resume); fi
      mcplanner expert train ant --steps "$expert_steps" --workdir "$expert" "${expert_resume[@]}"
    fi
    data_args=(--expert "$expert")
    ;;
esac
mcplanner data make "$name" "${data_args[@]}"
for s in $seeds; do
  work=$runs/$name/cpu-seed$s
  resume=()
  if [ -d "$work/checkpoints" ] && [ -n "$(ls -A "$work/checkpoints")" ]; then resume=(--resume); fi
  mcplanner train "$name" --config cpu --seed "$s" --workdir "$work" --no-progress "${resume[@]}"
done
results=()
for s in $seeds; do
  if [ ! -f "$out/seed$s/results.json" ]; then
    mcplanner eval "$name" --checkpoint "$runs/$name/cpu-seed$s" --episodes "$episodes" --eval-seed "$eval_seed" \
      --out "$out/seed$s" --no-progress
  fi
  results+=("$out/seed$s/results.json")
done
if [ ${#results[@]} -gt 1 ]; then
  mcplanner report --merge "${results[@]}" --out "$out/merged"
  echo "row: $out/merged/results.json"
else
  echo "row: ${results[0]}"
fi
if [ "${PLANNERS:-0}" = 1 ]; then
  checkpoints=()
  for s in $seeds; do
    work=$runs/$name/cpu-seed$s
    if [ ! -d "$work/inverse" ]; then
      mcplanner train "$name" --config cpu --workdir "$work" --inverse-only --no-progress
    fi
    checkpoints+=("$work")
  done
  table=$runs/evals/$name/planners.json
  if [ ! -f "$table" ]; then
    python "$(dirname "$0")/../bench/planners.py" --checkpoint "${checkpoints[@]}" --eval-seed "${PLANNERS_EVAL_SEED:-1}" \
      --episodes "$episodes" --planners as_published routed routed_inverse_ahead8 model_out --out "$table"
  fi
  mcplanner report --planners "$table"
fi
