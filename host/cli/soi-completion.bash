# Bash completion for the Sea of Images programs (soi, soi-sim, soi-sim-capture, soi-cartd),
# read from their own --help: the subcommands and the options of the command typed so far, so it
# never falls behind the programs. Installed to share/bash-completion/completions/<program>.
_soi_complete() {
  local cur=${COMP_WORDS[COMP_CWORD]} prog=${COMP_WORDS[0]} i w
  local -a chain=()
  # The subcommands typed so far: the leading words that are not options.
  for ((i = 1; i < COMP_CWORD; i++)); do
    w=${COMP_WORDS[i]}
    [[ $w == -* ]] && break
    chain+=("$w")
  done
  local help
  help=$("$prog" "${chain[@]}" --help 2>/dev/null) || return 0
  if [[ $cur == -* ]]; then
    mapfile -t COMPREPLY < <(compgen -W "$(grep -oE -- '--[A-Za-z0-9][-A-Za-z0-9_]*' <<< "$help" |
      sort -u)" -- "$cur")
  else
    mapfile -t COMPREPLY < <(compgen -W "$(awk '/^Subcommands:/ {s = 1; next} /^[^ ]/ {s = 0}
      s && NF {print $1}' <<< "$help")" -- "$cur")
  fi
  return 0
}
complete -o default -o bashdefault -F _soi_complete soi soi-sim soi-sim-capture soi-cartd
