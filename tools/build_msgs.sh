#!/usr/bin/env bash
# Build and install the ROS 2 interface package thymio_adapt_msgs (msg_defs/) into a venv that
# has the PyPI ROS 2 Jazzy wheels (ros-jazzy-rclpy[fastrtps]), then check that it imports and
# serialises from a neutral working directory.
#
#   tools/build_msgs.sh [--no-build-isolation] [VENV]      (VENV defaults to <repo>/.venv)
#
# Default: pip's build isolation; pip fetches the build requirements of msg_defs/pyproject.toml
# into a temporary environment (about 20 s with a warm pip cache).
# --no-build-isolation: install those build requirements into VENV first and build there
# (about 10 s once they are installed; use it when re-building often).
# Re-run after editing msg_defs/msg/*.msg: pip always rebuilds a local directory.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
isolation=1
venv=""
for arg in "$@"; do
  case "$arg" in
    --no-build-isolation) isolation=0 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) venv="$arg" ;;
  esac
done
venv="${venv:-$root/.venv}"
py="$venv/bin/python"
if [[ ! -x "$py" ]]; then
  echo "build_msgs: no python at $py" >&2
  exit 1
fi

constraints=()
if [[ -f "$root/constraints.txt" ]]; then
  constraints=(-c "$root/constraints.txt")
fi

start=$SECONDS
if [[ $isolation == 1 ]]; then
  "$py" -m pip install "${constraints[@]}" "$root/msg_defs"
else
  mapfile -t build_reqs < <("$py" - "$root/msg_defs/pyproject.toml" <<'EOF'
import sys, tomllib
with open(sys.argv[1], "rb") as f:
    print("\n".join(tomllib.load(f)["build-system"]["requires"]))
EOF
)
  "$py" -m pip install "${constraints[@]}" "${build_reqs[@]}"
  "$py" -m pip install "${constraints[@]}" --no-build-isolation "$root/msg_defs"
fi
echo "build_msgs: installed thymio_adapt_msgs in $((SECONDS - start)) s"

# Check from / so that nothing in the repository can shadow the installed package.
(cd / && "$py" - <<'EOF'
from rclpy.serialization import deserialize_message, serialize_message
from thymio_adapt_msgs.msg import FitnessRecord, Genome, Memome

for cls in (Genome, Memome, FitnessRecord):
    msg = cls(active_sensors=[True] * 7)
    assert deserialize_message(serialize_message(msg), cls) == msg
assert FitnessRecord.SOCIAL == 2
import thymio_adapt_msgs
print("build_msgs: OK,", thymio_adapt_msgs.__file__)
EOF
)
