"""bench/mjx_profile.py reads kernel times from a GPU's stream rows of a Perfetto trace,
and from nothing else."""

from __future__ import annotations

import importlib.util

import pytest
from repository import ROOT

pytest.importorskip("jax")
_spec = importlib.util.spec_from_file_location("mjx_profile", ROOT / "bench" / "mjx_profile.py")
mjx_profile = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mjx_profile)


def _meta(kind: str, pid: int, name: str, tid: int | None = None) -> dict:
    event = {"ph": "M", "name": kind, "pid": pid, "args": {"name": name}}
    return event if tid is None else event | {"tid": tid}


def _span(pid: int, tid: int, name: str, dur: float) -> dict:
    return {"ph": "X", "pid": pid, "tid": tid, "name": name, "ts": 0.0, "dur": dur}


def test_kernel_times_come_from_the_gpu_streams_only():
    trace = {
        "traceEvents": [
            _meta("process_name", 1, "/host:CPU"),
            _meta("process_name", 7, "/device:GPU:0"),
            _meta("thread_name", 7, "Stream #13(Compute)", tid=13),
            _meta("thread_name", 7, "XLA Ops", tid=2),
            _span(1, 1, "PjitFunction(step)", 5000.0),  # the host's, not a kernel
            _span(7, 13, "loop_fusion_3", 40.0),
            _span(7, 13, "loop_fusion_3", 60.0),
            _span(7, 13, "input_reduce_fusion", 300.0),
            _span(7, 2, "while.17", 400.0),  # an XLA op row spanning the kernels above
        ]
    }
    process, kernels = mjx_profile.gpu_kernels(trace)
    assert process == "/device:GPU:0"
    assert kernels == {"loop_fusion_3": [40.0, 60.0], "input_reduce_fusion": [300.0]}
    table = mjx_profile.kernel_table(kernels, wall=0.5, top=1)
    assert table["kernels"] == 3 and table["kernel_time_us"] == 400.0
    assert table["top"] == [
        {"kernel": "input_reduce_fusion", "calls": 1, "total_us": 300.0, "share": 0.75}
    ]


def test_a_trace_without_a_gpu_gives_no_kernel_times():
    trace = {
        "traceEvents": [
            _meta("process_name", 1, "/host:CPU"),
            _span(1, 1, "PjitFunction(step)", 5000.0),
            _span(1, 1, "fusion.2", 4000.0),  # nested inside the one above
        ]
    }
    assert mjx_profile.gpu_kernels(trace) is None
