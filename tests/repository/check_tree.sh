#!/usr/bin/env bash
# The repository's own rules over every tracked file (git ls-files), run by ctest as
# Repository.CitesOnlyItsOwnFiles (tests/repository.cmake):
#  1. Nothing cites a document outside the repository: no design notes or rig descriptions kept
#     beside the project, and no path into a sibling folder of the checkout. What the code cites
#     lives in docs/ (docs/architecture.md, docs/rig_model.md, ...).
#  2. Every #include of a project header is spelled from the source root ("core/x.hpp"), never a
#     relative path that climbs out of its folder, which would also get around the per-library
#     include roots (docs/architecture.md, "Layering, enforced").
# Usage: check_tree.sh SOURCE_DIR. Exit 0 clean, 1 with each offending line listed, 77 (skipped)
# outside a git work tree (a source tarball has no file list to check).
set -euo pipefail
cd "${1:?usage: check_tree.sh SOURCE_DIR}"
if ! git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "not a git work tree: skipped"
  exit 77
fi

# Written with character classes so that this file does not match itself.
outside='DESIGN[.]md|RIG_MODEL[.]md|[.][.]/shared([/[:space:]"`)]|$)|/work/[s]hared'
relative_include='^[[:space:]]*#[[:space:]]*include[[:space:]]*"[.][.]/'

status=0
files=$(git ls-files -z | xargs -0 -r grep -I -l -E "$outside" -- 2>/dev/null || true)
if [ -n "$files" ]; then
  echo "files that cite documents outside the repository (cite docs/ instead):"
  git ls-files -z | xargs -0 -r grep -I -n -E "$outside" -- || true
  status=1
fi
includes=$(git ls-files -z -- '*.hpp' '*.cpp' '*.h' '*.cc' '*.in' |
           xargs -0 -r grep -n -E "$relative_include" -- || true)
if [ -n "$includes" ]; then
  echo "includes by a relative path (spell them from the source root, \"core/x.hpp\"):"
  echo "$includes"
  status=1
fi
if [ "$status" -eq 0 ]; then
  echo "$(git ls-files | wc -l) tracked files: no outside citations, no relative includes"
fi
exit "$status"
