#!/usr/bin/env bash
# run-fuzzer.sh BINARY SEED_CORPUS WORK_DIR SECONDS
# Runs a libFuzzer harness for SECONDS, starting from a copy of the seed corpus, and keeps any
# crashing input in WORK_DIR/artifacts for the test log.
set -euo pipefail
bin=$1 seeds=$2 work=$3 secs=$4
rm -rf "$work"
mkdir -p "$work/corpus" "$work/artifacts"
cp -r "$seeds"/. "$work/corpus/"
exec "$bin" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$work/artifacts/" "$work/corpus"
