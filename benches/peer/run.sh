#!/usr/bin/env bash
# The Python peers of the benchmarks, run after criterion in `cargo xtask bench`:
#   run.sh rollout     mujoco.rollout on the batch of benches/rollout.rs
#   run.sh unet_train  the PyTorch twin of crates/diffusion/benches/train_step.rs
#   run.sh scene_encoders the PyTorch twin of the scene encoders of
#                      crates/diffusion/benches/scene_step.rs (in unet_train's environment)
#   run.sh python_mppi one MPPI command on the rope: subdiff (python/) against pytorch_mppi
#                      over mujoco.rollout, both timed here (no criterion side)
# Each peer has its own virtual environment in target/peer/<peer> (reused across runs; torch
# from PyPI brings its CUDA wheels, about 5 GB, unused on the CPU), times the peer, and prints
# the side-by-side table with the criterion results of the same run: results written before the
# run began (`--since`, Unix seconds: `cargo xtask bench` passes its own start, run.sh alone its
# own) are refused as stale, never paired with a fresh peer timing.
set -euo pipefail
since=$(date +%s)
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
peer=${1:?usage: run.sh rollout|unet_train|scene_encoders|python_mppi [args]}
shift
# The environment a peer runs in: its own, but the PyTorch twins share one (torch is 5 GB).
environment=$peer
case "$peer" in
  rollout) args=(--root "$root") ;;
  unet_train) args=() ;;
  scene_encoders) args=(); environment=unet_train ;;
  python_mppi) args=(--root "$root") ;;
  *) echo "peer: unknown peer '$peer' (rollout, unet_train, scene_encoders, python_mppi)" >&2; exit 2 ;;
esac
venv="$root/target/peer/$environment"
python=${PYTHON:-python3}
if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv" || { echo "peer: cannot create a virtual environment with $python (Debian: apt install python3-venv)" >&2; exit 1; }
fi
requirements="$here/$environment.requirements.txt"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$requirements" \
  || { echo "peer: pip could not install $requirements (is PyPI reachable?)" >&2; exit 1; }
if [ "$peer" = python_mppi ]; then
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$root/python" \
    || { echo "peer: pip could not install $root/python" >&2; exit 1; }
fi
exec "$venv/bin/python" "$here/$peer.py" "${args[@]}" --criterion "$root/target/criterion" --since "$since" "$@"
