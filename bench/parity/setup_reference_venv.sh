#!/usr/bin/env bash
# Build the reference virtual environment for bench/parity/: OmniSafe 0.5.0 + Safety-Gymnasium 1.0.
#
# The venv lives OUTSIDE the repository and never enters this package's dependencies.  The parity
# scripts find it through $PARITY_VENV (same default as below).
#
#   bash bench/parity/setup_reference_venv.sh            # Python 3.10.13 (the issue's choice)
#   PARITY_PYTHON=3.11 bash bench/parity/setup_reference_venv.sh
#
# Environment variables:
#   PARITY_VENV             where to build it (default: $HOME/.cache/repro-parity/omnisafe05)
#   PARITY_PYTHON           pyenv version of the interpreter (default: 3.10.13)
#   PARITY_ALLOW_CUDA_TORCH set to 1 to accept a CUDA build of torch when no CPU wheel resolves for
#                           the interpreter (several GB of nvidia-* wheels; refused by default)
#
# torch: we want the CPU wheel, as the main venv gets it (pip's find-links hold
# torch-2.13.0+cpu for cp311 only).  For an interpreter without a local CPU wheel, PyPI serves the
# CUDA build plus ~3 GB of nvidia-* wheels; the script checks what pip would install first and stops
# unless PARITY_ALLOW_CUDA_TORCH=1.
#
# pygame: Safety-Gymnasium 1.0 pins pygame==2.1.0, which has no wheel after cp310.  No module of
# safety_gymnasium imports pygame (it is a rendering extra of its gymnasium pin), so on Python >= 3.11
# the script installs Safety-Gymnasium with --no-deps and its other requirements explicitly.  Its
# navigation-task dataclasses also need Python 3.10's rule for mutable defaults: the parity workers
# restore it for their own process (py310_compat.py) before importing it.
set -euo pipefail

VENV="${PARITY_VENV:-$HOME/.cache/repro-parity/omnisafe05}"
PYVER="${PARITY_PYTHON:-3.10.13}"
TORCH_SPEC="torch==2.13.0"

echo "[parity] venv: $VENV   python: $PYVER"
if [[ ! -x "$VENV/bin/python" ]]; then
    mkdir -p "$(dirname "$VENV")"
    PYENV_VERSION="$PYVER" python"${PYVER%.*}" -m venv "$VENV" 2>/dev/null \
        || PYENV_VERSION="$PYVER" python"$(echo "$PYVER" | cut -d. -f1,2)" -m venv "$VENV"
fi
PY="$VENV/bin/python"
PIP=("$PY" -m pip --quiet)
MINOR="$("$PY" -c 'import sys; print(sys.version_info[1])')"
echo "[parity] interpreter: $("$PY" --version)"

# --- torch: CPU build only, unless told otherwise -------------------------------------------------
REPORT="$(mktemp)"
"${PIP[@]}" install --dry-run --report "$REPORT" "$TORCH_SPEC" 2>/dev/null
CUDA_DEPS="$("$PY" - "$REPORT" <<'EOF'
import json, sys
names = [i["metadata"]["name"].lower() for i in json.load(open(sys.argv[1]))["install"]]
print(" ".join(n for n in names if n.startswith(("nvidia-", "triton", "cuda-"))))
EOF
)"
rm -f "$REPORT"
if [[ -n "$CUDA_DEPS" && "${PARITY_ALLOW_CUDA_TORCH:-0}" != "1" ]]; then
    echo "[parity] No CPU wheel of $TORCH_SPEC resolves for Python $PYVER here; pip would install" >&2
    echo "[parity] the CUDA build with: $CUDA_DEPS" >&2
    echo "[parity] Either PARITY_PYTHON=3.11 (local CPU wheel) or PARITY_ALLOW_CUDA_TORCH=1." >&2
    exit 2
fi
"${PIP[@]}" install "$TORCH_SPEC"

# --- Safety-Gymnasium 1.0 and OmniSafe 0.5.0 -------------------------------------------------------
# Safety-Gymnasium 1.0.0's requirements, as its wheel metadata lists them.
SG_DEPS=("gymnasium==0.28.1" "gymnasium-robotics==1.2.2" "mujoco==2.3.3" "xmltodict>=0.13.0"
    "pyyaml>=6.0" "imageio>=2.27.0")
if [[ "$MINOR" -le 10 ]]; then
    SG_DEPS+=("pygame==2.1.0")
fi
"${PIP[@]}" install --no-deps "safety-gymnasium==1.0.0"
"${PIP[@]}" install "$TORCH_SPEC" "numpy<2" "${SG_DEPS[@]}"
# OmniSafe 0.5.0 with its own requirements; the pins above hold it to Safety-Gymnasium 1.0.0.
"${PIP[@]}" install --no-deps "omnisafe==0.5.0"
"${PIP[@]}" install "$TORCH_SPEC" "numpy<2" "${SG_DEPS[@]}" "tensorboard>=2.8.0" "wandb>=0.13.0" \
    "moviepy>=1.0.0" "typing-extensions>=4.0.0" "typer>=0.7.0" "seaborn>=0.12.2" "pandas==2.0.3" \
    "matplotlib>=3.7.1" "gdown>=4.6.0"

# --- smoke import and version record ----------------------------------------------------------------
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PYTHONPATH="$HERE" "$PY" - <<'EOF'
import warnings
warnings.filterwarnings("ignore")
import py310_compat  # Safety-Gymnasium 1.0's dataclasses need Python 3.10's rule (no-op on 3.10)
py310_compat.apply()
import gymnasium, mujoco, numpy, omnisafe, safety_gymnasium, torch
env = safety_gymnasium.make("SafetyHalfCheetahVelocity-v1")
env.reset(seed=0)
print("[parity] import ok; CUDA build:", torch.version.cuda)
EOF
"$PY" -m pip freeze > "$VENV/parity-freeze.txt"
grep -iE '^(torch|omnisafe|safety-gymnasium|gymnasium|mujoco|numpy|pandas|pygame)==' "$VENV/parity-freeze.txt"
echo "[parity] done: $VENV (full list in $VENV/parity-freeze.txt)"
