#!/usr/bin/env bash
# completion_test BIN_DIR: host/cli/soi-completion.bash completes soi's subcommands and options
# from its --help, as bash would ask it to.
set -u
PATH=$1:$PATH
source "$(dirname "$0")/../../../host/cli/soi-completion.bash"
status=0
expect() {  # WANT WORD...: the completions of the last word hold WANT
  local want=$1
  shift
  COMP_WORDS=("$@")
  COMP_CWORD=$((${#COMP_WORDS[@]} - 1))
  COMPREPLY=()
  _soi_complete
  if [[ " ${COMPREPLY[*]} " != *" $want "* ]]; then
    echo "completion of '$*': got '${COMPREPLY[*]}', expected $want among them"
    status=1
  fi
}
expect dataset soi dat
expect check soi dataset ch
expect --repair soi dataset check --rep
expect --version soi --ver
expect compress soi comp
[ $status -eq 0 ] && echo "completion: soi's subcommands and options complete from its --help"
exit $status
