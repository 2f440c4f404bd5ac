"""Fixtures of the bridge's tests: the MSP fuzzing proxy (``msp_fuzz_proxy.py``, a test utility
that is also run by hand) between a host and a board."""

import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    'msp_fuzz_proxy', Path(__file__).with_name('msp_fuzz_proxy.py'))
msp_fuzz_proxy = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(msp_fuzz_proxy)


@pytest.fixture
def fuzz_proxy():
    """``make(board_port, seed=0)`` → a started :class:`msp_fuzz_proxy.FuzzProxy`; all are
    stopped after the test."""
    made = []

    def make(board_port, seed=0):
        proxy = msp_fuzz_proxy.FuzzProxy(board_port, seed=seed).start()
        made.append(proxy)
        return proxy

    yield make
    for proxy in made:
        proxy.stop()
