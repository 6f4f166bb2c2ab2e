"""Starting Warp quietly: errors only, and without the CUDA driver notice on a machine that has
no GPU (Warp's native code prints it to stderr at init whatever the log level; on a CPU-only
machine it says nothing a user can act on, and a request for a cuda device fails with its own
error anyway)."""

from __future__ import annotations

import os
import sys
import tempfile

CUDA_NOTICE = "Could not find or load the NVIDIA CUDA driver"


def init_warp():
    """wp.init() with log level errors-only and the no-CUDA-driver line filtered out of stderr
    (anything else Warp prints there is passed on). Returns the warp module."""
    import warp as wp

    wp.config.log_level = 40
    if wp.is_initialized() if hasattr(wp, "is_initialized") else False:
        return wp
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode(errors="replace")
    rest = "".join(line for line in text.splitlines(keepends=True) if CUDA_NOTICE not in line)
    if rest:
        sys.stderr.write(rest)
    return wp
