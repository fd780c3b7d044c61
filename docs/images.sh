#!/usr/bin/env bash
# Regenerates every image the README shows, from the current build, with the commands
# the README names beside each. Run from the repository root; the viewer's screenshot
# needs a display (a private Xvfb is started when DISPLAY is unset).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
k=target/release/komorebi

$k render --out docs/avenue.png
$k render --out docs/avenue-radial.png --width 640 --height 360 --technique radial-blur
$k render --out docs/avenue-none.png --width 640 --height 360 --technique none
$k render --out docs/window.png --width 640 --height 360 --scene window
$k render --out docs/day.png --width 640 --height 360 --preset day
$k render --out docs/sunset.png --width 640 --height 360 --preset sunset
$k compare --out docs/figures --width 480 --height 270
$k bench --from-json docs/bench.json --plot docs/bench-pareto.png >/dev/null
$k bench --from-json docs/bench-640x360.json --plot docs/bench-640x360-pareto.png >/dev/null

# The viewer: radial blur left of the divider, volumetric right, the panel showing.
if [ -z "${DISPLAY:-}" ]; then
  Xvfb :97 -screen 0 1280x720x24 -nolisten tcp >/dev/null 2>&1 &
  xvfb=$!
  trap 'kill $xvfb' EXIT
  export DISPLAY=:97
  sleep 1
fi
$k view --size 1280x720 --technique radial-blur --split volumetric --frames 40 --screenshot docs/viewer.png

# Bevy: its VolumetricFog (left) and Komorebi's volumetric march (right) on the avenue.
cargo build --release -p komorebi_bevy --example bevy_side_by_side
target/release/examples/bevy_side_by_side volumetric docs/bevy_side_by_side.png
