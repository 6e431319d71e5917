#!/bin/sh
# Creates the virtual environment tests/tests/body_cover.rs runs pyLeTalker in:
# target/pyletalker-venv under the workspace root, with pyLeTalker pinned to the
# version the comparison was made against (PyPI pyletalker 0.1.0, GPL-2.0; it
# is run as a reference, none of its code is in phonate).
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
venv="$root/target/pyletalker-venv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet "pyletalker==0.1.0"
"$venv/bin/python" -c "import letalker; print('pyletalker ready:', '$venv')"
