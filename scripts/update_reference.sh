#!/usr/bin/env bash
# Writes the key tables of docs/reference.md from the program's own key tables
# (`shakedown keys KIND --markdown`), each between its marker comments
#   <!-- keys KIND: … -->   and   <!-- end keys KIND -->
#   scripts/update_reference.sh [SHAKEDOWN]           rewrite docs/reference.md
#   scripts/update_reference.sh --check [SHAKEDOWN]   exit 1 with a diff if it differs (the
#                                                     ctest docs_reference_matches_key_tables)
# SHAKEDOWN is the program to ask, default build/release/shakedown.
set -euo pipefail
cd "$(dirname "$0")/.."
check=0
if [[ ${1:-} == --check ]]; then
  check=1
  shift
fi
program=${1:-build/release/shakedown}
doc=docs/reference.md
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for kind in scene model path fit settings; do
  grep -q "^<!-- keys $kind: .*-->$" "$doc" || { echo "$doc: no marker <!-- keys $kind: … -->"; exit 1; }
  grep -q "^<!-- end keys $kind -->$" "$doc" || { echo "$doc: no marker <!-- end keys $kind -->"; exit 1; }
  "$program" keys "$kind" --markdown > "$work/$kind.md"
done
# Between the markers: a blank line, the table, a blank line (a table must not run into the
# comment that ends it).
awk -v dir="$work" '
  /^<!-- keys [a-z]+: .*-->$/ {
    print
    kind = $3; sub(/:$/, "", kind)
    file = dir "/" kind ".md"
    print ""
    while ((getline line < file) > 0) print line
    close(file)
    print ""
    inside = 1
    next
  }
  /^<!-- end keys [a-z]+ -->$/ { inside = 0 }
  !inside { print }
' "$doc" > "$work/reference.md"
if (( check )); then
  if ! diff -u "$doc" "$work/reference.md"; then
    echo "docs/reference.md differs from the key tables above: run scripts/update_reference.sh"
    exit 1
  fi
  echo "docs/reference.md matches the key tables"
else
  cp "$work/reference.md" "$doc"
fi
