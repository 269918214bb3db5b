#!/bin/sh
# Regenerates the figures of docs/results.md and the robust run's cost and sampling study in
# docs/robust.md from the built binary and sampling example (see below): the paper-sized
# optimisation runs (400 x 200, seed 1) of the default study, the paper's three objectives, the
# N_min margin, the README's own study and the robust study, the two optimal designs checked on
# 4,000 fresh robots (the fresh example: plain Monte Carlo, each simulated), and the sampling
# schemes' errors against 40,000 robots.
#
# The runs' own files go to docs/results/ (each run's summary.json as the program wrote it, the
# checks' and Table 4's `simulate --json` objects, and machine.json: date, cores and load, since
# the times depend on them); then the pages' marked blocks (<!-- results:begin NAME --> ...
# <!-- results:end -->) are rewritten from those files by the test that checks them
# (`cargo test --release --test docs results`, with STICKSLIP_RESULTS=write). The test fails
# whenever a page differs from what those files give, so a number is never edited by hand.
#
# It takes 10-30 minutes on 2 cores, most of it the robust run (2.65 M simulations). With
# --render it only rewrites the pages from the files already in docs/results/.
set -eu
cd "$(dirname "$0")/.."
render() {
    STICKSLIP_RESULTS=write cargo test --release --test docs results -- --quiet
}
if [ "${1:-}" = "--render" ]; then
    render
    exit 0
fi
bin=$(pwd)/target/release/stickslip
sampling=$(pwd)/target/release/examples/sampling
fresh=$(pwd)/target/release/examples/fresh
[ -x "$bin" ] && [ -x "$sampling" ] && [ -x "$fresh" ] || {
    echo "results.sh: build first: cargo build --release && cargo build --release -p stickslip-design --example sampling --example fresh" >&2
    exit 1
}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# `stickslip` on the PATH, so that the recorded command lines read as a user types them.
mkdir "$tmp/bin" && ln -s "$bin" "$tmp/bin/stickslip"
PATH="$tmp/bin:$PATH"
# The runs happen in $tmp, beside a copy of presets/, so that the command lines recorded in
# summary.json name `presets/uncertainty.toml` and `--out default`, as a user's would.
root=$(pwd)
cp -r presets "$tmp/presets"
cd "$tmp"
load_before=$(cut -d' ' -f1 /proc/loadavg)
run() {
    name=$1
    shift
    echo "results.sh: $name: stickslip optimize $*" >&2
    stickslip optimize "$@" --out "$name" >/dev/null
    cp "$name/summary.json" "new/$name.json"
}
mkdir new
run default
run margin --set normal_force_margin=0.2956
run paper --formulation paper
run task --constraint 'min_normal_force>=0.1N' --constraint 'mean_power<=88uW' \
    --select max:mean_velocity
run robust --robust --uncertainty presets/uncertainty.toml
# Each selected design under the run's uncertainty, then on 4,000 fresh robots (plain Monte
# Carlo, seed 2), each simulated.
for design in default robust; do
    stickslip simulate --json --preset "$design/selected.toml" \
        --uncertainty presets/uncertainty.toml >"new/check-$design.json"
    "$fresh" "$design/selected.toml" presets/uncertainty.toml 4000 2 >"new/fresh-$design.json"
done
# The sampling schemes' errors on Table 4 and the nominal optimum (docs/robust.md).
echo "results.sh: sampling study" >&2
"$sampling" presets/uncertainty.toml default/selected.toml >new/sampling.json
# Table 4 itself, which the pages compare the optima with.
stickslip simulate --json >new/table4.json
printf '{"date": "%s", "cores": %s, "load_before": %s, "load_after": %s}\n' \
    "$(date -u +%Y-%m-%d)" "$(nproc)" "$load_before" "$(cut -d' ' -f1 /proc/loadavg)" \
    >new/machine.json
# Every file at once, once every run has finished: a failed run leaves the old set.
rm -f "$root"/docs/results/*.json
mkdir -p "$root/docs/results"
cp new/*.json "$root/docs/results/"
cd "$root"
render
