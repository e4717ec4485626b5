#!/usr/bin/env bash
# The CI-sized version of scripts/experiments.sh: the same pipeline (procedural head, reference
# meshes, W_ER, synthetic subjects, eval of every method) on 3 subjects x 150 frames, in well
# under a minute. Two modes:
#
#   scripts/experiments_ci.sh run WORK_DIR            print the CI tables (Markdown) to stdout
#   scripts/experiments_ci.sh check RESULTS WORK_DIR  rerun them and compare every number with
#                                                     the "CI-sized configuration" section of
#                                                     RESULTS (docs/results.md); exit 1 on a
#                                                     mismatch
#
# SPLATCAST_BIN names the binary (default build/tools/splatcast). The ctest entry
# MapperExperiments.CiTablesMatchResultsMd runs `check` (tests/unit/mapper/CMakeLists.txt).
# Tolerances of `check`: cells must match exactly where they are not numbers ("-", "inf");
# numbers within 1.5 units of their last printed digit or 0.2 % (the linear methods, KNN and
# the prior are deterministic; the slack covers other compilers' rounding), 10 % for the MLP
# row (float SGD: another CPU's SIMD paths can change its path through training).
set -euo pipefail
MODE=${1:?usage: experiments_ci.sh run WORK | check RESULTS WORK}
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${SPLATCAST_BIN:-$HERE/../build/tools/splatcast}
S="$BIN -q --log-level warn"

run() {
  local work=$1
  rm -rf "$work"
  mkdir -p "$work"
  $S synth model --out "$work/model.npz" --seed 0 > /dev/null
  $S synth refmeshes --model "$work/model.npz" --out "$work/refmeshes" > /dev/null
  $S fit-prior --model "$work/model.npz" --meshes "$work/refmeshes" --out "$work/prior.npz" > /dev/null
  for i in 1 2 3; do
    $S synth pairs --model "$work/model.npz" --seed "$i" --frames 150 --out "$work/s$i.npz" > /dev/null
  done
  local ev="$S eval --flame $work/model.npz --prior $work/prior.npz --epochs 20 --no-timing"
  $ev --data "$work/s1.npz" "$work/s2.npz" "$work/s3.npz" --split 0.8 --markdown "$work/self.md" > /dev/null
  $ev --train "$work/s1.npz" "$work/s2.npz" --test "$work/s3.npz" --markdown "$work/general.md" > /dev/null
  echo "### CI self-reenactment (subjects 1-3, 150 frames each, 80/20 split)"
  echo
  cat "$work/self.md"
  echo
  echo "### CI generalisation (train on subjects 1-2, test on 3)"
  echo
  cat "$work/general.md"
}

case "$MODE" in
  run)
    run "${2:?WORK_DIR}"
    ;;
  check)
    RESULTS=${2:?RESULTS}
    WORK=${3:?WORK_DIR}
    [ -x "$BIN" ] || { echo "no splatcast binary at $BIN" >&2; exit 1; }
    mkdir -p "$WORK"
    run "$WORK/run" > "$WORK/ci_tables.md"
    python3 - "$RESULTS" "$WORK/ci_tables.md" <<'PY'
import re, sys

def tables(text):
    """{(section, method): [cells]} for every table row under a '### CI ...' heading."""
    out, section = {}, None
    for line in text.splitlines():
        if line.startswith("### CI"):
            section = line.strip()
        elif line.startswith("## ") and section:
            section = None
        elif section and line.startswith("|") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            out[(section, cells[0])] = cells[1:]
    return out

results_text = open(sys.argv[1]).read()
marker = "## CI-sized configuration"
if marker not in results_text:
    sys.exit(f"{sys.argv[1]}: no '{marker}' section")
stated = tables(results_text[results_text.index(marker):])
got = tables(open(sys.argv[2]).read())
bad = []
if set(stated) != set(got):
    bad.append(f"rows differ: stated only {sorted(set(stated) - set(got))}, "
               f"run only {sorted(set(got) - set(stated))}")
num = re.compile(r"^-?\d+(\.(\d+))?(e[-+]?\d+)?( %)?$")
for key in sorted(set(stated) & set(got)):
    a, b = stated[key], got[key]
    if len(a) != len(b):
        bad.append(f"{key}: {len(a)} cells stated, {len(b)} printed")
        continue
    rel = 0.10 if key[1].startswith("MLP") else 0.002
    for i, (x, y) in enumerate(zip(a, b)):
        mx, my = num.match(x), num.match(y)
        if not (mx and my):
            if x != y:
                bad.append(f"{key} cell {i + 1}: stated '{x}', printed '{y}'")
            continue
        digits = len(mx.group(2) or "")
        ulp = 10.0 ** -digits if not mx.group(3) else abs(float(x.rstrip(' %'))) * 10.0 ** -digits
        fx, fy = float(x.rstrip(" %")), float(y.rstrip(" %"))
        if abs(fx - fy) > max(1.5 * ulp, rel * abs(fx)):
            bad.append(f"{key} cell {i + 1}: stated {x}, printed {y}")
if bad:
    print("CI tables do not match docs/results.md:\n  " + "\n  ".join(bad))
    sys.exit(1)
print(f"CI tables match docs/results.md ({len(got)} rows)")
PY
    ;;
  *)
    echo "usage: experiments_ci.sh run WORK | check RESULTS WORK" >&2
    exit 2
    ;;
esac
