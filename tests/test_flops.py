import sys

import pytest

from roadside import flops


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/cpuinfo")
def test_native_bf16_agrees_with_the_kernels_cpu_flags():
    # an independent reading: the kernel's feature flags of the first CPU
    with open("/proc/cpuinfo") as f:
        line = next((row for row in f if row.startswith("flags")), "")
    cpu_flags = set(line.split(":", 1)[-1].split())
    assert flops.cpu_has_native_bf16() == bool({"amx_tile", "avx512_bf16"} & cpu_flags)


@pytest.mark.parametrize(("native", "dtype"), [(True, "bf16"), (False, "fp32")])
def test_peak_gflops_auto_measures_the_faster_dtype(monkeypatch, native, dtype):
    monkeypatch.setattr(flops, "cpu_has_native_bf16", lambda: native)
    peak = flops.peak_gflops(1, n=128, repeats=2)
    assert peak["dtype"] == dtype and peak["best"] >= peak["median"] > 0


def test_peak_gflops_refuses_an_unknown_dtype():
    with pytest.raises(ValueError, match="dtype"):
        flops.peak_gflops(1, dtype="int4")
