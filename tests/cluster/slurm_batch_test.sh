#!/usr/bin/env bash
# soi batch on a real one-node Slurm (scripts/slurm-local: Debian's slurm-wlm and munge, started
# here with a generated slurm.conf): GIVEN a small capture, WHEN `soi batch track` runs it in
# work units on the local engine and on Slurm, THEN both results are byte-identical to one
# `soi track` process; a task that fails once is retried and the result is the same; a task that
# keeps failing is reported by id and the batch resumes after it to the same result; `soi batch
# compress` on Slurm writes one `soi compress` process's container byte for byte. Prints each
# engine's wall time and the overhead a task of Slurm against the local engine.
#   slurm_batch_test.sh SOI SOI_SIM_CAPTURE WORKDIR
# Exit 77 (ctest: skipped) where slurm or munge are missing or not root.
set -euo pipefail
soi=$1 capture_tool=$2 work=$3
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
for p in slurmctld slurmd munged sbatch squeue; do
  if ! PATH=$PATH:/usr/sbin command -v "$p" >/dev/null; then
    echo "SKIPPED: $p not found (Debian's slurm-wlm and munge; scripts/setup installs them)"
    exit 77
  fi
done
if [ "$(id -u)" != 0 ]; then
  echo "SKIPPED: slurmd must start as root"
  exit 77
fi
rm -rf "$work"
mkdir -p "$work"
cluster=$work/cluster
"$root/scripts/slurm-local" start "$cluster"
trap '"$root/scripts/slurm-local" stop "$cluster"' EXIT
export SLURM_CONF=$cluster/slurm.conf
fail() { echo "FAILED: $*"; exit 1; }
sum() { sha256sum "$1" | cut -d' ' -f1; }
now() { date +%s.%N; }

"$capture_tool" --scene gallery --size 512 --spacing 0.1 --region 9.6 3.1 10.4 3.9 \
  --camera-assembly ideal --out "$work/cap" > "$work/capture.log"
"$soi" track "$work/cap/dataset" -o "$work/single.json" > "$work/single.log"
want=$(sum "$work/single.json")
tasks_args=(--records-per-task 16 --jobs 2)

t0=$(now)
"$soi" batch track "$work/cap" --out "$work/local" "${tasks_args[@]}" > "$work/local.log" 2>&1 ||
  { cat "$work/local.log"; fail "local engine"; }
t1=$(now)
"$soi" batch track "$work/cap" --out "$work/slurm" "${tasks_args[@]}" --engine slurm \
  > "$work/slurm.log" 2>&1 || { cat "$work/slurm.log"; fail "slurm engine"; }
t2=$(now)
for e in local slurm; do
  got=$(sum "$work/$e/out/0-cap/detections-offline.json")
  [ "$got" = "$want" ] || fail "$e engine's result $got differs from one process's $want"
done
tasks=$(python3 -c "import json; p=json.load(open('$work/slurm/plan.json')); print(sum(len(s['tasks']) for s in p['stages']))")
python3 - "$t0" "$t1" "$t2" "$tasks" <<'PY'
import sys
t0, t1, t2, n = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
print(f"identical: one process, local engine and Slurm give the same detections file")
print(f"wall: local engine {t1 - t0:.2f} s, Slurm {t2 - t1:.2f} s for {n} tasks: "
      f"overhead {((t2 - t1) - (t1 - t0)) / n:.2f} s a task")
PY

# Compression by reference groups: byte-identical to one soi compress process.
"$soi" compress "$work/cap" --width 256 -o "$work/single.soi" > "$work/compress.log" 2>&1
"$soi" batch compress "$work/cap" --out "$work/compress" --groups-per-task 4 --engine slurm \
  --width 256 > "$work/compress-batch.log" 2>&1 || { cat "$work/compress-batch.log"; fail "compress"; }
[ "$(sum "$work/compress/out/sea.soi")" = "$(sum "$work/single.soi")" ] ||
  fail "soi batch compress on Slurm differs from one soi compress"
echo "identical: soi batch compress on Slurm gives one soi compress's container"

# A task that fails once: retried, same result.
SOI_BATCH_FAULT=detect:1:1 "$soi" batch track "$work/cap" --out "$work/retry" "${tasks_args[@]}" \
  --engine slurm --retries 1 > "$work/retry.log" 2>&1 || { cat "$work/retry.log"; fail "retry"; }
grep -q "detect   4 tasks: 0 done before, 4 ran, 1 retried, 0 failed" "$work/retry.log" ||
  { cat "$work/retry.log"; fail "the retry was not reported"; }
[ "$(sum "$work/retry/out/0-cap/detections-offline.json")" = "$want" ] || fail "retry's result"
echo "retried: detect[1] failed once, ran again, same result"

# A task that keeps failing: reported by id, the batch fails; a resume finishes it.
if SOI_BATCH_FAULT=detect:2:9 "$soi" batch track "$work/cap" --out "$work/resume" \
  "${tasks_args[@]}" --engine slurm --retries 1 > "$work/fail.log" 2>&1; then
  fail "a batch with a task failing every attempt succeeded"
fi
grep -q "FAILED detect\[2\]: attempt 2 exit 75" "$work/fail.log" ||
  { cat "$work/fail.log"; fail "the failed task was not named"; }
"$soi" batch resume "$work/resume" --engine slurm > "$work/resume.log" 2>&1 ||
  { cat "$work/resume.log"; fail "resume"; }
grep -q "detect   4 tasks: 3 done before, 1 ran" "$work/resume.log" ||
  { cat "$work/resume.log"; fail "the resume ran more than the failed task"; }
[ "$(sum "$work/resume/out/0-cap/detections-offline.json")" = "$want" ] || fail "resume's result"
echo "resumed: detect[2] reported by id after 2 attempts; the resume ran it alone, same result"
