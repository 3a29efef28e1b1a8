"""How far a network is from this CPU's limit: FLOPs of one call, and the machine's measured matmul peak.

* :func:`count_flops` runs a callable once under PyTorch's own :class:`torch.utils.flop_counter.FlopCounterMode`
  (a multiply-add counts 2 FLOPs; convolutions, matmuls and linear layers are counted, elementwise
  ops are not: for convolutional detectors they are a few per cent of the work);
* :func:`peak_gflops` times a square bfloat16 (or float32) matmul on ``threads`` torch threads: the
  ceiling a convolution network can approach on this CPU (AMX tiles for bf16 here);
* :func:`roofline` puts the two and a measured time together (achieved GFLOP/s, fraction of peak);
* :func:`cpu_has_native_bf16` says whether this CPU multiplies bfloat16 in hardware (AMX tiles or
  AVX512-BF16): the ``auto`` precisions of both detectors choose bf16 only there. Elsewhere oneDNN
  emulates it: on an AVX-512 Xeon (with VNNI) without either, a 64-channel 3x3 convolution ran at 29
  GFLOP/s in bf16 against 71 in fp32 on one thread, and PointPillars' network 3.9x slower in bf16 than in fp32.

torch is imported inside the functions (deferred: this unit sits in the core layer, whose other modules
do not need torch).
"""

from __future__ import annotations

import time
from collections.abc import Callable


def count_flops(fn: Callable, *args, **kwargs) -> tuple[float, dict[str, float]]:
    """``(total GFLOP, {module: GFLOP})`` of one call ``fn(*args, **kwargs)`` (its result is dropped).

    Only the top two levels of the module tree are listed in the dict (``Global`` and the modules it
    calls, e.g. ``PointPillars.backbone``).

    >>> import torch
    >>> total, _ = count_flops(torch.nn.Linear(10, 5, bias=False), torch.zeros(3, 10))
    >>> round(total * 1e9)  # 3 rows x 10 x 5 multiply-adds
    300
    """
    import torch  # deferred: see the module docstring
    from torch.utils.flop_counter import FlopCounterMode

    with torch.inference_mode(), FlopCounterMode(display=False) as counter:
        fn(*args, **kwargs)
    per_module = {name: sum(ops.values()) / 1e9 for name, ops in counter.get_flop_counts().items()
                  if name.count(".") <= 1}
    return counter.get_total_flops() / 1e9, per_module


def peak_gflops(threads: int = 1, dtype: str = "auto", n: int = 2048, repeats: int = 10) -> dict:
    """Measured GFLOP/s of an ``n x n`` matmul on ``threads`` torch threads (restored after).

    ``dtype`` ``bf16``, ``fp32`` or ``auto``: bf16 where the CPU has it in hardware
    (:func:`cpu_has_native_bf16`), else fp32, the faster of the two there and so the ceiling to measure
    against. Returns ``best`` (fastest of ``repeats`` calls: the machine's ceiling when nothing else runs)
    and ``median`` (what a shared machine gives now), both GFLOP/s, with ``threads``, ``dtype`` (resolved)
    and ``n``.
    """
    import torch  # deferred: see the module docstring

    if dtype not in ("bf16", "fp32", "auto"):
        raise ValueError(f"peak_gflops: dtype must be bf16, fp32 or auto, got {dtype!r}")
    if dtype == "auto":
        dtype = "bf16" if cpu_has_native_bf16() else "fp32"
    torch_dtype = torch.bfloat16 if dtype == "bf16" else torch.float32
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        gen = torch.Generator().manual_seed(0)
        a = torch.randn(n, n, generator=gen).to(torch_dtype)
        b = torch.randn(n, n, generator=gen).to(torch_dtype)
        for _ in range(3):
            a @ b
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            a @ b
            times.append(time.perf_counter() - t0)
    finally:
        torch.set_num_threads(before)
    times.sort()
    flop = 2.0 * n ** 3 / 1e9
    return {"best": round(flop / times[0], 1), "median": round(flop / times[len(times) // 2], 1),
            "threads": threads, "dtype": dtype, "n": n}


def roofline(gflop_per_call: float, ms_per_call: float, peak: float) -> dict:
    """``gflop_per_call``, ``achieved_gflops`` (GFLOP/s at ``ms_per_call``) and ``fraction_of_peak``.

    >>> roofline(33.0, 50.0, 700.0)
    {'gflop_per_call': 33.0, 'achieved_gflops': 660.0, 'fraction_of_peak': 0.943}
    """
    achieved = gflop_per_call / (ms_per_call / 1e3) if ms_per_call > 0 else float("nan")
    return {"gflop_per_call": round(gflop_per_call, 3), "achieved_gflops": round(achieved, 1),
            "fraction_of_peak": round(achieved / peak, 3) if peak > 0 else float("nan")}


def cpu_has_native_bf16() -> bool:
    """Whether this CPU runs bfloat16 matmuls and convolutions in hardware: AMX tiles or AVX512-BF16.

    >>> isinstance(cpu_has_native_bf16(), bool)
    True
    """
    import torch  # deferred (module docstring)

    probes = [getattr(torch.cpu, name, None) for name in ("_is_amx_tile_supported", "_is_avx512_bf16_supported")]
    return any(bool(probe()) for probe in probes if probe is not None)
