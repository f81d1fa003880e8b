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


@pytest.fixture
def use_native(monkeypatch):
    """``use_native(True)`` / ``use_native(False)``: the C++ update on or off for this test
    (``RGSC_NATIVE``). On, it must build: it is skipped only where no C++ compiler exists."""
    import os
    import shutil

    from rgsc.agents import native

    def set_(on: bool) -> None:
        if on and shutil.which(os.environ.get("CXX", "c++")) is None:
            pytest.skip("no C++ compiler: the C++ update cannot be built here")
        monkeypatch.setenv("RGSC_NATIVE", "1" if on else "0")
        native.extension.cache_clear()

    yield set_
    native.extension.cache_clear()  # before monkeypatch restores RGSC_NATIVE
