#!/usr/bin/env bash
# The FMI Compliance Checker (modelica-tools/FMUComplianceChecker, with FMI Library
# modelon-community/fmi-library at the tag its CMake names, 2.0.3) built here outside the
# project tree, then run on the three native FMUs. Not run by CI.
#
#   bash benchmarks/native_compliance.sh [WORK [FMU ...]]    # WORK: default /tmp/fmucc
#
# FMU ...: more FMUs to check the same way (e.g. an export's, `fuzzyride export paper-C2fs
# --fmus native --out DIR`, or benchmarks/native_win64.py's win64 ones).
#
# Needs cmake, a C compiler, make, git, and the two sources as git directories:
#   CHECKER_GIT  (default /work/.mirror/modelica-tools+FMUComplianceChecker/repo)
#   FMIL_GIT     (default /work/.mirror/modelon-community+fmi-library/repo)
# The checker's CMakeLists.txt clones FMI Library from GitHub (ExternalProject, GIT_TAG
# 2.0.3) into its FMIL/ folder: here FMIL/ is laid from FMIL_GIT at that tag and the copy's
# download step is emptied (DOWNLOAD_COMMAND ""), so nothing is downloaded.
#
# Each FMU is checked twice: `-h 5e-5 -s 1.5` (the FMUs' default experiment: 30000 steps)
# and the same with `-k cs`; the checker's log (-e) and result CSV (-o) go to
# WORK/results/, and a line per run says its exit code and its counts of warnings and
# errors (the checker's closing "FMU check summary" line).
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-/tmp/fmucc}"
shift || true
checker_git="${CHECKER_GIT:-/work/.mirror/modelica-tools+FMUComplianceChecker/repo}"
fmil_git="${FMIL_GIT:-/work/.mirror/modelon-community+fmi-library/repo}"
python="${PYTHON:-$here/.venv/bin/python}"
level="${LOG_LEVEL:-3}"  # the checker's -l: 3 warnings (its default), 4 info, 5 verbose
jobs="$(nproc 2>/dev/null || echo 2)"

mkdir -p "$work"
src="$work/src"
build="$work/build"
install="$work/install"
checker="$install/fmuCheck.linux64"

if [ ! -x "$checker" ]; then
    rm -rf "$src" "$build" "$install"
    mkdir -p "$src/FMIL" "$build"
    git --git-dir="$checker_git" archive HEAD | tar -x -C "$src"
    tag="$(sed -n 's/^[[:space:]]*GIT_TAG[[:space:]]\+\([^[:space:]]\+\).*/\1/p' \
        "$src/CMakeLists.txt" | head -n 1)"
    git --git-dir="$fmil_git" archive "${tag:-2.0.3}" | tar -x -C "$src/FMIL"
    # the local copy instead of a clone: no download, no update step
    sed -i -e 's|^\([[:space:]]*\)GIT_REPOSITORY .*|\1DOWNLOAD_COMMAND ""|' \
        -e 's|^\([[:space:]]*\)GIT_TAG .*|\1UPDATE_COMMAND ""|' "$src/CMakeLists.txt"
    (cd "$build" && cmake -DCMAKE_BUILD_TYPE=Release -DFMUCHK_INSTALL_PREFIX="$install" \
        "$src" > "$work/cmake.log" 2>&1) \
        || { tail -n 40 "$work/cmake.log"; exit 1; }
    (cd "$build" && make -j"$jobs" install > "$work/make.log" 2>&1) \
        || { tail -n 60 "$work/make.log"; exit 1; }
fi
"$checker" -v 2>&1 | head -n 3 || true

# the three native FMUs, built fresh into WORK/fmus/native/
fmus="$work/fmus"
"$python" - "$fmus" <<'EOF'
import sys
from fuzzyride.fmus.build import ensure_fmus
paths = ensure_fmus(sys.argv[1], kind="native")
print("\n".join(str(p) for p in (paths.plant, paths.controller, paths.vehicle)))
EOF

results="$work/results"
rm -rf "$results"
mkdir -p "$results"
status=0
n=0
for fmu in "$fmus"/native/{QuarterCarPlant,SuspensionController,VehiclePlant}.fmu "$@"; do
    n=$((n + 1))
    model="$(basename "$fmu" .fmu)"
    [ "$n" -gt 3 ] && model="$n-$model"  # the extra FMUs: numbered
    for mode in default cs; do
        kind=()
        [ "$mode" = cs ] && kind=(-k cs)
        out="$results/$model.$mode"
        mkdir -p "$out.tmp"
        rc=0
        "$checker" "${kind[@]}" -h 5e-5 -s 1.5 -l "$level" -t "$out.tmp" -o "$out.csv" \
            -e "$out.log" "$fmu" > "$out.stdout" 2>&1 || rc=$?
        rows=0
        [ -f "$out.csv" ] && rows="$(($(wc -l < "$out.csv") - 1))"
        echo "== $model ($mode, $fmu): exit $rc, $rows output rows"
        # the checker's own messages of level warning and above, counted, then its summary
        grep -h -E "^\[(WARNING|ERROR|FATAL)\]" "$out.log" | sort | uniq -c | head -n 40 \
            || true
        sed -n '/FMU check summary/,$p' "$out.log" | tr -s '\t' ' ' | sed 's/^/   /'
        [ "$rc" -eq 0 ] || status=1
    done
done
exit "$status"
