#!/usr/bin/env bash
# Clean builds of a commit and of the working tree's HEAD, side by side (alternated, in fresh
# worktrees and target directories): `cargo build --release -p mbd-cli` (the README's main job
# before it first runs) and the proc-macro crate `mbd-macros` (what `mbd::model!` needs), with
# the slowest units of each from cargo's timings (mbd-models: every reference model's kernels,
# its build script: compiling the models). Prints a table; takes about half an hour on 2 cores.
set -euo pipefail
before=${1:?usage: build-times.sh COMMIT}
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'git -C "$root" worktree remove --force "$work/before" >/dev/null 2>&1 || true;
      git -C "$root" worktree remove --force "$work/after" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git -C "$root" worktree add -f -q "$work/before" "$before"
git -C "$root" worktree add -f -q "$work/after" HEAD
export CARGO_INCREMENTAL=0

# Seconds of a clean `cargo build $2...` in tree $1, and its timing file's units over 2 s.
build() {
  local tree=$1 target="$work/target-$1-$RANDOM"
  shift
  local start end
  start=$(date +%s.%N)
  if ! (cd "$work/$tree" && CARGO_TARGET_DIR="$target" cargo build -q --timings "$@" \
    >"$work/build.log" 2>&1); then
    echo "cargo build $* failed in $tree:" >&2
    tail -n 30 "$work/build.log" >&2
    exit 1
  fi
  end=$(date +%s.%N)
  printf '%s  %-7s %6.1f s' "$*" "$tree" "$(awk -v a="$start" -v b="$end" 'BEGIN { print b - a }')"
  # The mbd units over 2 s, from the timing file's unit data (one JSON field per line: name,
  # then target, then duration): a library by its name alone, any other with cargo's target
  # text (a binary, a build script or its run); a unit twice is built for host and target.
  awk '/^ *"name":/ { gsub(/[",]/, ""); name = $2 }
       /^ *"target":/ { sub(/^ *"target": *"/, ""); sub(/",? *$/, ""); target = $0 }
       /^ *"duration":/ {
         gsub(/[",]/, "")
         what = target ~ /^ *$/ ? "" : " (" target ")"
         gsub(/\\"/, "", what); gsub(/  +/, " ", what); sub(/\( /, "(", what)
         if (name ~ /^mbd/ && $2 > 2) printf "   %s%s %.1f s", name, what, $2
       }' "$target/cargo-timings/cargo-timing.html"
  echo
  rm -rf "$target"
}

for round in 1 2; do
  for tree in before after; do
    build "$tree" --release -p mbd-cli
  done
done
for tree in before after; do
  build "$tree" -p mbd-macros
done
