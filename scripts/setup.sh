#!/usr/bin/env bash
# Sets up a fresh machine for garment_insertion_ros: Debian libraries open3d needs, then a .venv with the
# pinned dependencies and the package installed editable. Safe to re-run.
set -euo pipefail
venv=${1:-.venv}
cd "$(dirname "$0")/.."

# open3d imports only with libusb-1.0-0 and libgomp1 present.
bash scripts/debian_packages.sh libusb-1.0-0 libgomp1

# The torch wheel on local disk is for CPython 3.11.
python_bin=$(command -v python3.11 || command -v python3)
if [ ! -x "$venv/bin/python" ]; then
  echo "[setup] creating $venv with $python_bin"
  "$python_bin" -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install -q -r requirements.txt
"$venv/bin/python" -m pip install -q --no-deps --no-build-isolation -e .
"$venv/bin/python" -c "import rclpy, torch, open3d, pybullet, cv2, rosbags; print('[setup] ok: torch', torch.__version__, 'open3d', open3d.__version__)"
