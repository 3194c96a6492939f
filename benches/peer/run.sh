#!/usr/bin/env bash
# The MuJoCo peer of the rollout benchmark: sets up its own virtual environment (in target/,
# reused across runs), times mujoco.rollout on the batch of benches/rollout.rs, and prints the
# side-by-side table with the criterion results of the same `cargo xtask bench` run.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
venv="$root/target/peer-venv"
python=${PYTHON:-python3}
if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv" || { echo "peer: cannot create a virtual environment with $python (Debian: apt install python3-venv)" >&2; exit 1; }
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt" \
  || { echo "peer: pip could not install $here/requirements.txt (is PyPI reachable?)" >&2; exit 1; }
exec "$venv/bin/python" "$here/rollout.py" \
  --model "$root/assets/models/chain.xml" --criterion "$root/target/criterion" "$@"
