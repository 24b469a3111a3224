#!/usr/bin/env bash
# Strict build of the intro plus the given chapters only, from their stored outputs (no execution).
# Usage: tools/check_chapter.sh book/01_flow.ipynb [book/02_lagrangian_chaos.ipynb ...]
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
cp "$top/_config.yml" "$tmp/"
sed -i 's/execute_notebooks: force/execute_notebooks: "off"/' "$tmp/_config.yml"
mkdir -p "$tmp/book"
cp "$top/book/intro.md" "$tmp/book/"
cp -r "$top/book/_ext" "$tmp/book/"
{ echo "format: jb-book"; echo "root: book/intro"; echo "chapters:"; } > "$tmp/_toc.yml"
for nb in "$@"; do
  cp "$top/$nb" "$tmp/book/"
  echo "  - file: book/$(basename "${nb%.*}")" >> "$tmp/_toc.yml"
done
[ -d "$top/book/images" ] && cp -r "$top/book/images" "$tmp/book/"
jupyter-book build "$tmp" -W -n --keep-going
echo "strict build OK: $tmp/_build/html"
