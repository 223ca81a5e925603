#!/usr/bin/env bash
# Reproduces the committed learned view criterion (models/view-scorer.json): every sampled human view
# (5 plane distances over 1–4 m, ranked at 320) of the Kaggle set's train and validation groups, in
# two synthetic low-view copies (seeds 4 and 5, not used by the fall MLP) and as taken; target: the
# default MLP's full-size verdict in that view is right; fitted on the train groups, reported on the
# validation groups. nowaylv is never read. About 12 minutes on 2 cores.
#
#   scripts/train_view_scorer.sh [OUT]      (default: models/view-scorer.json; data from $OMOBOT_DATA or ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${OMOBOT_DATA:-../shared/data}
OUT=${1:-models/view-scorer.json}
WORK=${OMOBOT_WORK:-target/view-scorer-work}
OMOBOT=${OMOBOT_BIN:-target/release/omobot}
KAGGLE=$DATA/falls/kaggle
[ -x "$OMOBOT" ] || cargo build --release -p omobot-cli
mkdir -p "$WORK"
for seed in 4 5; do
  copy=$WORK/kaggle-low-view-s$seed
  [ -f "$copy/params.csv" ] || "$OMOBOT" low-view "$KAGGLE" --out "$copy" --seed "$seed"
done
"$OMOBOT" train-view-scorer "$WORK/kaggle-low-view-s4" --extra "$WORK/kaggle-low-view-s5,$KAGGLE" \
  --out "$OUT" --study "$WORK/study.jsonl"
