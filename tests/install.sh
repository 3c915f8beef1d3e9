#!/usr/bin/env bash
# install.sh BUILD_DIR SOURCE_DIR
# The install tree (cmake/SoiPackaging.cmake): `cmake --install --strip` (as the packages are
# built) into a fresh prefix, then from there `soi --help`, `soi demo --help`, an installed
# example config checked by soi-cartd and a scene lookup by soi-sim, with no SOI_SCENES_PATH and
# the build tree out of reach of the programs' relative lookups. Fails if an installed program
# holds the source or build directory's path, or an RPATH/RUNPATH that is not $ORIGIN-based.
set -euo pipefail
build=$(cd "$1" && pwd -P) src=$(cd "$2" && pwd -P)
prefix=$(mktemp -d -t soi-install.XXXXXX)
trap 'rm -rf "$prefix"' EXIT
unset SOI_SCENES_PATH
fail() { echo "install test: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" --strip > "$prefix.log" 2>&1 ||
  { cat "$prefix.log" >&2; rm -f "$prefix.log"; fail "cmake --install failed"; }
rm -f "$prefix.log"
case $prefix in "$build"/* | "$src"/*) fail "the prefix $prefix lies inside the tree" ;; esac

for f in bin/soi bin/soi-sim bin/soi-sim-capture bin/soi-cartd lib/systemd/system/soi-cartd.service \
  share/soi/scenes/office.yaml share/soi/scenes/gallery.yaml share/soi/examples/sim-office.yaml \
  share/soi/examples/cart-zlac8015d-v4l2.yaml share/soi/console/index.html \
  share/bash-completion/completions/soi share/bash-completion/completions/soi-cartd; do
  [ -f "$prefix/$f" ] || fail "not installed: $f"
done
grep -qx "ExecStart=$prefix/bin/soi-cartd --config /etc/soi/cart.yaml" \
  "$prefix/lib/systemd/system/soi-cartd.service" || fail "the unit does not start $prefix/bin/soi-cartd"

# Man pages when the build made them (help2man; cmake/SoiManPages.cmake).
if [ -f "$build/man/soi.1" ]; then
  for p in soi soi-sim soi-sim-capture soi-cartd; do
    [ -s "$prefix/share/man/man1/$p.1" ] || fail "share/man/man1/$p.1 is not installed"
  done
  grep -q 'SUBCOMMANDS\|Subcommands' "$prefix/share/man/man1/soi.1" || fail "soi.1 lists no subcommands"
fi
for exe in "$prefix"/bin/*; do
  name=${exe##*/}
  # Nothing from the trees the program was built in: no path in its bytes, no run path into them.
  if hits=$(strings -a "$exe" | grep -F -e "$src" -e "$build" | head -3) && [ -n "$hits" ]; then
    fail "$name holds a path of the build: $hits"
  fi
  while read -r tag value; do
    IFS=: read -ra entries <<< "$value"
    for e in "${entries[@]}"; do
      case $e in '$ORIGIN' | '$ORIGIN/'*) ;; *) fail "$name: $tag entry '$e' is not \$ORIGIN-based" ;; esac
    done
  done < <(readelf -d "$exe" | sed -n 's/.*(\(RPATH\|RUNPATH\)).*\[\(.*\)\]$/\1 \2/p')
done

cd "$prefix"
out=$("$prefix/bin/soi" --help) || fail "soi --help failed"
grep -q demo <<< "$out" || fail "soi --help lists no demo command"
"$prefix/bin/soi" demo --help > /dev/null || fail "soi demo --help failed"
out=$("$prefix/bin/soi-cartd" --config "$prefix/share/soi/examples/sim-office.yaml" --check-config 2>&1) ||
  fail "soi-cartd --check-config on the installed example: $out"
echo "$out"
# A miss names where it looked: the installed scenes, next to bin/.
if out=$("$prefix/bin/soi-sim" --scene no-such-scene 2>&1); then fail "soi-sim found no-such-scene"; fi
grep -qF "$prefix/share/soi/scenes" <<< "$out" || fail "soi-sim did not look in the install: $out"
echo "install test: $(find "$prefix" -type f | wc -l) files installed, programs run from $prefix"
