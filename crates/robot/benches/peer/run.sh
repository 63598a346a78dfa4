#!/usr/bin/env bash
# Peer benchmark: Pinocchio (C++, from PyPI wheels) on the robots kinesight benchmarks.
#
#   bash crates/robot/benches/peer/run.sh
#
# Idempotent: creates a venv under ${KINESIGHT_PEER_DIR:-target/peer} (relative to the repo
# root), installs the pinned wheels only if missing, recompiles only when the C++ source (or
# compiler flags) changed, then runs the checks and timings.
#
# Knobs (environment): KINESIGHT_PEER_DIR, PYTHON (default python3), CXX (default g++),
# PEER_REPS (default 7), PEER_TARGET_MS (default 100), PEER_MIN_CALLS (default 100000),
# PEER_RUNS (runs of the whole binary, default 3; a summary table aggregates them),
# PEER_FILTER (substring of measurement names to run), PEER_FORCE_BUILD=1.
# Results: $KINESIGHT_PEER_DIR/results/run-<k>.csv and summary.csv.
set -euo pipefail

PIN_VERSION="4.1.0"          # pulls libpinocchio==4.1.0 (and cmeel-boost ~=1.90.0, coal 3.x)
CMEEL_EIGEN_VERSION="3.4.1"

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../../../.." && pwd)"
cd "$ROOT"

PEER_DIR="${KINESIGHT_PEER_DIR:-target/peer}"
mkdir -p "$PEER_DIR"
PEER_DIR="$(cd "$PEER_DIR" && pwd)"
VENV="$PEER_DIR/venv"
PY="${PYTHON:-python3}"
CXX="${CXX:-g++}"
SRC="$HERE/pinocchio_bench.cpp"
BIN="$PEER_DIR/pinocchio_bench"

log() { printf '[peer] %s\n' "$*" >&2; }

# --- 1. venv -------------------------------------------------------------------------------
if [[ ! -x "$VENV/bin/python" ]] || ! "$VENV/bin/python" -m pip --version >/dev/null 2>&1; then
  log "creating venv $VENV with $($PY --version 2>&1)"
  rm -rf "$VENV"
  if ! "$PY" -m venv "$VENV"; then
    # Debian's system python3 splits venv/ensurepip into python3-venv.
    if command -v apt-get >/dev/null 2>&1 && [[ "$(id -u)" == 0 ]]; then
      log "python3 -m venv failed; installing python3-venv with apt-get"
      apt-get update -qq && apt-get install -y -qq python3-venv
      rm -rf "$VENV"
      "$PY" -m venv "$VENV"
    else
      log "error: '$PY -m venv' failed; install python3-venv (Debian) or set PYTHON=..."
      exit 1
    fi
  fi
fi

# --- 2. wheels (only if missing / wrong version) -------------------------------------------
installed_version() {
  "$VENV/bin/python" - "$1" <<'EOF' 2>/dev/null || true
import sys
from importlib.metadata import version, PackageNotFoundError
try:
    print(version(sys.argv[1]))
except PackageNotFoundError:
    pass
EOF
}
if [[ "$(installed_version pin)" != "$PIN_VERSION" || "$(installed_version cmeel-eigen)" != "$CMEEL_EIGEN_VERSION" ]]; then
  log "pip install pin==$PIN_VERSION cmeel-eigen==$CMEEL_EIGEN_VERSION"
  "$VENV/bin/python" -m pip install --disable-pip-version-check -q \
    "pin==$PIN_VERSION" "cmeel-eigen==$CMEEL_EIGEN_VERSION"
fi
SITE="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
P="$SITE/cmeel.prefix"
[[ -f "$P/include/pinocchio/multibody.hpp" ]] || { log "error: no Pinocchio headers under $P"; exit 1; }

# --- 3. compile (only if the source is newer than the binary, or the flags changed) ---------
# -isystem keeps Eigen/Pinocchio's own (harmless) -Wstringop-overread warnings quiet.
CXXFLAGS=(-std=c++17 -O3 -march=native -DNDEBUG
  -isystem "$P/include" -isystem "$P/include/eigen3"
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30
  -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_FUSION_INVOKE_MAX_ARITY=12)
# (Not -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION: with these wheels it aborts with bad_get.)
LDFLAGS=(-L"$P/lib" -Wl,-rpath,"$P/lib" -lpinocchio_default -lboost_filesystem -lboost_serialization)
BUILD_ID="$("$CXX" --version | head -n1) ${CXXFLAGS[*]} ${LDFLAGS[*]}"
if [[ "${PEER_FORCE_BUILD:-0}" == 1 || ! -x "$BIN" || "$SRC" -nt "$BIN" \
      || "$(cat "$BIN.flags" 2>/dev/null)" != "$BUILD_ID" ]]; then
  log "compiling $SRC (takes a few minutes: Pinocchio is header-heavy)"
  "$CXX" "${CXXFLAGS[@]}" -Wno-stringop-overread "$SRC" -o "$BIN.tmp" "${LDFLAGS[@]}"
  mv -f "$BIN.tmp" "$BIN"
  printf '%s' "$BUILD_ID" >"$BIN.flags"
else
  log "binary up to date: $BIN"
fi

# --- 4. configuration + run ----------------------------------------------------------------
pkgs=(pin libpinocchio cmeel-eigen cmeel-boost coal)
echo "== configuration =="
echo "date        $(date -u +%Y-%m-%dT%H:%M:%SZ)"
echo "cpu         $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//') ($(nproc) cores online)"
echo "load avg    $(cut -d' ' -f1-3 /proc/loadavg)"
echo "compiler    $("$CXX" --version | head -n1)"
shown=(); for f in "${CXXFLAGS[@]}"; do [[ "$f" == -isystem || "$f" == "$P"* ]] || shown+=("$f"); done
echo "flags       ${shown[*]} -isystem \$P/include{,/eigen3} -lpinocchio_default (single thread)"
echo "prefix      \$P = $P"
echo "python      $("$VENV/bin/python" --version 2>&1) ($VENV)"
for p in "${pkgs[@]}"; do printf 'wheel       %s==%s\n' "$p" "$(installed_version "$p")"; done
echo "binary      $BIN"
RUNS="${PEER_RUNS:-3}"
echo "reps        ${PEER_REPS:-7} x ~${PEER_TARGET_MS:-100} ms (>= ${PEER_MIN_CALLS:-100000} calls each), $RUNS run(s) of the binary"
echo
RES="$PEER_DIR/results"
mkdir -p "$RES"
for ((k = 1; k <= RUNS; ++k)); do
  echo "== run $k/$RUNS =="
  # Checks are printed (and fail the script) on every run; the binary exits 1 on a failed check.
  PEER_CSV="$RES/run-$k.csv" "$BIN"
  echo
done
if ((RUNS > 1)); then
  echo "== summary over $RUNS runs: ns_per_call = median of the per-run medians; min = min over all reps =="
  "$VENV/bin/python" - "$RES" "$RUNS" <<'EOF'
import csv, statistics, sys
res, runs = sys.argv[1], int(sys.argv[2])
rows = {}
for k in range(1, runs + 1):
    with open(f"{res}/run-{k}.csv") as f:
        for r in csv.DictReader(f):
            rows.setdefault(r["name"], []).append((float(r["ns_per_call_median"]), float(r["ns_min"])))
with open(f"{res}/summary.csv", "w", newline="") as out:
    w = csv.writer(out)
    w.writerow(["name", "ns_per_call", "ns_min", "run_medians"])
    print(f"{'name':<48} {'ns_per_call':>11} {'min':>9}  per-run medians")
    for name, v in rows.items():
        med = statistics.median(m for m, _ in v)
        mn = min(x for _, x in v)
        per = " ".join(f"{m:.0f}" for m, _ in v)
        print(f"{name:<48} {med:>11.1f} {mn:>9.1f}  {per}")
        w.writerow([name, f"{med:.1f}", f"{mn:.1f}", per])
print(f"(CSV: {res}/summary.csv)")
EOF
fi
