#!/bin/sh
# man/commands.sh ORIENTCTL: the COMMANDS section of orientctl(1), for help2man's --include:
# each command that `orientctl --help` lists, with its own --help verbatim, so the man page says
# exactly what the program does.
set -eu
ctl=$1
printf '[COMMANDS]\n'
"$ctl" --help | sed -n '/^Commands:/,/^$/p' | awk 'NR > 1 && NF { print $1 }' |
while read -r cmd; do
  printf '.SS %s\n.nf\n' "$cmd"
  # roff: a backslash is \e, a minus \-, and a line may not start with a dot or a quote
  "$ctl" "$cmd" --help | sed -e 's/\\/\\e/g' -e 's/-/\\-/g' -e "s/^\([.']\)/\\\\\&\1/"
  printf '.fi\n'
done
