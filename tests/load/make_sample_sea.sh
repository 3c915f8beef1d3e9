#!/usr/bin/env bash
# The load test's sample sea: a zigzag of 17 x 17 images 5 cm apart over a corner of the
# gallery's cabinet (the cart's own tag fix as each pose), compressed by `soi compress` at 512 px
# with its default codec. Kept between runs: made again only when missing.
#   make_sample_sea.sh SOI_SIM_CAPTURE SOI OUT
set -euo pipefail
capture_tool=$1 soi=$2 out=$3
if [ -f "$out/sea.soi" ]; then
  echo "sample sea: $out/sea.soi (kept)"
  exit 0
fi
rm -rf "$out/capture"
mkdir -p "$out"
"$capture_tool" --scene gallery --size 512 --spacing 0.05 --region 9.6 3.1 10.4 3.9 \
  --camera-assembly ideal --out "$out/capture"
"$soi" compress "$out/capture" --width 512 -o "$out/sea.soi.new"
mv "$out/sea.soi.new" "$out/sea.soi"
