"""A short soak (benchmarks/soak.py): no exception, no descriptor or memory growth."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from mjland import render

_SOAK = Path(__file__).resolve().parents[1] / "benchmarks" / "soak.py"


def test_a_short_soak_ends_flat_and_without_exceptions():
    try:
        render.select_backend()
    except render.RenderBackendError as error:
        pytest.skip(f"no offscreen OpenGL backend: {error}")
    spec = importlib.util.spec_from_file_location("soak", _SOAK)
    soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(soak)
    result = soak.soak(steps=600, cycles=20, rss_bound_mib=8.0)
    assert result["exceptions"] == 0, result["errors"]
    assert result["end"]["fds"] <= result["start"]["fds"]
    assert result["rss_growth_mib"] < 8.0, result["rss_samples"]
    assert result["passed"]
