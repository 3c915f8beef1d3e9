#!/bin/sh
# The browser tests as ctest runs them: checks that node, the npm packages and Chromium are there
# (scripts/setup installs them), then runs a test script (default console_test.mjs) with the given
# arguments.
#   run.sh [SCRIPT.mjs] [--chromium PATH] ARGS...
#   run.sh console_test.mjs --sim SOI_SIM --cartd SOI_CARTD --scenes DIR --artifacts DIR
#   run.sh report_test.mjs --soi SOI --artifacts DIR
here=$(cd "$(dirname "$0")" && pwd)
script=console_test.mjs
case ${1:-} in *.mjs) script=$1; shift ;; esac
chromium=/usr/bin/chromium
prev=""
for a in "$@"; do
  [ "$prev" = "--chromium" ] && chromium=$a
  prev=$a
done
missing=""
command -v node >/dev/null 2>&1 || missing="$missing node (Debian package nodejs);"
[ -f "$here/node_modules/playwright-core/package.json" ] || missing="$missing tests/browser/node_modules (npm ci);"
[ -x "$chromium" ] || missing="$missing $chromium (Debian package chromium);"
if [ -n "$missing" ]; then
  echo "browser tests: missing:$missing run scripts/setup" >&2
  exit 1
fi
cd "$here" && exec node "$script" "$@"
