#!/usr/bin/env bash
# The golden outputs: what the program writes for a fixed set of runs, byte for byte. A pure
# refactor must leave every file unchanged; `cargo test --release --test cli golden` runs
# this script into a temporary folder and compares each file with tests/golden/data/.
#
#   tests/golden/record.sh OUT   (STICKSLIP_BIN names the binary; default: stickslip on PATH)
#
# Timings and the program's version are the only things that vary between runs; they are
# dropped (`jq`-free: a sed over summary.json and provenance.json) so what remains is exact.
set -euo pipefail
out=${1:?usage: record.sh OUT}
bin=${STICKSLIP_BIN:-stickslip}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
mkdir -p "$out"
cd "$out"

# 2,000 designs drawn (seeded) over the whole verified region, through `evaluate`.
"$bin" evaluate <"$here/data/region.jsonl" >evaluate.jsonl

# The three optimiser formulations, small enough to run in seconds.
"$bin" optimize --population 40 --generations 12 --seed 7 --out default >/dev/null
"$bin" optimize --formulation paper --population 40 --generations 12 --seed 7 --out paper >/dev/null
"$bin" optimize --robust --uncertainty "$root/presets/uncertainty.toml" \
    --population 24 --generations 6 --seed 7 --out robust >/dev/null

# The paper's two sweep sets (CSV and SVG), coarse.
"$bin" sweep frequency-amplitude --steps 16 --out fv >/dev/null
"$bin" sweep phase --steps 24 --out phase >/dev/null

# The calibration example of docs/fit.md.
"$bin" fit --data "$root/docs/fit-example.csv" --free friction_coefficient,damping --json >fit.json

# What varies between runs of the same program: wall time and the version line.
# The provenance's command line names the binary and the input files by their paths, which
# are where the program was built and the repository was cloned.
for f in */summary.json */provenance.json fit.json; do
    [ -f "$f" ] || continue
    sed -E -i 's/"(seconds|version)": ?[^,}]*/"\1":"-"/g' "$f"
    sed -i "s|\"$bin\"|\"stickslip\"|g; s|$root/|REPO/|g" "$f"
done
rm -f */checkpoint.json */.stickslip.lock
