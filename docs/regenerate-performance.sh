#!/usr/bin/env bash
# Regenerates the measured sections of docs/performance.md from the benches' own output: each
# section between `<!-- begin NAME -->` and `<!-- end NAME -->` becomes the text that its
# command printed, in a text block, with the date and the machine's CPU. Run from anywhere;
# takes some minutes (the builds' section, a clean build before and after, about half an hour:
# give `--builds BEFORE_COMMIT` to include it).
set -euo pipefail
cd "$(dirname "$0")/.."
doc=docs/performance.md
cpu=$(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2 | sed 's/^ *//' || echo unknown)
cores=$(nproc 2>/dev/null || echo '?')

# Replaces section $1 of the doc with the text on stdin.
splice() {
  local name=$1 body
  body=$(mktemp)
  {
    echo "Measured $(date -u +%Y-%m-%d) on $cores cores of $cpu (\`$2\`):"
    echo
    echo '```text'
    cat
    echo '```'
  } >"$body"
  awk -v name="$name" -v body="$body" '
    $0 == "<!-- begin " name " -->" { print; while ((getline line < body) > 0) print line; skip = 1; next }
    $0 == "<!-- end " name " -->" { skip = 0 }
    !skip { print }
  ' "$doc" >"$doc.new"
  mv "$doc.new" "$doc"
  rm -f "$body"
}

# Section $1 from the command $2..., its output filtered by the extended regex $FILTER if set.
# A command that fails leaves its section as it was.
run() {
  local name=$1 out
  shift
  echo "== $name: $*" >&2
  out=$(mktemp)
  if ! "$@" >"$out" 2>"$out.err"; then
    echo "$name: \`$*\` failed; its section is left as it was:" >&2
    tail -n 20 "$out.err" >&2
    rm -f "$out" "$out.err"
    return 1
  fi
  if [[ -n "${FILTER:-}" ]]; then grep -E "$FILTER" "$out"; else cat "$out"; fi | splice "$name" "$*"
  rm -f "$out" "$out.err"
}

run pump_study cargo bench -q -p mbd-cli --bench pump_study
run pump_tolerances cargo bench -q -p mbd-cli --bench pump_tolerances
run scaling cargo bench -q -p mbd-cli --bench scaling
run campbell cargo bench -q -p mbd-cli --bench campbell
# criterion's lines of estimates, the benchmark's name before each.
FILTER='^[a-z0-9]|^ +time:' run kernels cargo bench -q -p mbd-models --bench kernels
FILTER='^[a-z0-9]|^ +time:' run check cargo bench -q -p mbd-compiler --bench check
if [[ "${1:-}" == "--builds" ]]; then
  run builds docs/build-times.sh "${2:?the commit to compare with}"
fi
