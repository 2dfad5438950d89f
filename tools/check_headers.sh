#!/usr/bin/env bash
# Every public header compiles on its own (a user includes them one at a time): each is parsed
# alone with -fsyntax-only. Not part of tools/test.sh (about ten minutes on two cores); run it
# after changing a header's includes.
#   bash tools/check_headers.sh [CXX=g++]
set -euo pipefail
cd "$(dirname "$0")/.."
cxx=${1:-g++}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failed=0
for h in $(cd include && find gestalt -name '*.hpp' -not -path '*/detail/*' -not -path '*/impl/*' | sort); do
  extra=()
  case $h in
    gestalt/opencv/*) extra=(-I/usr/include/opencv4) ;;
    gestalt/pcl/*) extra=($(ls -d /usr/include/pcl-* | head -1 | sed 's/^/-I/') -I/usr/include/vtk-9.1) ;;
  esac
  echo "#include \"$h\"" >"$tmp/h.cpp"
  if ! "$cxx" -std=c++17 -fsyntax-only -Iinclude -I/usr/include/eigen3 "${extra[@]}" "$tmp/h.cpp" 2>"$tmp/err"; then
    echo "$h does not compile alone: $(grep -m1 'error' "$tmp/err")"
    failed=1
  fi
done
[ $failed = 0 ] && echo "check_headers: every public header compiles alone"
exit $failed
