#!/usr/bin/env bash
# Re-makes the NLvib reference curves of tests/data/nlvib-03 and nlvib-07 under GNU Octave
# (each folder's README.md says how its points are reached; about 4 min for 03, 6 min for 07 on a loaded machine).
# Usage: tests/data/nlvib-recipe/run.sh /path/to/NLvib
# NLvib (the MATLAB/Octave toolbox of M. Krack and J. Gross, GPL) is not part of railvib:
# give the path of a checkout of it. These scripts only call its functions.
set -euo pipefail
nlvib=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
data=$(dirname "$here")
for ex in 03 07; do
  mkdir -p "$data/nlvib-$ex"
  octave-cli --no-gui --quiet --eval "
    addpath('$nlvib/SRC'); addpath('$nlvib/SRC/MechanicalSystems'); addpath('$here');
    outdir = '$data/nlvib-$ex';
    ex$ex"
done
