#!/bin/sh
# Regenerates every figure of docs/gallery from the built binary (cargo build --release first):
# the paper's Figs. 13-18 on the Table 4 design, Figs. 20-21 on the prototype. The gallery holds
# SVGs only; for a PNG, `rsvg-convert -z 2 FIG.svg -o FIG.png` (librsvg2-bin) renders one at
# twice the size with the DejaVu Sans the layout assumes.
set -eu
cd "$(dirname "$0")/../.."
bin=target/release/stickslip
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
$bin sweep frequency-amplitude --out "$tmp/fa"
$bin sweep phase --out "$tmp/phase"
$bin sweep friction --out "$tmp/friction"
$bin sweep amplitude --preset presets/prototype.toml --out "$tmp/proto-amplitude"
$bin sweep phase --preset presets/prototype.toml --from 0 --to 3.14159 --steps 37 --out "$tmp/proto-phase"
g=docs/gallery
cp "$tmp/fa/velocity.svg" $g/fig13-velocity-frequency-amplitude.svg
cp "$tmp/fa/power.svg" $g/fig14-power-frequency-amplitude.svg
cp "$tmp/phase/velocity.svg" $g/fig15-velocity-phase.svg
cp "$tmp/phase/power.svg" $g/fig16-power-phase.svg
cp "$tmp/friction/velocity.svg" $g/fig17-velocity-friction.svg
cp "$tmp/friction/power.svg" $g/fig18-power-friction.svg
cp "$tmp/proto-amplitude/velocity.svg" $g/fig20-prototype-velocity-amplitude.svg
cp "$tmp/proto-phase/velocity.svg" $g/fig21-prototype-velocity-phase.svg
