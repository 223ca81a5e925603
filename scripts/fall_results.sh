#!/usr/bin/env bash
# Reproduces the README's fall-detection results table: the Kaggle test groups and nowaylv (never
# trained on or selected on), each as taken and as its seed-42 low-view copy, through every
# viewpoint variant and classifier, with and without the rotation fallback. About 60 minutes on
# 2 cores; reports land in $OUT/<set>/ and the table in $OUT/results.md.
#
#   scripts/fall_results.sh [OUT]      (default: out/fall-results; data from $OMOBOT_DATA or ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${OMOBOT_DATA:-../shared/data}
OUT=${1:-out/fall-results}
OMOBOT=${OMOBOT_BIN:-target/release/omobot}
[ -x "$OMOBOT" ] || cargo build --release -p omobot-cli
mkdir -p "$OUT"
KAGGLE=$DATA/falls/kaggle
NOWAYLV=$DATA/falls/nowaylv
# The copies live apart from the reports (a report folder named like a copy would land inside it).
COPIES=$OUT/copies
[ -f "$COPIES/kaggle-low-view/params.csv" ] || "$OMOBOT" low-view "$KAGGLE" --out "$COPIES/kaggle-low-view" --seed 42
[ -f "$COPIES/nowaylv-low-view/params.csv" ] || "$OMOBOT" low-view "$NOWAYLV" --fall-classes 1 --out "$COPIES/nowaylv-low-view" --seed 42
classifiers=(--classifier rules,mlp,paper-mlp)
searches=(--search ranked,exhaustive --view-criterion best-score,keypoints,agreement,learned)
run() { # name dataset split fall-classes
  local set=("$2" --split "$3" --fall-classes "$4" "${classifiers[@]}")
  "$OMOBOT" eval-falls "${set[@]}" --pov robot,human "${searches[@]}" --out "$OUT/$1"
  "$OMOBOT" eval-falls "${set[@]}" --pov human --search ranked,exhaustive --view-criterion best-score --aim-heights 3 --out "$OUT/$1-aim3"
  "$OMOBOT" eval-falls "${set[@]}" --pov robot --no-rotation --out "$OUT/$1-no-rotation"
}
run kaggle-test "$KAGGLE" test 0
run kaggle-test-low-view "$COPIES/kaggle-low-view" test 0
run nowaylv "$NOWAYLV" all 1
run nowaylv-low-view "$COPIES/nowaylv-low-view" all 1
python3 scripts/fall_results_table.py "$OUT" > "$OUT/results.md"
cat "$OUT/results.md"
