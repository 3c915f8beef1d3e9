#!/bin/sh
# bench_help: each benchmark program given answers --help (exit 0, its usage on stdout) without
# running (Google Benchmark programs print its flags), and leaves the folder it was started in
# empty.
set -u
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir" || exit 1
status=0
for b in "$@"; do
  name=$(basename "$b")
  out=$(timeout 60 "$b" --help 2>&1)
  rc=$?
  if [ $rc -ne 0 ]; then
    echo "$name --help: exit $rc, expected 0"
    status=1
  elif ! printf '%s\n' "$out" | grep -qiE 'usage|--help|--benchmark_'; then
    echo "$name --help: no usage in its output"
    status=1
  fi
  if [ -n "$(ls -A)" ]; then
    echo "$name --help: wrote into the working folder:" $(ls -A)
    rm -rf ./* ./.[!.]* 2>/dev/null
    status=1
  fi
done
[ $status -eq 0 ] && echo "bench_help: $# programs answer --help and write nothing here"
exit $status
