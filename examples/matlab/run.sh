#!/bin/sh
# The MATLAB/Octave route end to end (examples/matlab/README.md): export uavfog-bench/1,
# answer every instance with trivial_answers.m under Octave, score the answers.
#   sh examples/matlab/run.sh [OUT]      (default OUT: matlab-run)
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-matlab-run}"
uavfog bench export --out "$out/export"
octave --no-gui --norc --quiet --eval "addpath('$here'); n = trivial_answers('$out/export', '$out/answers'); printf('%d answers written\n', n);"
uavfog bench score --answers "$out/answers" --name trivial --out "$out/scored"
