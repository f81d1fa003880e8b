"""Shared test set-up."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _restore_denormals():
    """DDPG turns on flush-to-zero (a process-wide FPU mode) for speed; undo it after each test.

    Left on, it leaks into later tests in the same process, and hypothesis refuses to draw
    floats when subnormals cannot be represented.
    """
    yield
    import torch

    torch.set_flush_denormal(False)
