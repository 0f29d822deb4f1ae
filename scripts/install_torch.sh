#!/bin/sh
# Install PyTorch's CPU build before the package itself. Left to itself, pip resolves the
# package's plain `torch` requirement to a multi-GB CUDA build on Linux; the package keeps a
# normal torch range so that users with a GPU build keep theirs.
#   usage: sh scripts/install_torch.sh PATH/TO/python     (TORCH_VERSION overrides 2.13.0)
set -u
PY="$1"
VERSION="${TORCH_VERSION:-2.13.0}"
if "$PY" -c "import torch" >/dev/null 2>&1; then
    echo "torch already installed: $("$PY" -c 'import torch; print(torch.__version__)')"
    exit 0
fi
# PyTorch's own CPU index, where it is reachable; quick to fail where it is not.
if "$PY" -m pip install --quiet --retries 0 --timeout 15 \
        --index-url https://download.pytorch.org/whl/cpu "torch==$VERSION" 2>/dev/null; then
    exit 0
fi
# Otherwise the configured indexes: on these machines a CPU wheel of 2.13.0 lies on disk.
exec "$PY" -m pip install --quiet "torch==$VERSION"
