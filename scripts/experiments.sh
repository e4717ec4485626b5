#!/usr/bin/env bash
# The mapper experiments on the synthetic benchmark, end to end from an empty work folder, and
# the one generator of docs/results.md (issues 3 and 18). Nothing is reused: every output is
# made by this run, and the header stamps the commit and the command.
#
#   scripts/experiments.sh [BUILD_DIR] [WORK_DIR]
#
# Environment (defaults are the configuration docs/results.md states):
#   FRAMES    frames per subject (1200 = 40 s at 30 fps)
#   SUBJECTS  number of subjects (9, like the paper); generalisation trains on the first 2/3
#   EPOCHS    MLP maximum epochs (100)
#   ALPHAS    RR / RR+ER alpha sweep values (Eq. 2's 1/T convention)
#   LAMBDAS   RR+ER lambda sweep values
#   PERFORMER seed of the independent performer whose reference meshes give the honest prior
#   CROSS     1: cross-identity renders (ISI / ITF), 0: skip them (default 1)
#   XFRAMES / XSIZE   frames and image side of those renders (150 / 128)
#   LLF       a real Live Link Face recording to drive the avatar with (if present)
#   JOBS      parallel subject generation (2)
#   PLOTS     folder of the SVG plots linked from RESULTS (docs/results/)
#   RESULTS   output Markdown (docs/results.md); CI_SECTION=1 appends the CI-sized tables
#             (scripts/experiments_ci.sh) so that `make test` can check them
# Full run: about 10 minutes on two busy cores. CI-sized run: scripts/experiments_ci.sh.
set -euo pipefail
BUILD=${1:-build}
WORK=${2:-$BUILD/experiments}
FRAMES=${FRAMES:-1200}
SUBJECTS=${SUBJECTS:-9}
EPOCHS=${EPOCHS:-100}
ALPHAS=${ALPHAS:-"1 0.1 0.01 0.001 0.0001"}
LAMBDAS=${LAMBDAS:-"0.01 0.1 1 10 100"}
PERFORMER=${PERFORMER:-100}
CROSS=${CROSS:-1}
XFRAMES=${XFRAMES:-150}
XSIZE=${XSIZE:-128}
JOBS=${JOBS:-2}
RESULTS=${RESULTS:-docs/results.md}
CI_SECTION=${CI_SECTION:-1}
PLOTS=${PLOTS:-$(dirname "$RESULTS")/results}  # SVG plots, linked from RESULTS
HERE=$(cd "$(dirname "$0")" && pwd)
LLF=${LLF:-$HERE/../../shared/data/livelinkface/alex_rom_3.csv}
BIN=${SPLATCAST_BIN:-$BUILD/tools/splatcast}
S="$BIN -q --log-level warn"
[ -x "$BIN" ] || { echo "no splatcast binary at $BIN (build the 'splatcast' target)" >&2; exit 1; }
[ "$SUBJECTS" -ge 3 ] || { echo "SUBJECTS must be >= 3" >&2; exit 1; }
# A fresh work folder: no output of an earlier run (or commit) can leak into this one.
rm -rf "$WORK"
mkdir -p "$WORK"
t0=$(date +%s)
commit=$(git -C "$HERE/.." rev-parse --short HEAD 2>/dev/null || echo unknown)
# Uncommitted changes to what the numbers depend on (the modules the mapper, the benchmark and
# the renderer are built from, the CLI commands and these scripts) are named in the stamp;
# other people's work in the same tree (server, rooms, transport, web client) is not.
inputs="src/core src/arkit src/formats src/flame src/mapper src/dataset src/synth src/image \
  src/scene src/render src/avatar tools/splatcast/cmd_mapper.cpp tools/splatcast/cmd_synth.cpp \
  scripts/experiments.sh scripts/experiments_ci.sh"
# shellcheck disable=SC2086
dirty=$(git -C "$HERE/.." status --porcelain --untracked-files=no -- $inputs 2>/dev/null | awk '{print $2}' | tr '\n' ' ')
if [ -n "$dirty" ]; then
  commit="$commit, with uncommitted changes in: ${dirty% }"
fi
cmdline="FRAMES=$FRAMES SUBJECTS=$SUBJECTS EPOCHS=$EPOCHS PERFORMER=$PERFORMER CROSS=$CROSS XFRAMES=$XFRAMES XSIZE=$XSIZE scripts/experiments.sh"
ntrain=$((SUBJECTS * 2 / 3))
subjects() { for i in $(seq "$1" "$2"); do printf '%s ' "$WORK/subject_$i.npz"; done; }
TRAIN=$(subjects 1 "$ntrain")
TEST=$(subjects $((ntrain + 1)) "$SUBJECTS")
ALL=$(subjects 1 "$SUBJECTS")
EV="$S eval --flame $WORK/model.npz --prior $WORK/prior.npz --epochs $EPOCHS --no-timing"

echo "== model, reference meshes, W_ER prior" >&2
$S synth model --out "$WORK/model.npz" --seed 0 | sed 's/ in [0-9.]* ms//; s/ ([0-9]* ms)//' > "$WORK/model.txt"
$S synth refmeshes --model "$WORK/model.npz" --out "$WORK/refmeshes" > /dev/null
$S fit-prior --model "$WORK/model.npz" --meshes "$WORK/refmeshes" --out "$WORK/prior.npz" > "$WORK/fit_prior.txt"

echo "== $SUBJECTS synthetic subjects, $FRAMES frames each" >&2
seq 1 "$SUBJECTS" | xargs -P "$JOBS" -I{} $S synth pairs --model "$WORK/model.npz" --seed {} \
  --frames "$FRAMES" --out "$WORK/subject_{}.npz" > /dev/null

echo "== self-reenactment (90/10 per subject)" >&2
$S eval --flame "$WORK/model.npz" --prior "$WORK/prior.npz" --epochs "$EPOCHS" --data $ALL \
  --split 0.9 --markdown "$WORK/self_timed.md" --report "$WORK/self.html" \
  --title "Self-reenactment" > "$WORK/self.txt"
# The table without its two timing columns (those change from run to run), and the timings apart.
untime() { awk -F'|' 'BEGIN{OFS="|"} {s=""; for(i=1;i<=NF;i++){ if(i==12||i==13) continue; s=s (s==""&&i==1?"":"|") $i } print s}' "$1"; }
untime "$WORK/self_timed.md" > "$WORK/self.md"
awk -F'|' 'NR>2 && $12 != "" && $2 !~ /Ground truth/ {printf "| %s | %s | %s |\n", $2, $12, $13}' "$WORK/self_timed.md" | sed 's/  */ /g' > "$WORK/timing.md"

echo "== subject generalisation (train 1-$ntrain, test $((ntrain + 1))-$SUBJECTS)" >&2
$EV --train $TRAIN --test $TEST --markdown "$WORK/general.md" --report "$WORK/general.html" \
  --per-frame "$WORK/general_per_frame.csv" --title "Subject generalisation" > "$WORK/general.txt"

echo "== alpha sweep (RR and RR+ER, generalisation)" >&2
ttrain=$((ntrain * FRAMES))
# The scale alpha acts on: the diagonal of X'X/T of the training input.
/usr/bin/python3 - $TRAIN > "$WORK/xtx_diag.txt" <<'PY2'
import sys
import numpy as np
x = np.concatenate([np.load(p)["arkit"] for p in sys.argv[1:]])
d = (x * x).mean(axis=0)
print(f"mean {d.mean():.3g}, median {np.median(d):.3g}, max {d.max():.3g}; "
      f"{int((d < 0.1).sum())} of {d.size} below 0.1")
PY2
: > "$WORK/alpha.md"
for al in $ALPHAS; do
  $EV --train $TRAIN --test $TEST --methods rr,rr+er --alpha "$al" --markdown "$WORK/alpha_$al.md" > /dev/null
  sk=$(awk -v a="$al" -v t="$ttrain" 'BEGIN{printf "%g", a * t}')
  grep '^| RR' "$WORK/alpha_$al.md" | sed "s/^| RR+ER (lambda=1) |/| RR+ER, alpha=$al (sklearn alpha=$sk) |/; s/^| RR |/| RR, alpha=$al (sklearn alpha=$sk) |/" >> "$WORK/alpha.md"
done

echo "== lambda sweep (RR+ER, generalisation)" >&2
: > "$WORK/lambda.md"
for l in $LAMBDAS; do
  $EV --train $TRAIN --test $TEST --methods rr+er --lambda "$l" --markdown "$WORK/lambda_$l.md" > /dev/null
  grep '^| RR+ER' "$WORK/lambda_$l.md" >> "$WORK/lambda.md"
done

echo "== an honest prior: reference meshes of another performer (seed $PERFORMER)" >&2
$S synth refmeshes --model "$WORK/model.npz" --performer "$PERFORMER" --out "$WORK/refmeshes_perf" > /dev/null
$S fit-prior --model "$WORK/model.npz" --meshes "$WORK/refmeshes_perf" --out "$WORK/prior_perf.npz" > "$WORK/fit_prior_perf.txt"
EVP="$S eval --flame $WORK/model.npz --prior $WORK/prior_perf.npz --epochs $EPOCHS --no-timing"
$EVP --data $ALL --split 0.9 --methods rr,rr+er,prior --markdown "$WORK/self_perf.md" > /dev/null
$EVP --train $TRAIN --test $TEST --methods rr,rr+er,prior --markdown "$WORK/general_perf.md" > /dev/null
: > "$WORK/lambda_perf.md"
for l in $LAMBDAS; do
  $EVP --train $TRAIN --test $TEST --methods rr+er --lambda "$l" --markdown "$WORK/lambda_perf_$l.md" > /dev/null
  grep '^| RR+ER' "$WORK/lambda_perf_$l.md" >> "$WORK/lambda_perf.md"
done
: > "$WORK/alpha_perf.md"
for al in $ALPHAS; do
  $EVP --train $TRAIN --test $TEST --methods rr+er --alpha "$al" --markdown "$WORK/alpha_perf_$al.md" > /dev/null
  sk=$(awk -v a="$al" -v t="$ttrain" 'BEGIN{printf "%g", a * t}')
  grep '^| RR+ER' "$WORK/alpha_perf_$al.md" | sed "s/^| RR+ER (lambda=1) |/| RR+ER, alpha=$al (sklearn alpha=$sk) |/" >> "$WORK/alpha_perf.md"
done

echo "== plots (SVG) into $PLOTS" >&2
/usr/bin/python3 "$HERE/experiments_plots.py" "$WORK" "$PLOTS" "$FRAMES"

x0=$(date +%s)
if [ "$CROSS" = 1 ]; then
  echo "== cross-identity: subject 2's avatar driven by subject 1 and by a real recording" >&2
  $S synth avatar --model "$WORK/model.npz" --out "$WORK/avatar_s2" --gaussians 100000 > /dev/null
  /usr/bin/python3 - "$WORK/avatar_s2/flame_param.npz" "$WORK/subject_2.npz" <<'PY'
import sys
import numpy as np
avatar, subject = sys.argv[1], sys.argv[2]
p = dict(np.load(avatar))
s = np.load(subject)["shape"].astype(np.float32)
p["shape"] = np.zeros_like(p["shape"])
p["shape"][: s.size] = s
np.savez(avatar, **p)
PY
  XARGS="--flame $WORK/model.npz --prior $WORK/prior.npz --train $WORK/subject_2.npz \
    --avatar $WORK/avatar_s2 --render-frames $XFRAMES --render-size $XSIZE --epochs $EPOCHS"
  nice -n 10 $S eval $XARGS --drive "$WORK/subject_1.npz" --markdown "$WORK/cross_s1_timed.md" \
    --title "Cross-identity: subject 1 drives subject 2" > "$WORK/cross_s1.txt"
  if [ -f "$LLF" ]; then
    nice -n 10 $S eval $XARGS --drive "$LLF" --markdown "$WORK/cross_llf_timed.md" \
      --title "Cross-identity: a real recording drives subject 2" > "$WORK/cross_llf.txt"
  fi
  # Drop the timing columns (train ms, predict frames/s: the last two; counted from the end
  # because the header's escaped "\|expr\|" splits into extra fields).
  for f in "$WORK"/cross_*_timed.md; do
    awk -F'|' '{s=""; for(i=1;i<=NF;i++){ if(i==NF-2||i==NF-1) continue; s=s (i==1?"":"|") $i } print s}' "$f" > "${f%_timed.md}.md"
  done
fi
x1=$(date +%s)

if [ "$CI_SECTION" = 1 ]; then
  echo "== CI-sized configuration (scripts/experiments_ci.sh)" >&2
  SPLATCAST_BIN="$BIN" "$HERE/experiments_ci.sh" run "$WORK/ci" > "$WORK/ci_tables.md"
fi
t1=$(date +%s)

header=$(head -n 2 "$WORK/general.md")
{
  echo "# Mapper results on the synthetic benchmark"
  echo
  echo "Generated by \`$cmdline\` (do not edit by hand) at commit \`$commit\` on"
  echo "$(date -u +%Y-%m-%d), from an empty work folder, in $((t1 - t0)) s (wall, shared machine, $(nproc) cores)."
  echo "Every table below comes from this run; rerunning the command at this commit gives the same"
  echo "tables (same seeds; timings are kept out of the tables except the one marked as such)."
  echo "Metric definitions and their sources: [metrics.md](metrics.md). Benchmark construction:"
  echo "\`src/dataset/include/splatcast/dataset/synthetic.h\`."
  echo
  echo "## Setup"
  echo
  echo "- Procedural FLAME-format head (\`splatcast synth model --seed 0\`): $(head -n 1 "$WORK/model.txt" | sed 's/^wrote [^:]*: //')"
  echo "- W_ER: \`splatcast fit-prior\` on the generic performer's neutral + 51 reference meshes"
  echo "  (\`splatcast synth refmeshes\`): $(sed 's/^W_ER[^;]*; //' "$WORK/fit_prior.txt")."
  echo "  **These reference meshes come from the same generic fields that generate the subjects**, so"
  echo "  the prior is close to an oracle on this benchmark (see \"Where this differs from the paper\")."
  echo "- $SUBJECTS subjects (\`splatcast synth pairs --seed 1..$SUBJECTS --frames $FRAMES\`, 30 fps): generated ARKit"
  echo "  input with cross-talk, per-subject gains/bias and jitter; each subject's own identity and"
  echo "  blendshape style; pseudo ground truth tracked by least squares (expression + jaw) with noise."
  echo "- Methods, with the paper's fixed hyper-parameters: RR (alpha = 0.1), RR+ER (alpha = 0.1,"
  echo "  lambda = 1), both with Eq. 2's 1/T scaling; KNN (k = 3); the MLP as the paper specifies"
  echo "  (one network, hidden layers 32 -> 64, ReLU; Adam, seed 0, early stopping, at most $EPOCHS epochs);"
  echo "  and W_ER alone."
  echo "- Lower is better for MVE, mean VE, FDD-abs, parameter errors and disentanglement; FDD is"
  echo "  signed (> 0: too little upper-face motion); MSI is higher = smoother (printed in units of"
  echo "  1e-4 s^4/mm^2; compare it with the ground truth row, because still faces score high); accel"
  echo "  ratio is best near 1."
  echo
  echo "## Self-reenactment (train on the first 90 % of each subject, test on the last 10 %)"
  echo
  echo "One model per subject; metrics are frame-weighted means over the $SUBJECTS subjects."
  echo
  cat "$WORK/self.md"
  echo
  echo "## Subject generalisation (train on subjects 1-$ntrain concatenated, test on $((ntrain + 1))-$SUBJECTS)"
  echo
  cat "$WORK/general.md"
  echo
  echo "![Per-frame maximum vertex error of every method on the first test subject]($(basename "$PLOTS")/per_frame_error.svg)"
  echo
  echo "Per-frame maximum vertex error (the quantity MVE averages) on the first test subject's $FRAMES"
  echo "frames: [$(basename "$PLOTS")/per_frame_error.svg]($(basename "$PLOTS")/per_frame_error.svg)."
  echo
  echo "## Alpha sweep (generalisation protocol)"
  echo
  echo "Eq. 2 divides X'X by T, so its alpha = 0.1 is a much stronger ridge than scikit-learn's"
  echo "\`Ridge(alpha)\` on the same data: the equivalent scikit-learn alpha is alpha x T"
  echo "(T = $ttrain training frames here), shown in each row. The diagonal of X'X/T of the training"
  echo "input (the per-channel mean of x^2, the scale alpha competes with) is: $(cat "$WORK/xtx_diag.txt")."
  echo
  echo "$header"
  cat "$WORK/alpha.md"
  echo
  echo "## RR+ER: effect of lambda (generalisation protocol, alpha = 0.1)"
  echo
  echo "$header"
  cat "$WORK/lambda.md"
  echo
  echo "## An honest prior: another performer's reference meshes"
  echo
  echo "The tables above use W_ER fitted to the generic fields that also generate every subject."
  echo "Here W_ER is fitted instead to the reference meshes of another performer"
  echo "(\`splatcast synth refmeshes --performer $PERFORMER\`: its own gain, spatial modulation, rotation"
  echo "and neighbour drag for every blendshape, drawn like a subject's style but from a stream no"
  echo "subject uses), the way EMAGE's meshes are another person's than the NeRSemble subjects':"
  echo "$(sed 's/^W_ER[^;]*; //' "$WORK/fit_prior_perf.txt"). Methods that do not use the prior"
  echo "(KNN, MLP) are as in the tables above; RR is repeated for reference."
  echo
  echo "### Self-reenactment, honest prior"
  echo
  cat "$WORK/self_perf.md"
  echo
  echo "### Subject generalisation, honest prior"
  echo
  cat "$WORK/general_perf.md"
  echo
  echo "### Honest prior: lambda sweep (generalisation, alpha = 0.1)"
  echo
  echo "$header"
  cat "$WORK/lambda_perf.md"
  echo
  echo "### Honest prior: alpha sweep of RR+ER (generalisation, lambda = 1)"
  echo
  echo "$header"
  cat "$WORK/alpha_perf.md"
  echo
  echo "![MVE against alpha and lambda, oracle and honest prior]($(basename "$PLOTS")/sweeps.svg)"
  echo
  echo "The alpha and lambda sweeps above (oracle and honest prior) as one plot:"
  echo "[$(basename "$PLOTS")/sweeps.svg]($(basename "$PLOTS")/sweeps.svg)."
  echo
  if [ "$CROSS" = 1 ]; then
    renderer=$(tail -n 1 "$WORK/cross_s1.txt" | sed 's/.*, //')
    echo "## Cross-identity reenactment (Table-2 style: image stability, no ground truth)"
    echo
    echo "Subject 2's avatar (the 100k-Gaussian demo avatar with subject 2's FLAME identity) is"
    echo "driven by another person's ARKit sequence through mappers trained on all $FRAMES frames of"
    echo "subject 2's pairs. Only the rendered frames are scored: ISI = mean SSIM and ITF = mean PSNR"
    echo "of adjacent frames over the pairs that differ (identical pairs are excluded from ITF and"
    echo "counted in \"identical pairs\"), first $XFRAMES frames of the driver, ${XSIZE}x${XSIZE} from the front"
    echo "(CPU renderer, $renderer), expression and jaw only. \"mean |expr|\" is the mean L2 norm of the"
    echo "predicted expression code: ISI and ITF reward stillness, so read them beside it."
    echo "Both runs: $((x1 - x0)) s wall (nice'd)."
    echo
    echo "### Driver: subject 1's ARKit sequence (synthetic, 30 fps)"
    echo
    cat "$WORK/cross_s1.md"
    if [ -f "$WORK/cross_llf.md" ]; then
      echo
      echo "### Driver: a real Live Link Face recording (\`$(basename "$LLF")\`, 60 fps)"
      echo
      cat "$WORK/cross_llf.md"
    fi
    echo
  else
    echo "## Cross-identity reenactment"
    echo
    echo "Not run in this configuration (CROSS=0)."
    echo
  fi
  echo "## Timing (self-reenactment; varies from run to run, not reproducible)"
  echo
  echo "| Method | train (ms) | predict (frames/s) |"
  echo "|---|---|---|"
  cat "$WORK/timing.md"
  echo
  cat "$HERE/experiments_notes.md"
  if [ "$CI_SECTION" = 1 ]; then
    echo
    echo "## CI-sized configuration (checked by \`make test\`)"
    echo
    echo "\`scripts/experiments_ci.sh run\` (3 subjects x 150 frames, MLP at most 20 epochs); the ctest"
    echo "entry \`MapperExperiments.CiTablesMatchResultsMd\` reruns it and compares its numbers with the"
    echo "tables below (within the tolerances stated in that script)."
    echo
    cat "$WORK/ci_tables.md"
  fi
  echo
  echo "HTML reports with the W heatmaps and per-frame error plots are written to"
  echo "\`$WORK/self.html\` and \`$WORK/general.html\`."
} > "$RESULTS"
echo "wrote $RESULTS ($((t1 - t0)) s)" >&2
